// The `reseed` action and the styles' seed parameters (STYLE.seed): for
// every style that makes random choices, seed 0 is the run's own seed (the
// constructor's: every golden image stays), any other value is a seed of
// its own (exactly the constructor's path with live::reseeded's seed), a
// different value changes the solids and the same value twice gives the
// same; a reseed of a style read at ingest changes only what comes after
// it. The action steps the active style's seed by one through the router
// (a param line caused by the action's line), wraps, finds layer b's style,
// comes from OSC and a key, and a preset's crossfade jumps a seed half way
// instead of stepping through the seeds between. A live show with reseeds,
// replayed by render from its control log, gives the same frames.
#include <gtest/gtest.h>

#include <map>

#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "controllers/bindings.hpp"
#include "controllers/control_log.hpp"
#include "controllers/keyboard.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/param_set.hpp"
#include "live/stable_random.hpp"
#include "live/style.hpp"
#include "live/styles/impressionist.hpp"
#include "live/styles/mondrian.hpp"
#include "live/styles/mosaic.hpp"
#include "live/styles/shards.hpp"
#include "live/styles/voronoi.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

constexpr std::uint64_t kRunSeed = 7;
constexpr int kLookahead = 10;

// A style made with `seed` on a run's engine, stepped as render steps it,
// with `sets` applied (tests/style_run.hpp, whose style's seed is fixed).
template <typename StyleType>
struct SeededRun {
  live::ParamSet params;
  StyleType style;
  live::ParamSnapshot snapshot;
  std::unique_ptr<live::Engine> engine;

  SeededRun(std::uint64_t seed, const std::string& uri, const std::vector<std::string>& sets, int past = 30) : style(seed) {
    style.declare(params);
    live::declare_analysis_params(params);
    for (const std::string& set : sets) EXPECT_EQ(params.set_text(set), "");
    live::EngineOptions options;
    options.lookahead = kLookahead;
    options.past = past;
    engine = std::make_unique<live::Engine>(test::open_source(uri, false), std::vector<live::Style*>{&style}, 0, params,
                                            options);
    publish();
  }
  void set(const std::string& assignment) {
    EXPECT_EQ(params.set_text(assignment), "");
    publish();
  }
  void publish() {
    params.snapshot(snapshot);
    engine->publish_params(snapshot);
  }
  live::SliceBatch slice(double t) const {
    live::SliceBatch batch;
    const live::VideoCube& cube = engine->cube();
    style.slice(t, snapshot, {cube.oldest(), cube.newest(), 320, 240, 320, 240}, batch);
    return batch;
  }
};

std::string seed_set(const char* style, int value) { return std::string(style) + ".seed=" + std::to_string(value); }

// A batch's every sprite and polygon, as numbers, for comparing two looks.
std::vector<double> look_of(const live::SliceBatch& batch) {
  std::vector<double> out;
  for (const live::Sprite& s : batch.sprites)
    for (double v : {static_cast<double>(s.centre.x), static_cast<double>(s.centre.y), static_cast<double>(s.size.x),
                     static_cast<double>(s.size.y), static_cast<double>(s.angle), static_cast<double>(s.texture.size.x),
                     s.source_time, static_cast<double>(s.colour.r), static_cast<double>(s.colour.g)})
      out.push_back(v);
  for (const live::Polygon& p : batch.polygons)
    for (double v : {static_cast<double>(p.texture.size.x), p.source_time, static_cast<double>(p.anchor.x)})
      out.push_back(v);
  return out;
}

TEST(Reseeded, ZeroIsTheRunsOwnSeedAndEveryOtherValueAnotherSeed) {
  EXPECT_EQ(live::reseeded(kRunSeed, 0), kRunSeed);
  EXPECT_EQ(live::reseeded(1, 0), 1u);
  std::vector<std::uint64_t> seen = {kRunSeed};
  for (int v = 1; v <= 64; ++v) {
    const std::uint64_t s = live::reseeded(kRunSeed, v);
    EXPECT_EQ(s, live::reseeded(kRunSeed, v));
    EXPECT_EQ(std::count(seen.begin(), seen.end(), s), 0) << v;
    seen.push_back(s);
  }
  EXPECT_NE(live::reseeded(kRunSeed, 1), live::reseeded(kRunSeed + 1, 1)) << "the run's seed still counts";
}

