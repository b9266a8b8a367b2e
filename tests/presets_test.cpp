// Presets (the file format, the library that watches a folder, recall with
// a crossfade, replay of a recorded recall) and the style switch (the engine
// catches the new style up from the cube before it is shown).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "render/render_target.hpp"
#include "capture/frame_source.hpp"
#include "controllers/control_log.hpp"
#include "controllers/presets.hpp"
#include "live/all_params.hpp"
#include "live/engine.hpp"
#include "live/mix.hpp"
#include "live/style.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace controllers;
using namespace std::chrono_literals;

struct MosaicParams {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  MosaicParams() { style->declare(params); }
  live::ParamId id(const char* name) const { return *params.find(name); }
};

double value_of(const Preset& preset, live::ParamId id) {
  for (const auto& [i, v] : preset.values)
    if (i == id) return v;
  ADD_FAILURE() << "no value for parameter " << id;
  return -1;
}

void write(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

const char* kCalm =
    "style = \"mosaic\"\n"
    "fade = 2.0\n"
    "[params]\n"
    "\"mosaic.zoom\" = 1.5\n"
    "\"mosaic.zoom.var\" = 0.1\n"
    "\"mosaic.grid_x\" = 4\n"
    "\"mosaic.texture\" = \"none\"\n";

TEST(PresetFile, ReadsValuesByNameAndRoundTrips) {
  MosaicParams m;
  Preset preset;
  ASSERT_EQ(parse_preset(kCalm, "calm.toml", m.params, preset), "");
  EXPECT_EQ(preset.name, "calm");
  EXPECT_EQ(preset.style, "mosaic");
  EXPECT_EQ(preset.fade_seconds, 2.0);
  ASSERT_EQ(preset.values.size(), 4u);
  EXPECT_EQ(value_of(preset, m.id("mosaic.zoom")), 1.5);
  EXPECT_EQ(value_of(preset, m.id("mosaic.zoom.var")), 0.1);
  EXPECT_EQ(value_of(preset, m.id("mosaic.grid_x")), 4.0);
  EXPECT_TRUE(std::is_sorted(preset.values.begin(), preset.values.end())) << "in declaration order";
  const live::ParamSpec& texture = m.params.spec(m.id("mosaic.texture"));
  const auto none = std::find(texture.choices.begin(), texture.choices.end(), "none") - texture.choices.begin();
  EXPECT_EQ(value_of(preset, m.id("mosaic.texture")), static_cast<double>(none));
  Preset again;
  ASSERT_EQ(parse_preset(format_preset(preset, m.params), "calm.toml", m.params, again), "");
  EXPECT_EQ(again.values, preset.values);
  EXPECT_EQ(again.fade_seconds, preset.fade_seconds);
  // Every value of the style, captured and written, reads back exactly.
  m.params.set(m.id("mosaic.rotation"), 12.345678901234);
  const Preset captured = capture_preset("all", "mosaic", m.params, 0.5);
  Preset read;
  ASSERT_EQ(parse_preset(format_preset(captured, m.params), "all.toml", m.params, read), "");
  EXPECT_EQ(read.values, captured.values);
}

TEST(PresetFile, MayHoldTheSharedMixAndPostControlsButNoOtherStyles) {
  MosaicParams m;
  live::declare_mix_params(m.params);
  Preset preset;
  ASSERT_EQ(parse_preset(std::string(kCalm) + "\"post.saturation\" = 1.3\n\"mix.crossfade\" = 0.25\n", "look.toml",
                         m.params, preset), "");
  EXPECT_EQ(value_of(preset, *m.params.find("post.saturation")), 1.3);
  EXPECT_EQ(value_of(preset, *m.params.find("mix.crossfade")), 0.25);
  Preset refused;
  EXPECT_NE(parse_preset(std::string(kCalm) + "\"voronoi.seeds\" = 3\n", "bad.toml", m.params, refused)
                .find("is not a parameter of style mosaic"),
            std::string::npos);
}

TEST(PresetFile, EachMalformedFileSaysWhereAndWhat) {
  MosaicParams m;
  struct Case {
    const char* text;
    const char* says;
  };
  const Case cases[] = {
      {"style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = \n", "bad.toml:3:"},
      {"style = \"mosaic\"\n[params]\n\"mosaic.nothing\" = 1.0\n", "bad.toml:3:1: unknown parameter"},
      {"style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = 1000.0\n", "out of range"},
      {"style = \"mosaic\"\n[params]\n\"other.zoom\" = 1.0\n", "not a parameter of style mosaic"},
      {"[params]\n\"mosaic.zoom\" = 1.0\n", "needs `style"},
      {"style = \"mosaic\"\nfade = -1\n[params]\n", "bad.toml:2:8: `fade` must be seconds"},
      {"style = \"mosaic\"\n[params]\n\"mosaic.texture\" = \"velvet\"\n", "unknown choice \"velvet\""},
      {"style = \"mosaic\"\ncolour = 1\n[params]\n", "bad.toml:2:1: unknown key `colour`"},
  };
  for (const Case& c : cases) {
    Preset out;
    out.name = "untouched";
    const std::string error = parse_preset(c.text, "bad.toml", m.params, out);
    EXPECT_NE(error.find(c.says), std::string::npos) << "got: " << error << "\nfor:\n" << c.text;
    EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
    EXPECT_EQ(out.name, "untouched");
  }
}

// NaN passes `fade < 0 || fade > 600`; so did infinity's sign. Long values are quoted short.
TEST(PresetFile, NanAndInfinityFadesAreRefusedAndLongValuesQuotedShort) {
  MosaicParams m;
  for (const char* fade : {"nan", "-nan", "inf", "-inf"}) {
    Preset out;
    const std::string text = std::string("style = \"mosaic\"\nfade = ") + fade + "\n[params]\n\"mosaic.zoom\" = 1.0\n";
    EXPECT_NE(parse_preset(text, "bad.toml", m.params, out).find("bad.toml:2:8: `fade` must be seconds"),
              std::string::npos)
        << fade;
  }
  const std::string huge(1 << 20, 'x');
  for (const std::string& text :
       {"style = \"mosaic\"\n[params]\n\"mosaic." + huge + "\" = 1\n",
        "style = \"mosaic\"\n[params]\n\"mosaic.texture\" = \"" + huge + "\"\n", "style = \"mosaic\"\n" + huge + " = 1\n"}) {
    Preset out;
    const std::string error = parse_preset(text, "bad.toml", m.params, out);
    EXPECT_NE(error.find("xxxxxxxx..."), std::string::npos) << error.substr(0, 300);
    EXPECT_LT(error.size(), 200u) << error.substr(0, 300);
  }
}

// `render --preset calm` with a broken calm.toml says so in one line (it was
// two: the file's error, then "no preset").
TEST(PresetRecall, ABrokenPresetIsOneLine) {
  test::TempFolder folder("broken-preset");
  std::filesystem::create_directories(folder.path() / "presets");
  write(folder.path() / "presets" / "calm.toml", "style = \"mosaic\"\nfade = \n[params]\n");
  PresetLibrary library;
  library.open(folder.path() / "presets", "mosaic", MosaicParams().params);
  EXPECT_NE(library.problem("calm").find("calm.toml:2:"), std::string::npos) << library.problem("calm");
  EXPECT_EQ(library.problem("wild"), "");
  const test::CommandResult result =
      test::run_cubism("render --input synth:ball --frames 2 --size 32x32 --presets " +
                       (folder.path() / "presets").string() + " --preset calm --out " + (folder.path() / "out/").string());
  EXPECT_EQ(result.status, 2) << result.output;
  EXPECT_NE(result.output.find("calm.toml:2:"), std::string::npos) << result.output;
  EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
}

TEST(PresetLibrary, ListsTheStylesPresetsAndKeepsTheLastGoodVersion) {
  MosaicParams m;
  test::TempFolder folder("presets");
  write(folder.path() / "calm.toml", kCalm);
  write(folder.path() / "wild.toml", "style = \"mosaic\"\n[params]\n\"mosaic.rotation\" = 30.0\n");
  write(folder.path() / "broken.toml", "style = \"mosaic\"\n[params\n");
  write(folder.path() / "theirs.toml", "style = \"voronoi\"\n[params]\n");
  PresetLibrary library;
  const std::string error = library.open(folder.path(), "mosaic", m.params);
  EXPECT_NE(error.find("broken.toml:2:"), std::string::npos) << error;
  EXPECT_EQ(library.names(), (std::vector<std::string>{"calm", "wild"}));
  EXPECT_EQ(library.at(1)->name, "wild");
  EXPECT_EQ(library.reload(m.params), "") << "said once";

  // A good preset broken on disk: said once, the last good version stays.
  std::this_thread::sleep_for(20ms);  // a new modification time
  write(folder.path() / "calm.toml", "style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = oops\n");
  const std::string reload_error = library.reload(m.params);
  EXPECT_NE(reload_error.find("calm.toml:3:"), std::string::npos) << reload_error;
  EXPECT_NE(reload_error.find("last good"), std::string::npos);
  ASSERT_NE(library.find("calm"), nullptr);
  EXPECT_EQ(value_of(*library.find("calm"), m.id("mosaic.zoom")), 1.5);

  // Saving captures the current values; the file reads back as saved.
  m.params.set(m.id("mosaic.zoom"), 2.25);
  ASSERT_EQ(library.save("mine", m.params, 1.0), "");
  EXPECT_EQ(library.names(), (std::vector<std::string>{"calm", "mine", "wild"}));
  PresetLibrary other;
  other.open(folder.path(), "mosaic", m.params);
  ASSERT_NE(other.find("mine"), nullptr);
  EXPECT_EQ(other.find("mine")->values, library.find("mine")->values);
  EXPECT_NE(library.save("../escape", m.params, 0.0), "") << "a name is a name, not a path";
}

TEST(Crossfade, MovesSmoothlyAndTheHandWins) {
  MosaicParams m;
  ControlRouter router(m.params);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  const live::ParamId zoom = m.id("mosaic.zoom"), grid = m.id("mosaic.grid_x"), texture = m.id("mosaic.texture");
  const double zoom0 = m.params.value(zoom), grid0 = m.params.value(grid), texture0 = m.params.value(texture);
  const double texture1 = texture0 == 0 ? 1 : 0;
  const std::int64_t second = 1'000'000'000;
  router.fade_to(zoom, 2.0, 1.0, 0, 7);
  router.fade_to(grid, 16, 1.0, 0, 7);
  router.fade_to(texture, texture1, 1.0, 0, 7);
  router.apply(second / 4, applied, actions);
  EXPECT_DOUBLE_EQ(m.params.value(zoom), zoom0 + (2.0 - zoom0) * 0.25);
  EXPECT_EQ(m.params.value(grid), std::round(grid0 + (16 - grid0) * 0.25));
  EXPECT_EQ(m.params.value(texture), texture0) << "a choice switches half-way";
  ASSERT_FALSE(applied.empty());
  EXPECT_EQ(applied[0].cause, 7) << "the changes name what caused them";
  router.change(grid, 3);  // the performer grabs the grid
  router.apply(second / 2 + 1, applied, actions);
  EXPECT_EQ(m.params.value(grid), 3) << "the hand wins";
  EXPECT_EQ(m.params.value(texture), texture1);
  router.apply(second * 2, applied, actions);
  EXPECT_EQ(m.params.value(zoom), 2.0);
  EXPECT_EQ(m.params.value(grid), 3) << "its fade ended when grabbed";
  EXPECT_EQ(router.fading(), 0u);
}

// A live run recalls a preset with a fade; its control log, replayed, gives
// the same values frame for frame, although the replay's clock runs at another pace.
TEST(PresetRecall, AFadeIsReplayedFromItsRecordedChanges) {
  test::TempFolder folder("recall");
  write(folder.path() / "calm.toml", kCalm);
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  std::vector<double> live_zoom;
  {
    MosaicParams m;
    app::Controls controls(m.params);
    ASSERT_EQ(controls.open_presets(folder.path(), "mosaic"), "");
    ASSERT_EQ(controls.record(log), "");
    for (int k = 0; k < 30; ++k) {
      if (k == 5) controls.act(ActionKind::preset, 0.2, "calm");  // 0.2 s: 20 frames at 10 ms
      controls.before_slice(k, std::int64_t{k} * 10'000'000);
      controls.presented(k, std::int64_t{k} * 10'000'000);
      live_zoom.push_back(m.params.value(m.id("mosaic.zoom")));
    }
    controls.finish();
  }
  EXPECT_EQ(live_zoom[4], live_zoom[0]);
  EXPECT_GT(live_zoom[15], live_zoom[4]);
  EXPECT_LT(live_zoom[15], 1.5);
  EXPECT_EQ(live_zoom[29], 1.5);

  MosaicParams m;
  app::Controls replay(m.params);
  ASSERT_EQ(replay.open_presets(folder.path(), "mosaic"), "") << "the preset is there: it must not run again";
  ASSERT_EQ(replay.replay(log), "");
  for (int k = 0; k < 30; ++k) {
    replay.before_slice(k, static_cast<std::int64_t>(k * 40e6));
    EXPECT_EQ(m.params.value(m.id("mosaic.zoom")), live_zoom[static_cast<std::size_t>(k)]) << "frame " << k;
  }
}

TEST(PresetRecall, APresetAddedOnDiskIsListedAtTheNextLook) {
  test::TempFolder folder("added");
  MosaicParams m;
  app::Controls controls(m.params);
  controls.open_presets(folder.path(), "mosaic");
  EXPECT_TRUE(controls.presets().names().empty());
  write(folder.path() / "new.toml", "style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = 1.5\n");
  // The watcher (started by the first poll) reads it on its own thread; a later poll puts it in force.
  const auto deadline = std::chrono::steady_clock::now() + 60s;  // a stall, not a timing
  while (controls.presets().names().empty() && std::chrono::steady_clock::now() < deadline) {
    controls.poll_files(0.0);
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(controls.presets().names(), std::vector<std::string>{"new"});
}

// Live: a preset written while the show runs is read by the watcher and
// listed at a frame boundary, and recalled from the frame after.
TEST(PresetRecall, APresetWrittenDuringALiveRunCanBeRecalled) {
  test::TempFolder folder("live-added");
  app::SessionOptions o;
  o.input = "synth:ball";
  o.window = false;
  o.osc_port = -1;
  o.presets_folder = folder.path().string();
  o.frames = 1500;  // a minute at most: a stalled machine, not a timing
  app::Controls* controls = nullptr;
  std::int64_t listed_at = -1;
  std::string message;
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        if (r.k == 3) write(folder.path() / "late.toml", "style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = 1.75\n");
        if (listed_at < 0 && controls->presets().find("late")) {
          listed_at = r.k;
          controls->act(ActionKind::preset, -1.0, "late");
        } else if (listed_at >= 0) {
          message = controls->preset_message();
          r.quit = true;
        }
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_GT(listed_at, 3) << "listed after it was written";
  EXPECT_EQ(message, "preset late (0.0 s)");
}

// Live, the watcher reads every style's presets: a style switch lists them
// without reading a file on the frame loop.
TEST(PresetRecall, AStyleSwitchFindsItsPresetsReadByTheWatcher) {
  test::TempFolder folder("switch");
  write(folder.path() / "calm.toml", kCalm);
  write(folder.path() / "cells.toml", "style = \"voronoi\"\n[params]\n");
  MosaicParams m;
  app::Controls controls(m.params);
  controls.open_presets(folder.path(), "mosaic");
  controls.poll_files(0.0);  // starts the watcher
  const std::uint64_t looks = controls.file_looks();
  const auto deadline = std::chrono::steady_clock::now() + 60s;  // a stall, not a timing
  while (controls.file_looks() < looks + 2 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
  controls.poll_files(0.0);
  std::filesystem::remove(folder.path() / "cells.toml");
  controls.set_style("voronoi");
  EXPECT_EQ(controls.presets().names(), std::vector<std::string>{"cells"}) << "read by the watcher, not now";
  controls.set_style("mosaic");
  EXPECT_EQ(controls.presets().names(), std::vector<std::string>{"calm"});
}

// Files of other styles and malformed ones are read once, not at every look:
// a look with nothing changed on disk changes nothing.
TEST(PresetLibrary, ALookWithNothingChangedReadsNothingAgain) {
  MosaicParams m;
  test::TempFolder folder("unchanged");
  write(folder.path() / "calm.toml", kCalm);
  write(folder.path() / "broken.toml", "style = \"mosaic\"\n[params\n");
  write(folder.path() / "theirs.toml", "style = \"voronoi\"\n[params]\n");
  PresetLibrary library;
  EXPECT_NE(library.open(folder.path(), "mosaic", m.params), "");
  const std::uint64_t version = library.version();
  EXPECT_EQ(library.reload(m.params), "") << "said once";
  EXPECT_EQ(library.version(), version);
  const auto stamp = std::filesystem::last_write_time(folder.path() / "theirs.toml");
  write(folder.path() / "theirs.toml", "style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = 1.25\n");
  std::filesystem::last_write_time(folder.path() / "theirs.toml", stamp + 1s);  // whatever the file system's resolution
  EXPECT_EQ(library.reload(m.params), "");
  EXPECT_NE(library.version(), version) << "another style's file that became this style's";
  EXPECT_EQ(library.names(), (std::vector<std::string>{"calm", "theirs"}));
}

TEST(PresetRecall, KeysRecallByPlaceAndUnknownNamesAreSaid) {
  test::TempFolder folder("keys");
  write(folder.path() / "a.toml", "style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = 1.25\n");
  write(folder.path() / "b.toml", "style = \"mosaic\"\n[params]\n\"mosaic.zoom\" = 1.75\n");
  MosaicParams m;
  app::Controls controls(m.params);
  controls.open_presets(folder.path(), "mosaic");
  controls.act(ActionKind::preset, -1.0, "#2");
  controls.before_slice(0, 0);
  EXPECT_EQ(m.params.value(m.id("mosaic.zoom")), 1.75) << "no fade in the file: at once, in this frame";
  const std::string said = controls.recall_preset("nope", 0, 0);
  EXPECT_NE(said.find("no preset \"nope\""), std::string::npos) << said;
  EXPECT_EQ(m.params.value(m.id("mosaic.zoom")), 1.75) << "nothing changed";
}

// The presets shipped with the program: the repository's presets/.
std::filesystem::path source_presets() { return (std::filesystem::path(CUBISM_TEST_DATA) / ".." / "presets").lexically_normal(); }

// An environment variable set for one scope, restored after.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnvironment() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// Every shipped preset reads against the instrument's parameters (an
// unknown or misspelt parameter, a value out of range, fails here), and
// the paper's looks are all there, each for its style.
TEST(ShippedPresets, EveryOneReadsAgainstTheInstrumentsParameters) {
  live::AllParams all;
  std::map<std::string, std::string> styles;
  for (const auto& entry : std::filesystem::directory_iterator(source_presets())) {
    if (entry.path().extension() != ".toml") continue;
    std::ifstream in(entry.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Preset preset;
    ASSERT_EQ(parse_preset(text, entry.path().string(), all.params, preset), "");
    EXPECT_NE(live::find_style(preset.style), nullptr) << preset.name;
    EXPECT_GE(preset.values.size(), 3u) << preset.name << ": a look sets its style's parameters";
    styles[preset.name] = preset.style;
  }
  const std::map<std::string, std::string> paper = {
      {"paper-joiner", "mosaic"},         {"paper-impressionist", "impressionist"},
      {"paper-jellybeans", "impressionist"}, {"paper-leaves", "impressionist"},
      {"paper-voronoi-bubbles", "voronoi"},  {"paper-shards", "shards"},
      {"paper-mondrian", "mondrian"},       {"paper-futurist", "timeslice"}};
  for (const auto& [name, style] : paper) EXPECT_EQ(styles[name], style) << name;
}

// With no --presets: the user's folder first (a preset there hides the
// shipped one of its name, and saves go there), then the shipped presets;
// a folder given is the only one read.
TEST(ShippedPresets, AreSearchedAfterTheUsersFolder) {
  test::TempFolder home("xdg");
  const ScopedEnvironment xdg("XDG_CONFIG_HOME", home.path().string());
  const std::vector<std::filesystem::path> search = preset_search({});
  ASSERT_EQ(search.size(), 2u);
  EXPECT_EQ(search[0], home.path() / "cubism" / "presets");
  EXPECT_TRUE(std::filesystem::equivalent(search[1], source_presets())) << search[1] << ": from the build tree, the source's";
  EXPECT_EQ(preset_search("/my/presets"), (std::vector<std::filesystem::path>{"/my/presets"}));

  live::AllParams all;
  const live::ParamId cells = *all.params.find("mondrian.cells");
  PresetLibrary shipped;
  ASSERT_EQ(shipped.open(search, "mondrian", all.params), "");
  ASSERT_NE(shipped.find("paper-mondrian"), nullptr) << "the user's folder does not exist yet";
  EXPECT_EQ(shipped.file_of("paper-mondrian"), search[1] / "paper-mondrian.toml");
  EXPECT_NE(value_of(*shipped.find("paper-mondrian"), cells), 3.0);

  std::filesystem::create_directories(search[0]);
  write(search[0] / "paper-mondrian.toml", "style = \"mondrian\"\n[params]\n\"mondrian.cells\" = 3\n");
  PresetLibrary library;
  ASSERT_EQ(library.open(search, "mondrian", all.params), "");
  ASSERT_NE(library.find("paper-mondrian"), nullptr);
  EXPECT_EQ(value_of(*library.find("paper-mondrian"), cells), 3.0) << "the user's wins";
  EXPECT_EQ(library.file_of("paper-mondrian"), search[0] / "paper-mondrian.toml");
  EXPECT_EQ(std::count(library.names().begin(), library.names().end(), "paper-mondrian"), 1) << "listed once";
  EXPECT_EQ(value_of(*library.at(0), cells), 3.0) << "by place too";
  ASSERT_EQ(library.save("mine", all.params, 0.0), "");
  EXPECT_TRUE(std::filesystem::exists(search[0] / "mine.toml")) << "saves go to the user's folder";
  EXPECT_FALSE(std::filesystem::exists(search[1] / "mine.toml"));
  // Removed from the user's folder: the shipped one shows again at the next open.
  std::filesystem::remove(search[0] / "paper-mondrian.toml");
  ASSERT_EQ(library.open(search, "mondrian", all.params), "");
  EXPECT_EQ(library.file_of("paper-mondrian"), search[1] / "paper-mondrian.toml");

  // --presets: that folder alone.
  app::Controls controls(all.params);
  ASSERT_EQ(controls.open_presets(preset_search(search[0]), "mondrian"), "");
  EXPECT_EQ(controls.presets().find("paper-mondrian"), nullptr);
}

// `cubism render --preset NAME` from the build tree: the shipped preset's
// values are what renders, not the defaults. The joiner's are all read at
// slice: the same frames as its values given with --set. (Mondrian's cells
// are cut at ingest, before a recall's first frame: only not the defaults.)
TEST(ShippedPresets, ARenderRecallsOneFromTheBuildTree) {
  test::TempFolder home("xdg-render");
  const ScopedEnvironment xdg("XDG_CONFIG_HOME", home.path().string());
  live::AllParams all;
  for (const auto& [style, name] : {std::pair{"mosaic", "paper-joiner"}, std::pair{"mondrian", "paper-mondrian"}}) {
    app::SessionOptions o = test::street_options(style, {}, 4);
    const auto defaults = test::rendered_frames(o);
    o.presets_folder.clear();  // the user's (empty here), then the shipped
    o.preset = name;
    const auto recalled = test::rendered_frames(o);
    ASSERT_EQ(recalled.size(), 4u) << name;
    ASSERT_EQ(defaults.size(), 4u) << name;
    EXPECT_NE(recalled.back().rgb, defaults.back().rgb) << name << ": not the defaults";
    if (std::string(style) != "mosaic") continue;
    Preset preset;
    std::ifstream in(source_presets() / (std::string(name) + ".toml"));
    ASSERT_EQ(parse_preset(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()),
                           std::string(name) + ".toml", all.params, preset), "");
    app::SessionOptions by_sets = test::street_options(style, {}, 4);
    for (const auto& [id, value] : preset.values)
      by_sets.sets.push_back(all.params.spec(id).name + "=" + all.params.format(id, value));
    const auto set = test::rendered_frames(by_sets);
    ASSERT_EQ(set.size(), 4u);
    for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(recalled[k].rgb, set[k].rgb) << name << " frame " << k << ": the preset's values";
  }
}

// Installed (cmake --install to a prefix of its own): the presets lie
// under PREFIX/share/cubism/presets, the installed program finds them
// there, and renders with one.
TEST(ShippedPresets, AnInstalledProgramFindsThemBesideItself) {
  test::TempFolder prefix("install");
  const std::filesystem::path build = std::filesystem::path(CUBISM_BINARY).parent_path();
  const std::string install = "cmake --install '" + build.string() + "' --prefix '" + prefix.path().string() + "' > '" +
                              (prefix.path() / "install.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(install.c_str()), 0) << install;
  const std::filesystem::path program = prefix.path() / "bin" / "cubism";
  const std::filesystem::path presets = prefix.path() / "share" / "cubism" / "presets";
  ASSERT_TRUE(std::filesystem::exists(program));
  for (const auto& entry : std::filesystem::directory_iterator(source_presets())) {
    if (entry.path().extension() == ".toml") {
      EXPECT_TRUE(std::filesystem::exists(presets / entry.path().filename())) << entry.path().filename();
    }
  }
  EXPECT_EQ(shipped_presets_folder(program), presets);
  EXPECT_TRUE(std::filesystem::equivalent(shipped_presets_folder(build / "cubism"), source_presets()));

  test::TempFolder home("xdg-installed");
  const ScopedEnvironment xdg("XDG_CONFIG_HOME", home.path().string());
  auto run = [&](const std::string& arguments) {
    const std::string command = "'" + program.string() + "' " + arguments + " > '" +
                                (prefix.path() / "run.log").string() + "' 2>&1";
    const int status = std::system(command.c_str());
    std::ifstream in(prefix.path() / "run.log");
    return std::make_pair(status, std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()));
  };
  const auto [help_status, help] = run("render --help");
  EXPECT_EQ(help_status, 0) << help;
  EXPECT_NE(help.find(presets.string()), std::string::npos) << "the installed program names its own: " << help;
  const std::filesystem::path out = prefix.path() / "out.mp4";
  const auto [status, said] = run("-q render --input '" + (test::recordings_folder() / "street-640x480.mp4").string() +
                                  "' --style mondrian --preset paper-mondrian --frames 3 --size 160x120 --out '" +
                                  out.string() + "'");
  EXPECT_EQ(status, 0) << said;
  EXPECT_TRUE(std::filesystem::exists(out)) << said;
  // Another name is said, naming where it looked.
  const auto [bad_status, bad] = run("-q render --input synth:ball?frames=2 --style mondrian --preset paper-nope --out '" +
                                     (prefix.path() / "nope.mp4").string() + "'");
  EXPECT_NE(bad_status, 0);
  EXPECT_NE(bad.find(presets.string()), std::string::npos) << bad;
}

// An LFO from the command line pulses a render the same way every time: the
// render clock stands in for the steady clock.
TEST(Lfo, ARenderWithAnLfoIsRepeatableAndPulses) {
  auto render = [](std::vector<std::string> lfos) {
    app::SessionOptions o;
    o.input = "synth:ball?frames=30";
    o.presets_folder = "/nonexistent";
    o.lfos = std::move(lfos);
    std::vector<capture::PixelBuffer> frames;
    const app::SessionResult result = app::run_render(o, [&](app::FrameReport& r) {
      frames.push_back(r.target->read_back());
    });
    EXPECT_EQ(result.exit_code, 0) << result.error;
    return frames;
  };
  const auto plain = render({});
  const auto pulsing = render({"mosaic.rotation=square:0.2:0.5"});
  ASSERT_EQ(pulsing.size(), plain.size());
  EXPECT_EQ(render({"mosaic.rotation=square:0.2:0.5"}).back().rgb, pulsing.back().rgb) << "repeatable";
  int differing = 0;
  for (std::size_t k = 0; k < plain.size(); ++k) differing += plain[k].rgb != pulsing[k].rgb;
  EXPECT_GT(differing, 10) << "the LFO turned the tiles";
}

// A style that counts what it was given.
class CountingStyle final : public live::Style {
 public:
  std::string_view name() const override { return "counting"; }
  std::string_view description() const override { return "counts ingested frames"; }
  void declare(live::ParamSet&) override {}
  live::StyleNeeds needs(const live::ParamSnapshot&) const override { return {}; }
  void ingest(const live::VideoCube&, std::int64_t n, const live::ParamSnapshot&) override {
    std::lock_guard lock(mutex);
    ingested.push_back(n);
  }
  void restart() override {
    std::lock_guard lock(mutex);
    ++restarts;
    ingested.clear();
  }
  void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}
  std::vector<std::int64_t> frames() {
    std::lock_guard lock(mutex);
    return ingested;
  }
  std::mutex mutex;
  std::vector<std::int64_t> ingested;
  int restarts = 0;
};

TEST(StyleSwitch, TheNewStyleCatchesUpOverTheFramesItNeedsBeforeItIsActive) {
  MosaicParams m;
  CountingStyle counting;
  live::EngineOptions options;
  options.lookahead = 4;
  options.past = 6;
  live::Engine engine(test::open_source("synth:ball", false), {m.style.get(), &counting}, 0, m.params, options);
  engine.step_until(19);
  EXPECT_TRUE(counting.frames().empty()) << "an inactive style is given nothing";
  engine.request_style(1);
  EXPECT_EQ(engine.active_style(), 0u) << "not until it caught up";
  engine.switch_style_if_idle();
  EXPECT_EQ(engine.active_style(), 1u);
  EXPECT_EQ(counting.restarts, 1);
  // Only the frames it needs: its own past (none) before the earliest time
  // the newest frame allows on screen, newest - L - 1 = 14, through the newest.
  std::vector<std::int64_t> expected;
  for (std::int64_t n = 19 - 4 - 1; n <= 19; ++n) expected.push_back(n);
  EXPECT_GT(14, engine.cube().oldest()) << "the cube holds more than the style needs";
  EXPECT_EQ(counting.frames(), expected) << "the frames it needs, in order";
  engine.step_until(25);
  for (std::int64_t n = 20; n <= 25; ++n) expected.push_back(n);
  EXPECT_EQ(counting.frames(), expected) << "then each new frame";
}

TEST(StyleSwitch, LiveSwitchesOnTheAnalysisThread) {
  MosaicParams m;
  CountingStyle counting;
  live::Engine engine(test::open_source("synth:ball", true), {m.style.get(), &counting}, 0, m.params, {});
  engine.start();
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (engine.cube().newest() < 5 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
  engine.request_style(1);
  while (engine.active_style() != 1 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
  ASSERT_EQ(engine.active_style(), 1u);
  while (engine.cube().newest() < 12 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
  engine.stop();
  const std::vector<std::int64_t> frames = counting.frames();
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.front(), 0) << "the cube still held frame 0";
  for (std::size_t i = 1; i < frames.size(); ++i) ASSERT_EQ(frames[i], frames[i - 1] + 1) << "no gap, no repeat";
}

}  // namespace
}  // namespace cubism