// Every style with random choices has its seed, an integer over the whole
// 0 .. 65535 (usable too), default 0 and stepped; timeslice has none.
TEST(SeedParameter, EverySeededStyleDeclaresOneAndTimesliceNone) {
  live::ParamSet params;
  std::vector<std::unique_ptr<live::Style>> styles;
  for (const live::StyleEntry& entry : live::style_catalog()) {
    styles.push_back(entry.make(kRunSeed));
    styles.back()->declare(params);
  }
  for (const char* name : {"mosaic.seed", "impressionist.seed", "voronoi.seed", "mondrian.seed", "shards.seed"}) {
    const auto id = params.find(name);
    ASSERT_TRUE(id) << name;
    const live::ParamSpec& spec = params.spec(*id);
    EXPECT_EQ(spec.type, live::ParamType::integer) << name;
    EXPECT_EQ(spec.min, 0.0);
    EXPECT_EQ(spec.max, 65535.0);
    EXPECT_EQ(spec.usable_min, 0.0);
    EXPECT_EQ(spec.usable_max, 65535.0);
    EXPECT_EQ(spec.default_value, 0.0);
    EXPECT_TRUE(spec.stepped);
  }
  EXPECT_EQ(params.spec(*params.find("mosaic.seed")).read_at, live::ReadAt::slice);
  EXPECT_EQ(params.spec(*params.find("shards.seed")).read_at, live::ReadAt::slice);
  EXPECT_EQ(params.spec(*params.find("voronoi.seed")).read_at, live::ReadAt::ingest);
  EXPECT_EQ(params.spec(*params.find("impressionist.seed")).read_at, live::ReadAt::ingest);
  EXPECT_EQ(params.spec(*params.find("mondrian.seed")).read_at, live::ReadAt::ingest);
  EXPECT_FALSE(params.find("timeslice.seed"));
}

// The styles sliced at t without a cube (mosaic, shards) on the CPU.
template <typename StyleType>
live::SliceBatch sliced(std::uint64_t seed, const char* name, int value, double t = 12.0) {
  live::ParamSet params;
  StyleType style(seed);
  style.declare(params);
  EXPECT_EQ(params.set_text(seed_set(name, value)), "");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::SliceBatch batch;
  style.slice(t, snapshot, {0, 40, 320, 240, 320, 240}, batch);
  return batch;
}

template <typename StyleType>
void expect_slice_seeding(const char* name) {
  const std::vector<double> own = look_of(sliced<StyleType>(kRunSeed, name, 0));
  ASSERT_FALSE(own.empty());
  // 0: the constructor's seed alone; 5: exactly the constructor path of the reseeded seed.
  EXPECT_EQ(own, look_of(sliced<StyleType>(kRunSeed, name, 0)));
  const std::vector<double> five = look_of(sliced<StyleType>(kRunSeed, name, 5));
  EXPECT_EQ(five, look_of(sliced<StyleType>(live::reseeded(kRunSeed, 5), name, 0)));
  EXPECT_EQ(five, look_of(sliced<StyleType>(kRunSeed, name, 5))) << "the same seed twice";
  EXPECT_NE(five, own) << name << ": a new seed, a new look";
  EXPECT_NE(five, look_of(sliced<StyleType>(kRunSeed, name, 6)));
}

TEST(SeedParameter, ANewMosaicSeedReLaysTheTilesAtOnce) { expect_slice_seeding<live::MosaicStyle>("mosaic"); }
TEST(SeedParameter, ANewShardsSeedRedrawsTheShardsAtOnce) { expect_slice_seeding<live::ShardsStyle>("shards"); }

std::vector<double> seeds_of(const live::VoronoiStyle& style, std::int64_t first, std::int64_t last) {
  std::vector<double> out;
  for (const live::VoronoiSeed& s : style.seeds(first, last))
    for (double v : {static_cast<double>(s.position.x), static_cast<double>(s.position.y), s.time})
      out.push_back(v);
  return out;
}

TEST(SeedParameter, VoronoisSeedPlacesItsSeedsAndAReseedWaitsForFramesNotDrawn) {
  const std::string uri = "synth:halves?size=320x240&frames=40";
  const std::vector<std::string> sets = {"voronoi.slab=6"};
  auto seeds = [&](std::uint64_t seed, int value) {
    std::vector<std::string> with = sets;
    with.push_back(seed_set("voronoi", value));
    SeededRun<live::VoronoiStyle> run(seed, uri, with);
    run.engine->step_until(25);
    return seeds_of(run.style, 5, 25);
  };
  const std::vector<double> own = seeds(kRunSeed, 0), three = seeds(kRunSeed, 3);
  ASSERT_FALSE(own.empty());
  EXPECT_EQ(three, seeds(live::reseeded(kRunSeed, 3), 0)) << "a seed of its own: the constructor's path";
  EXPECT_EQ(three, seeds(kRunSeed, 3)) << "the same seed twice";
  EXPECT_NE(three, own);

  // Mid-run, as a reseed comes: the frames an output time may have drawn
  // keep their seeds (N - L - 1 = 20 at N = 31, its slab reaching 26), the
  // later ones take the new seed's.
  SeededRun<live::VoronoiStyle> plain(kRunSeed, uri, sets), reseeded_run(kRunSeed, uri, sets);
  plain.engine->step_until(30);
  reseeded_run.engine->step_until(30);
  reseeded_run.set("voronoi.seed=1");
  plain.engine->step_until(35);
  reseeded_run.engine->step_until(35);
  const std::int64_t first_reseeded = 31 - kLookahead + 6;
  for (std::int64_t f = 10; f <= 35; ++f) {
    if (f < first_reseeded) EXPECT_EQ(seeds_of(reseeded_run.style, f, f), seeds_of(plain.style, f, f)) << "frame " << f;
    else EXPECT_NE(seeds_of(reseeded_run.style, f, f), seeds_of(plain.style, f, f)) << "frame " << f;
  }
}

std::vector<double> strokes_of(const live::ImpressionistStyle& style, std::int64_t born_before = INT64_MAX,
                               std::int64_t born_from = -1) {
  std::vector<double> out;
  for (const live::Stroke& s : style.strokes()) {
    if (s.born_at >= born_before || s.born_at < born_from) continue;
    out.push_back(static_cast<double>(s.born_at));
    out.push_back(s.seed);
    for (const live::StrokeSample& sample : s.samples) {
      out.push_back(sample.position.x);
      out.push_back(sample.position.y);
    }
  }
  return out;
}

TEST(SeedParameter, TheImpressionistsSeedChangesOnlyTheStrokesBornAfterIt) {
  const std::string uri = "synth:ball?size=320x240&frames=40";
  auto strokes = [&](std::uint64_t seed, int value) {
    SeededRun<live::ImpressionistStyle> run(seed, uri, {seed_set("impressionist", value)}, 10);
    run.engine->step_until(20);
    return std::make_pair(strokes_of(run.style), look_of(run.slice(9.5)));
  };
  const auto own = strokes(kRunSeed, 0), four = strokes(kRunSeed, 4);
  ASSERT_FALSE(own.first.empty());
  EXPECT_EQ(four, strokes(live::reseeded(kRunSeed, 4), 0)) << "a seed of its own: the constructor's path";
  EXPECT_EQ(four, strokes(kRunSeed, 4)) << "the same seed twice";
  EXPECT_NE(four.first, own.first) << "new strokes start elsewhere";
  EXPECT_NE(four.second, own.second);

  // Mid-run: every stroke born before the reseed is as it was, samples,
  // size and noise (sliced with the new seed in force); those born after differ.
  const std::vector<std::string> noisy = {"impressionist.size.noise=0.5", "impressionist.colour.noise=40"};
  SeededRun<live::ImpressionistStyle> plain(kRunSeed, uri, noisy, 10), reseeded_run(kRunSeed, uri, noisy, 10);
  plain.engine->step_until(20);
  reseeded_run.engine->step_until(20);
  reseeded_run.set("impressionist.seed=9");
  plain.engine->step_until(24);
  reseeded_run.engine->step_until(24);
  EXPECT_EQ(strokes_of(reseeded_run.style, 21), strokes_of(plain.style, 21));
  EXPECT_NE(strokes_of(reseeded_run.style, INT64_MAX, 21), strokes_of(plain.style, INT64_MAX, 21));
  // At a t whose strokes were all born by frame 20 (t + L <= 20): the same picture.
  EXPECT_EQ(look_of(reseeded_run.slice(9.5)), look_of(plain.slice(9.5)));
}

std::vector<double> leaves_of(const std::vector<live::MondrianCell>& cells) {
  std::vector<double> out;
  for (const live::MondrianCell& cell : cells)
    for (double v : {static_cast<double>(cell.box.x0), static_cast<double>(cell.box.x1), static_cast<double>(cell.box.y0),
                     static_cast<double>(cell.box.y1), static_cast<double>(cell.box.t0), static_cast<double>(cell.box.t1)})
      out.push_back(v);
  return out;
}

TEST(SeedParameter, MondriansSeedMovesTheJitteredCutsAndANewOneCutsAFreshTree) {
  const std::string uri = "synth:pan?size=320x240&frames=60";
  auto leaves = [&](std::uint64_t seed, int value) {
    SeededRun<live::MondrianStyle> run(seed, uri, {"mondrian.jitter=0.6", seed_set("mondrian", value)});
    run.engine->step_until(30);
    return leaves_of(run.style.cells());
  };
  const std::vector<double> own = leaves(kRunSeed, 0), two = leaves(kRunSeed, 2);
  ASSERT_FALSE(own.empty());
  EXPECT_EQ(two, leaves(live::reseeded(kRunSeed, 2), 0)) << "a seed of its own: the constructor's path";
  EXPECT_EQ(two, leaves(kRunSeed, 2)) << "the same seed twice";
  EXPECT_NE(two, own);

  // Jitter 0, so the cuts have no randomness: the frame after a reseed
  // ends every cell and begins a fresh tree's, while without it the cells
  // change a few at a time.
  for (const bool reseed : {true, false}) {
    SeededRun<live::MondrianStyle> run(kRunSeed, uri, {});
    run.engine->step_until(30);
    if (reseed) run.set("mondrian.seed=1");
    run.engine->step_until(45);
    const std::vector<live::MondrianCell> cells = run.style.cells();
    std::map<std::int64_t, int> begun;
    for (const live::MondrianCell& cell : cells)
      if (cell.box.t0 > 30) ++begun[cell.box.t0];
    int most = 0;
    std::int64_t at = -1;
    for (const auto& [frame, count] : begun)
      if (count > most) most = count, at = frame;
    if (!reseed) {
      EXPECT_LE(most, 16) << "without a reseed a few cells change a frame";
      continue;
    }
    EXPECT_EQ(most, 64) << "a fresh tree's cells";
    for (const live::MondrianCell& cell : cells)
      if (cell.box.t0 < at) {
        EXPECT_LT(cell.box.t1, at) << "every cell before the reseed ends";
      }
  }
}

// The run's parameters as a live run declares them: every style on layers a and b.
struct AllStyles {
  live::ParamSet params;
  std::vector<std::unique_ptr<live::Style>> styles;
  AllStyles() {
    for (const char* prefix : {"", "b."}) {
      params.set_prefix(prefix);
      for (const live::StyleEntry& entry : live::style_catalog()) {
        styles.push_back(entry.make(kRunSeed));
        styles.back()->declare(params);
      }
    }
    params.set_prefix("");
  }
  double value(const char* name) const { return params.value(*params.find(name)); }
};

std::vector<std::string> lines_of(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

controllers::DeviceEvent osc(const char* address) {
  controllers::DeviceEvent e;
  e.kind = controllers::DeviceKind::osc;
  e.address.assign(address);
  return e;
}

// A reseed steps the active style's seed by one, through the router: the
// action's line, then the param line it caused; past 65535 it is 0 again.
TEST(ReseedAction, StepsTheActiveStylesSeedAndLogsTheChangeCausedByTheAction) {
  test::TempFolder folder("reseed-action");
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  AllStyles run;
  app::Controls controls(run.params);
  ASSERT_EQ(controls.open_presets(folder.path() / "presets", "voronoi"), "");
  ASSERT_EQ(controls.record(log), "");
  controls.act(controllers::ActionKind::reseed);
  controls.before_slice(1.0, 1'000'000);
  EXPECT_EQ(run.value("voronoi.seed"), 1.0) << "applied in the very frame";
  EXPECT_EQ(run.value("mosaic.seed"), 0.0);
  EXPECT_EQ(run.value("b.voronoi.seed"), 0.0);
  controls.inbox().push(osc("/cubism/reseed"));
  controls.before_slice(2.0, 2'000'000);
  EXPECT_EQ(run.value("voronoi.seed"), 2.0);

  controls.finish();
  const std::vector<std::string> lines = lines_of(log);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0], R"({"t": 1.0, "source": "action", "action": "reseed"})");
  EXPECT_EQ(lines[1], R"({"t": 1.0, "source": "param", "name": "voronoi.seed", "value": 1.0, "cause": 1})");
  EXPECT_EQ(lines[2], R"({"t": 2.0, "source": "osc", "address": "/cubism/reseed", "args": []})");
  EXPECT_EQ(lines[3], R"({"t": 2.0, "source": "action", "action": "reseed", "cause": 3})");
  EXPECT_EQ(lines[4], R"({"t": 2.0, "source": "param", "name": "voronoi.seed", "value": 2.0, "cause": 4})");
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(log, run.params, events), "");
  EXPECT_EQ(events[0].action.kind, controllers::ActionKind::reseed);

  // Wrapping: 65535 + 1 is 0, the run's own seed again.
  controls.change(*run.params.find("voronoi.seed"), 65535.0);
  controls.before_slice(3.0, 3'000'000);
  controls.act(controllers::ActionKind::reseed);
  controls.before_slice(4.0, 4'000'000);
  EXPECT_EQ(run.value("voronoi.seed"), 0.0);

  // Another style active: its seed; timeslice has none (nothing changes).
  controls.set_style("shards");
  controls.act(controllers::ActionKind::reseed);
  controls.before_slice(5.0, 5'000'000);
  EXPECT_EQ(run.value("shards.seed"), 1.0);
  controls.set_style("timeslice");
  const live::ParamSnapshot before = [&] {
    live::ParamSnapshot s;
    run.params.snapshot(s);
    return s;
  }();
  controls.act(controllers::ActionKind::reseed);
  controls.before_slice(6.0, 6'000'000);
  for (std::size_t id = 0; id < before.size(); ++id)
    EXPECT_EQ(run.params.value(static_cast<live::ParamId>(id)), before[static_cast<live::ParamId>(id)]);
}

// Target "b" (a binding's, /cubism/b/reseed, shift+R): layer b's style,
// which is --style-b's until a switch of layer b is logged.
TEST(ReseedAction, TargetBStepsLayerBsStyleWhichFollowsItsSwitches) {
  AllStyles run;
  app::Controls controls(run.params);
  ASSERT_EQ(controls.open_presets("/nonexistent", "mosaic"), "");
  controls.act(controllers::ActionKind::reseed, -1.0, "b");
  controls.before_slice(1.0, 1'000'000);
  EXPECT_EQ(run.value("b.mosaic.seed"), 0.0) << "no layer b: nothing to reseed";
  controls.set_style_b("impressionist");
  controls.act(controllers::ActionKind::reseed, -1.0, "b");
  controls.before_slice(2.0, 2'000'000);
  EXPECT_EQ(run.value("b.impressionist.seed"), 1.0);
  EXPECT_EQ(run.value("impressionist.seed"), 0.0);
  EXPECT_EQ(run.value("mosaic.seed"), 0.0);
  controls.log_style_switch(3.0, "b.mondrian", -1);
  controls.inbox().push(osc("/cubism/b/reseed"));
  controls.before_slice(3.0, 3'000'000);
  EXPECT_EQ(run.value("b.mondrian.seed"), 1.0);
  controls.act(controllers::ActionKind::reseed, -1.0, "c");  // neither layer: said, nothing changes
  controls.before_slice(4.0, 4'000'000);
  EXPECT_EQ(run.value("b.mondrian.seed"), 1.0);
  EXPECT_EQ(run.value("mosaic.seed"), 0.0);
}

// A binding's action, and the keys R and shift+R.
TEST(ReseedAction, IsABindingsActionAndAKey) {
  controllers::ActionKind kind = controllers::ActionKind::none;
  ASSERT_TRUE(controllers::parse_action("reseed", kind));
  EXPECT_EQ(kind, controllers::ActionKind::reseed);
  EXPECT_EQ(controllers::to_string(kind), "reseed");
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"reseed\"\n"
                                        "[[binding]]\nmidi = \"note\"\nnumber = 37\naction = \"reseed\"\ntarget = \"b\"\n",
                                        "b.toml", bindings),
            "");
  ASSERT_EQ(bindings.list.size(), 2u);
  EXPECT_EQ(bindings.list[0].action, controllers::ActionKind::reseed);
  EXPECT_EQ(bindings.list[1].target, "b");
  controllers::Bindings again;
  ASSERT_EQ(controllers::parse_bindings(controllers::format_bindings(bindings), "again.toml", again), "");
  EXPECT_EQ(again.list[1].action, controllers::ActionKind::reseed);
  EXPECT_EQ(controllers::action_for_key('R').action, controllers::KeyAction::reseed);
  EXPECT_EQ(controllers::action_for_key('R' | controllers::key_shift).action, controllers::KeyAction::reseed_b);
  EXPECT_NE(controllers::describe_key_bindings().find("R: a new seed"), std::string::npos);
}

// A preset's crossfade of a seed jumps half way (7 and 8 are unrelated
// looks: no stepping through the seeds between), as a choice's does; a real
// parameter beside it glides.
TEST(ReseedAction, APresetsCrossfadeJumpsASeedHalfWay) {
  AllStyles run;
  app::Controls controls(run.params);
  const live::ParamId seed = *run.params.find("mosaic.seed"), zoom = *run.params.find("mosaic.zoom");
  constexpr std::int64_t kS = 1'000'000'000;
  controls.router().fade_to(seed, 1000.0, 1.0, 0, -1);
  controls.router().fade_to(zoom, 2.0, 1.0, 0, -1);
  controls.before_slice(0.0, kS / 4);
  EXPECT_EQ(run.value("mosaic.seed"), 0.0);
  EXPECT_NEAR(run.value("mosaic.zoom"), 1.25, 1e-9);
  controls.before_slice(1.0, kS * 6 / 10);
  EXPECT_EQ(run.value("mosaic.seed"), 1000.0);
  EXPECT_NEAR(run.value("mosaic.zoom"), 1.6, 1e-9);
}

// A live show whose controls reseed the mosaic (OSC, twice), recorded, and
// rendered again from its log: the same frames, pixel for pixel, and the
// reseeds changed the picture (the same log without them renders otherwise).
TEST(ReseedReplay, ALiveShowsReseedsReplayFrameForFrame) {
  test::TempFolder dir("reseed-replay");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = "synth:index?frames=40";
  live.window = false;
  live.frames = 24;
  live.osc_port = -1;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  std::vector<std::pair<double, capture::PixelBuffer>> presented;
  app::Controls* controls = nullptr;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.emplace_back(r.t, r.target->read_back());
        if (r.k == 5 || r.k == 11) controls->inbox().push(osc("/cubism/reseed"));
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 24u);

  std::vector<std::string> reseed_lines, without;
  for (const std::string& line : lines_of(log)) {
    if (line.find("\"source\": \"frame\"") == std::string::npos) reseed_lines.push_back(line);
    else without.push_back(line);
  }
  ASSERT_EQ(reseed_lines.size(), 6u);
  EXPECT_NE(reseed_lines[2].find("\"name\": \"mosaic.seed\", \"value\": 1.0, \"cause\": "), std::string::npos)
      << reseed_lines[2];
  EXPECT_NE(reseed_lines[5].find("\"name\": \"mosaic.seed\", \"value\": 2.0, \"cause\": "), std::string::npos)
      << reseed_lines[5];
  const auto plain_log = dir.path() / "frames-only.jsonl";
  {
    std::ofstream out(plain_log);
    for (const std::string& line : without) out << line << "\n";
  }

  auto render = [&](const std::filesystem::path& controls_file) {
    app::SessionOptions o;
    o.input = live.input;
    o.presets_folder = "/nonexistent";
    o.controls_file = controls_file.string();
    std::vector<std::pair<double, capture::PixelBuffer>> rendered;
    const app::SessionResult replay = app::run_render(o, [&](app::FrameReport& r) {
      rendered.emplace_back(r.t, r.target->read_back());
    });
    EXPECT_EQ(replay.exit_code, 0) << replay.error;
    return rendered;
  };
  const auto rendered = render(log), plain = render(plain_log);
  ASSERT_EQ(rendered.size(), presented.size());
  ASSERT_EQ(plain.size(), presented.size());
  std::size_t changed = 0;
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    EXPECT_EQ(rendered[k].first, presented[k].first) << "frame " << k;
    EXPECT_TRUE(std::isinf(test::psnr(rendered[k].second, presented[k].second))) << "frame " << k;
    changed += !std::isinf(test::psnr(plain[k].second, presented[k].second));
  }
  EXPECT_GE(changed, 10u) << "the frames after the first reseed show other tiles";
}

}  // namespace
}  // namespace cubism
