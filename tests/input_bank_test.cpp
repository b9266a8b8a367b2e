// The input bank, live and headless: three inputs (synth:index, a file drawn
// grey by its deck scene's own `set`, a file in colour) switched by OSC every
// second, by number and by name, cut and crossfaded. Each presented frame's
// pixels say which input it shows: from the frame a switch takes effect the
// picture is that input's, no frame is held or dropped on the way, and the
// stats count the switches. And the deck's one-line messages.
#include <gtest/gtest.h>

#include <lo/lo.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/deck.hpp"
#include "app/input_bank.hpp"
#include "app/session.hpp"
#include "controllers/bindings.hpp"
#include "controllers/control_log.hpp"
#include "controllers/control_router.hpp"
#include "live/log.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism::app {
namespace {

// The mosaic drawing its input as it is (tests/time_model_test.cpp).
const char* kIdentity =
    R"("mosaic.grid_x=1", "mosaic.grid_y=1", "mosaic.scale=1", "mosaic.scale.var=0", "mosaic.offset_x.var=0",
       "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0", "mosaic.time_offset.var=0",
       "mosaic.texture=none")";

enum Look { kIndex = 0, kGrey = 1, kColour = 2 };

// Which input a picture shows: the frame-index pattern is input 0's, a grey
// picture input 1's (its scene sets post.saturation=0), colour input 2's.
Look look_of(const capture::PixelBuffer& image, capture::IndexReading& reading) {
  reading = test::read_index(image);
  if (reading.ok) return kIndex;
  for (std::size_t i = 0; i + 2 < image.rgb.size(); i += 3) {
    const int r = image.rgb[i], g = image.rgb[i + 1], b = image.rgb[i + 2];
    if (std::abs(r - g) > 6 || std::abs(g - b) > 6) return kColour;
  }
  return kGrey;
}

std::string write_deck(const test::TempFolder& folder) {
  const std::string recordings = test::recordings_folder().string();
  const std::string path = (folder.path() / "deck.toml").string();
  std::ofstream deck(path);
  deck << "[transport]\nloop = true\n\n"
       << "[[scene]]\nname = \"index\"\ninput = \"synth:index?fps=25\"\nstyle = \"mosaic\"\nset = [" << kIdentity
       << "]\n\n"
       << "[[scene]]\nname = \"mandel\"\ninput = \"" << recordings << "/mandelbrot-640x480.mp4\"\nset = [" << kIdentity
       << ", \"post.saturation=0\"]\n\n"
       << "[[scene]]\nname = \"ball\"\ninput = \"" << recordings << "/ball-320x240.mp4\"\nset = [" << kIdentity
       << "]\n";
  return path;
}

// The same three inputs, each drawn by its own style: input 0 the identity
// mosaic, input 1 the voronoi (grey: post.saturation=0), input 2 the
// impressionist (its strokes over the colour video). A switch to an input
// is the first time its style's programs draw, which is where first-time
// work would show. Small (160x120, every input letterboxed to input 0's
// size): a steady frame costs a few milliseconds even on a loaded machine,
// while a program compiled at its first draw costs tens to hundreds.
std::string write_styled_deck(const test::TempFolder& folder) {
  const std::string recordings = test::recordings_folder().string();
  const std::string path = (folder.path() / "styled-deck.toml").string();
  std::ofstream deck(path);
  deck << "[transport]\nloop = true\n\n"
       << "[[scene]]\nname = \"index\"\ninput = \"synth:index?fps=25&size=160x120\"\nstyle = \"mosaic\"\nset = ["
       << kIdentity << "]\n\n"
       << "[[scene]]\nname = \"mandel\"\ninput = \"" << recordings
       << "/mandelbrot-640x480.mp4\"\nstyle = \"voronoi\"\nset = [\"post.saturation=0\"]\n\n"
       << "[[scene]]\nname = \"ball\"\ninput = \"" << recordings << "/ball-320x240.mp4\"\nstyle = \"impressionist\"\n"
       // One layer of strokes: the switches' first-time costs are what this
       // deck is for, and the three layers' steady slice is more than a
       // 25 fps frame under the sanitizers at the frame a switch shows it.
       << "set = [\"impressionist.layers=1\"]\n";
  return path;
}

struct Shown {
  std::int64_t k = 0;
  double t = 0.0;
  int input = 0;
  float fade = 0.0f;
  Look look = kIndex;
  capture::IndexReading reading;
  int asked = -1;  // the input the last OSC trigger before this frame asked for
  double since_last_ms = 0.0;  // steady time since the frame before was presented
};

// One OSC trigger a second: the input asked for (by number or name) and
// whether the switch crossfades (mix.input_fade set first).
struct Trigger {
  int input;
  const char* name;  // nullptr: by number
  double fade_seconds;
};
const std::vector<Trigger> kTriggers = {{1, nullptr, 0.0}, {2, "ball", 0.0},   {0, "index", 0.4},
                                        {1, "mandel", 0.0}, {0, nullptr, 0.4}, {2, nullptr, 0.0}};

struct BankRun {
  SessionResult result;
  std::vector<Shown> shown;
  std::size_t sent = 0;
  // The frames a switch took effect at (the input shown differs from the frame before).
  std::vector<std::size_t> switch_frames() const {
    std::vector<std::size_t> at;
    for (std::size_t i = 1; i < shown.size(); ++i)
      if (shown[i].input != shown[i - 1].input) at.push_back(i);
    return at;
  }
  // Frames whose t did not move on from the frame before while it showed the same input.
  std::int64_t stalled() const {
    std::int64_t count = 0;
    for (std::size_t i = 1; i < shown.size(); ++i)
      if (shown[i].input == shown[i - 1].input && !(shown[i].t > shown[i - 1].t)) ++count;
    return count;
  }
};

// The deck live for 30 frames and then a second a trigger of `triggers`
// (none: as long, untouched), the control log written to `log`.
BankRun run_bank(const std::vector<Trigger>& triggers, const std::string& deck, const std::string& log) {
  SessionOptions o;
  o.deck_file = deck;
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.panel = false;
  const int per_trigger = 25;  // a second at 25 fps
  o.frames = 30 + per_trigger * static_cast<int>(kTriggers.size() + 1);
  o.record_controls = log;
  lo_address to = nullptr;
  BankRun run;
  int asked = 0;
  std::chrono::steady_clock::time_point last_presented{};
  run.result = run_live(
      o,
      [&](FrameReport& report) {
        const auto now = std::chrono::steady_clock::now();
        Shown s;
        if (report.k > 0) s.since_last_ms = std::chrono::duration<double, std::milli>(now - last_presented).count();
        last_presented = now;
        s.k = report.k;
        s.t = report.t;
        s.input = report.input;
        s.fade = report.input_fade;
        s.look = look_of(report.target->read_back(), s.reading);
        s.asked = asked;
        run.shown.push_back(s);
        if (report.k >= 30 && (report.k - 30) % per_trigger == 0 && run.sent < triggers.size()) {
          const Trigger& trigger = triggers[run.sent++];
          lo_send(to, "/cubism/mix/input_fade/raw", "f", static_cast<float>(trigger.fade_seconds));
          if (trigger.name) lo_send(to, "/cubism/input", "s", trigger.name);
          else lo_send(to, "/cubism/input", "i", trigger.input);
          asked = trigger.input;
        }
      },
      [&](Controls& c) {
        if (c.osc()) to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str());
      });
  if (to) lo_address_free(to);
  return run;
}

// What a switch cost the frames it took effect at: the switch frame and the
// one after it, each presented within its deadline (a frame presented more
// than one and a half periods after the one before made the pacer skip a
// frame: dropped, as FramePacer counts a missed deadline), and the shown
// input's t moving on from the switch frame to the next (not held).
struct SwitchCost {
  std::int64_t late = 0, held = 0;
  std::string said;  // which frames, for the failure message
};
SwitchCost switch_cost(const BankRun& run, double fps) {
  const double late_ms = 1.5 * 1000.0 / fps;
  SwitchCost cost;
  for (const std::size_t at : run.switch_frames()) {
    for (std::size_t k = at; k <= at + 1 && k < run.shown.size(); ++k)
      if (run.shown[k].since_last_ms > late_ms) {
        ++cost.late;
        cost.said += " frame " + std::to_string(k) + " came " + std::to_string(run.shown[k].since_last_ms) + " ms after the one before;";
      }
    if (at + 1 < run.shown.size() && run.shown[at + 1].input == run.shown[at].input &&
        !(run.shown[at + 1].t > run.shown[at].t)) {
      ++cost.held;
      cost.said += " frame " + std::to_string(at + 1) + " held the switch frame's t;";
    }
  }
  return cost;
}

// A switch costs a steady frame: each input's first showing compiles and
// makes nothing (Scene::warm_up drew every program with its frame ring
// before the show). Each input has a style of its own, so every first
// switch to one is the first draw of its programs (before the warm-up: a
// voronoi's first frame took 90-300 ms, an impressionist's 90-540 ms and
// 140-170 ms more the frame after, at 25 fps, whatever the picture's size).
// A loaded machine can make any frame late; a switch that costs a frame
// makes its switch frames late in every run. So the switching run is tried
// up to five times, and passes where one run's switch frames were all on
// time: a stall of the machine would have to fall on one of a run's twelve
// switch frames five runs over to fail it, a costly switch fails every
// time. (Checked: with the renderer's warm-up left out, every run's first
// switches to inputs 1 and 2 came 180-660 ms after the frame before,
// against 40-52 ms with it, on a loaded 2-core machine.)
TEST(InputBank, OscSwitchesShowTheRightInputFromTheFrameTheyTakeEffect) {
  // Mesa's shader cache off (unless the caller set it): every program's
  // first draw compiles, as on a machine that never ran the show, so a
  // switch that has first-time work costs hundreds of milliseconds, not the
  // tens a warm cache's load takes.
  // Set before this run's first GL context and left set: changing the
  // environment while another thread (Mesa's, liblo's) may read it is not safe.
  setenv("MESA_SHADER_CACHE_DISABLE", "true", 0);
  test::TempFolder folder("input-bank");
  const std::string deck = write_styled_deck(folder), log = (folder.path() / "controls.jsonl").string();
  const BankRun still = run_bank({}, deck, (folder.path() / "still.jsonl").string());
  ASSERT_EQ(still.result.exit_code, 0) << still.result.error;
  BankRun switching;
  SwitchCost cost;
  for (int attempt = 0; attempt < 5; ++attempt) {
    std::filesystem::remove(log);
    switching = run_bank(kTriggers, deck, log);
    ASSERT_EQ(switching.result.exit_code, 0) << switching.result.error;
    cost = switch_cost(switching, 25.0);
    if (cost.late == 0 && cost.held == 0) break;
    std::printf("attempt %d: %lld late, %lld held at the switches:%s\n", attempt + 1, static_cast<long long>(cost.late),
                static_cast<long long>(cost.held), cost.said.c_str());
  }
  // No frame dropped and none held because of a switch.
  EXPECT_EQ(cost.late, 0) << "switch frames missed their deadline:" << cost.said;
  EXPECT_EQ(cost.held, 0) << cost.said;
  const SessionResult& result = switching.result;
  const std::vector<Shown>& shown = switching.shown;
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(switching.sent, kTriggers.size());
  ASSERT_FALSE(shown.empty());
  EXPECT_EQ(still.result.stats.input_switches, 0);

  // Every trigger took effect, once (each asks for another input than the one shown).
  EXPECT_EQ(result.stats.input_switches, static_cast<std::int64_t>(kTriggers.size()));
  // Every input open and filling from the start: no switch waited for a look-ahead.
  EXPECT_EQ(result.stats.input_switch_held, 0);

  std::int64_t fading = 0, checked = 0;
  const Shown* previous = nullptr;
  for (const Shown& s : shown) {
    if (s.fade > 0.0f && s.fade < 1.0f) {
      ++fading;  // a crossfade: a blend of two inputs, the one it goes to named
    } else {
      ++checked;
      EXPECT_EQ(static_cast<int>(s.look), s.input) << "frame " << s.k << " says input " << s.input;
    }
    // The picture follows the trigger: it shows what the last trigger asked
    // for, or (for the few frames an OSC message takes to arrive) what the
    // one before did; never anything else.
    if (previous && s.input != previous->input) {
      EXPECT_EQ(s.input, s.asked) << "frame " << s.k;
    }
    // Input 0 read back: the pattern's time moves on with t.
    if (previous && s.look == kIndex && previous->look == kIndex && s.input == 0 && previous->input == 0 &&
        s.fade == 0.0f && previous->fade == 0.0f) {
      EXPECT_GE(s.reading.time, previous->reading.time - 0.05) << "frame " << s.k;
    }
    previous = &s;
  }
  EXPECT_EQ(shown.back().input, kTriggers.back().input);
  // Two crossfades of 0.4 s at 25 fps: about ten frames each (more on a slow frame loop, never none).
  EXPECT_GE(fading, 4);
  EXPECT_GT(checked, static_cast<std::int64_t>(shown.size()) / 2);
  // No frame held: an input shown on consecutive frames moves on. A loaded
  // machine may stall the untouched show too (its input late): the
  // switching one stalls no more than it, give or take a frame a switch.
  EXPECT_LE(switching.stalled(), still.stalled() + static_cast<std::int64_t>(kTriggers.size()))
      << "switches held the shown time";
  // The switches drop no input frame more than the same show untouched,
  // give or take a frame a switch on a loaded machine (as live_switch_test
  // allows them; three analysis threads share its cores).
  EXPECT_LE(result.stats.dropped, still.result.stats.dropped + static_cast<std::int64_t>(kTriggers.size()))
      << "input frames dropped";
  double slowest_switch_ms = 0.0, slowest_ms = 0.0;
  for (const std::size_t at : switching.switch_frames())
    for (std::size_t k = at; k <= at + 1 && k < shown.size(); ++k) slowest_switch_ms = std::max(slowest_switch_ms, shown[k].since_last_ms);
  for (std::size_t k = 2; k < shown.size(); ++k) slowest_ms = std::max(slowest_ms, shown[k].since_last_ms);
  std::printf("%zu frames, %lld crossfading, %lld switches, %lld dropped and %lld stalled (untouched: %lld, %lld), "
              "%lld missed deadlines (untouched: %lld); frame to frame at the switches at most %.1f ms, anywhere %.1f ms\n",
              shown.size(), static_cast<long long>(fading), static_cast<long long>(result.stats.input_switches),
              static_cast<long long>(result.stats.dropped), static_cast<long long>(switching.stalled()),
              static_cast<long long>(still.result.stats.dropped), static_cast<long long>(still.stalled()),
              static_cast<long long>(result.stats.missed_deadlines),
              static_cast<long long>(still.result.stats.missed_deadlines), slowest_switch_ms, slowest_ms);

  // The control log holds every switch, at the frame it took effect.
  std::ifstream log_file(log);
  std::string line;
  int logged = 0;
  while (std::getline(log_file, line))
    if (line.find("\"action\": \"input\"") != std::string::npos) ++logged;
  EXPECT_EQ(logged, static_cast<int>(kTriggers.size()));
}

// `render --deck --controls` replays the live run's switches: the bank's
// control log rendered with the same deck shows, frame for frame, the
// input the live run showed (read back from the pixels), and input 0's
// frames are sliced at the very t they were live (the log's frame lines;
// the pattern's own index is not compared: live's shared synthetic input
// ran ahead of its cube while the other inputs opened, by a count of frames
// render does not know). Asserted away from crossfades only (their
// progress is the steady clock's live, the render clock's in the render);
// the file inputs' times are their own render clocks', not the live run's
// (which pace each input by its arrivals), so only which input shows is
// compared for them.
TEST(InputBank, RenderReplaysTheSwitchesOfALiveRunFrameForFrame) {
  test::TempFolder folder("input-bank-replay");
  const std::string deck = write_deck(folder), log = (folder.path() / "controls.jsonl").string();
  const BankRun live = run_bank(kTriggers, deck, log);
  ASSERT_EQ(live.result.exit_code, 0) << live.result.error;
  ASSERT_EQ(live.result.stats.input_switches, static_cast<std::int64_t>(kTriggers.size()));

  SessionOptions o;
  o.deck_file = deck;
  o.controls_file = log;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.progress = false;
  std::vector<Shown> rendered;
  const SessionResult result = run_render(o, [&](FrameReport& report) {
    Shown s;
    s.k = report.k;
    s.t = report.t;
    s.input = report.input;
    s.fade = report.input_fade;
    s.look = look_of(report.target->read_back(), s.reading);
    rendered.push_back(s);
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(rendered.size(), live.shown.size());
  EXPECT_EQ(result.stats.input_switches, live.result.stats.input_switches);

  std::int64_t compared = 0, index_frames = 0;
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    const Shown &show = live.shown[k], &render = rendered[k];
    EXPECT_EQ(render.input, show.input) << "frame " << k;
    const auto fading = [](const Shown& s) { return s.fade > 0.0f && s.fade < 1.0f; };
    if (fading(show) || fading(render)) continue;
    ++compared;
    EXPECT_EQ(render.look, show.look) << "frame " << k << " shows input " << render.input << ", live " << show.input;
    if (render.input == 0 && show.input == 0) {  // the log's frame line: the t the live run showed
      ++index_frames;
      EXPECT_NEAR(render.t, show.t, 1e-6) << "frame " << k;
    }
  }
  EXPECT_GT(compared, static_cast<std::int64_t>(rendered.size()) / 2);
  EXPECT_GT(index_frames, 0);
  std::printf("%zu frames rendered, %lld compared away from crossfades (%lld of input 0)\n", rendered.size(),
              static_cast<long long>(compared), static_cast<long long>(index_frames));
}

// `render --input A --input B` from the command line: a bank rendered (its
// frames written); a looping file as input 0 with neither --frames nor a
// log's frame lines is one line, status 2, as --input with --deck is.
TEST(InputBank, RenderTakesABankOnTheCommandLine) {
  test::TempFolder folder("render-bank");
  const std::string out = (folder.path() / "frames").string() + "/";
  const std::string ball = (test::recordings_folder() / "ball-320x240.mp4").string();
  const test::CommandResult run =
      test::run_cubism("render --input synth:index?fps=25 --input " + ball + " --frames 4 --out " + out);
  ASSERT_EQ(run.status, 0) << run.output;
  int written = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out)) written += entry.path().extension() == ".png";
  EXPECT_EQ(written, 4);
  const test::CommandResult endless = test::run_cubism("render --input " + ball + " --input synth:ball --out " + out);
  EXPECT_EQ(endless.status, 2) << endless.output;
  EXPECT_NE(endless.output.find("loops, as a bank's files do: give --frames"), std::string::npos) << endless.output;
  EXPECT_EQ(endless.output.find('\n'), endless.output.size() - 1) << endless.output;  // one line
  const test::CommandResult both = test::run_cubism("render --deck " + write_deck(folder) + " --input synth:ball --out " + out);
  EXPECT_EQ(both.status, 2) << both.output;
}

// Layer b's own input: /cubism/b/input 2 with the crossfader at 1 shows
// input 2 over input 0; the shown input named there ends it.
TEST(InputBank, LayerBHasAnInputOfItsOwn) {
  test::TempFolder folder("input-bank-b");
  SessionOptions o;
  o.deck_file = write_deck(folder);
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.panel = false;
  o.frames = 120;
  lo_address to = nullptr;
  std::vector<Shown> shown;
  const SessionResult result = run_live(
      o,
      [&](FrameReport& report) {
        Shown s;
        s.k = report.k;
        s.input = report.input;
        s.look = look_of(report.target->read_back(), s.reading);
        shown.push_back(s);
        if (report.k == 20) {
          lo_send(to, "/cubism/mix/crossfade", "f", 1.0f);
          lo_send(to, "/cubism/b/input", "i", 2);
        }
        if (report.k == 70) lo_send(to, "/cubism/b/input", "s", "index");
      },
      [&](Controls& c) { to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str()); });
  if (to) lo_address_free(to);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(shown.size(), 120u);
  EXPECT_EQ(result.stats.input_switches, 2);
  int first_b = -1, last_b = -1;
  for (const Shown& s : shown) {
    EXPECT_EQ(s.input, 0);
    if (s.look == kColour) {
      if (first_b < 0) first_b = static_cast<int>(s.k);
      last_b = static_cast<int>(s.k);
    } else {
      EXPECT_EQ(s.look, kIndex) << "frame " << s.k;
    }
  }
  // From a frame or a few after the trigger (an OSC message's way) to as long after the second.
  EXPECT_GT(first_b, 20);
  EXPECT_LT(first_b, 45);
  EXPECT_GT(last_b, 65);
  EXPECT_LT(last_b, 95);
  EXPECT_EQ(shown.back().look, kIndex);
}

// Layer b's own input replayed: the live run above recorded, rendered with
// the same deck, lays input 2 over input 0 at the same frames (each frame's
// look read back, frame for frame).
TEST(InputBank, RenderReplaysLayerBsOwnInputFrameForFrame) {
  test::TempFolder folder("input-bank-b-replay");
  SessionOptions o;
  o.deck_file = write_deck(folder);
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.panel = false;
  o.frames = 100;
  o.record_controls = (folder.path() / "controls.jsonl").string();
  lo_address to = nullptr;
  std::vector<Look> live_looks, rendered_looks;
  capture::IndexReading reading;
  const SessionResult live = run_live(
      o,
      [&](FrameReport& report) {
        live_looks.push_back(look_of(report.target->read_back(), reading));
        if (report.k == 20) {
          lo_send(to, "/cubism/mix/crossfade", "f", 1.0f);
          lo_send(to, "/cubism/b/input", "i", 2);
        }
        if (report.k == 60) lo_send(to, "/cubism/b/input", "s", "index");
      },
      [&](Controls& c) { to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str()); });
  if (to) lo_address_free(to);
  ASSERT_EQ(live.exit_code, 0) << live.error;
  ASSERT_EQ(live.stats.input_switches, 2);

  SessionOptions r;
  r.deck_file = o.deck_file;
  r.controls_file = o.record_controls;
  r.fps = 25.0;
  r.lookahead = 6;
  r.past = 10;
  r.presets_folder = "/nonexistent";
  const SessionResult render = run_render(
      r, [&](FrameReport& report) { rendered_looks.push_back(look_of(report.target->read_back(), reading)); });
  ASSERT_EQ(render.exit_code, 0) << render.error;
  EXPECT_EQ(render.stats.input_switches, 2);
  ASSERT_EQ(rendered_looks.size(), live_looks.size());
  int over = 0;
  for (std::size_t k = 0; k < live_looks.size(); ++k) {
    EXPECT_EQ(rendered_looks[k], live_looks[k]) << "frame " << k;
    over += live_looks[k] == kColour;
  }
  EXPECT_GT(over, 10);  // layer b's input was over the picture for a while
}

// A replayed freeze holds the shown input's time in the render (the bank's
// other inputs have no frame lines of their own; their render clocks hold),
// and the render goes on after it is released.
TEST(InputBank, RenderHoldsABankInputWhileAReplayedFreezeHolds) {
  test::TempFolder folder("input-bank-freeze");
  SessionOptions o;
  o.deck_file = write_deck(folder);
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.panel = false;
  o.frames = 90;
  o.record_controls = (folder.path() / "controls.jsonl").string();
  lo_address to = nullptr;
  const SessionResult live = run_live(
      o,
      [&](FrameReport& report) {
        if (report.k == 10) lo_send(to, "/cubism/input", "i", 2);
        if (report.k == 30) lo_send(to, "/cubism/freeze", "i", 1);
        if (report.k == 60) lo_send(to, "/cubism/freeze", "i", 0);
      },
      [&](Controls& c) { to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str()); });
  if (to) lo_address_free(to);
  ASSERT_EQ(live.exit_code, 0) << live.error;

  SessionOptions r;
  r.deck_file = o.deck_file;
  r.controls_file = o.record_controls;
  r.fps = 25.0;
  r.lookahead = 6;
  r.past = 10;
  r.presets_folder = "/nonexistent";
  std::vector<Shown> rendered;
  const SessionResult render = run_render(r, [&](FrameReport& report) {
    Shown s;
    s.k = report.k;
    s.t = report.t;
    s.input = report.input;
    rendered.push_back(s);
  });
  ASSERT_EQ(render.exit_code, 0) << render.error;
  ASSERT_EQ(rendered.size(), 90u);
  int held = 0, moved_after = 0;
  for (std::size_t k = 1; k < rendered.size(); ++k) {
    if (rendered[k].input != 2 || rendered[k - 1].input != 2) continue;
    if (k > 30 && k < 60 && rendered[k].t == rendered[k - 1].t) ++held;
    if (k > 70 && rendered[k].t > rendered[k - 1].t) ++moved_after;
  }
  EXPECT_GT(held, 15) << "input 2's t held while frozen";
  EXPECT_GT(moved_after, 10) << "and moved on after";
}

// An input of another aspect is fitted into the output's size: a 4:1
// picture in a square has black bars above and below, its content between.
TEST(InputBank, AnInputOfAnotherAspectIsLetterboxed) {
  std::unique_ptr<capture::FrameSource> fitted = letterboxed(test::open_source("synth:pan?size=160x40", false), 80, 80);
  EXPECT_EQ(fitted->describe().width, 80);
  EXPECT_EQ(fitted->describe().height, 80);
  const capture::NextResult next = fitted->next(std::chrono::seconds(5));
  ASSERT_EQ(next.status, capture::NextStatus::frame) << next.message;
  ASSERT_EQ(next.frame.width, 80);
  const capture::PixelBuffer& picture = *next.frame.pixels;
  auto row_sum = [&](int y) {
    long sum = 0;
    for (int x = 0; x < 80; ++x)
      for (int c = 0; c < 3; ++c) sum += picture.pixel(x, y)[c];
    return sum;
  };
  for (int y : {0, 10, 29, 50, 79}) EXPECT_EQ(row_sum(y), 0) << "row " << y;  // the bars: 30 rows each
  for (int y : {31, 40, 48}) EXPECT_GT(row_sum(y), 0) << "row " << y;        // the picture, 80x20
  // The same size: the source itself.
  std::unique_ptr<capture::FrameSource> same = test::open_source("synth:pan?size=80x80", false);
  capture::FrameSource* raw = same.get();
  EXPECT_EQ(letterboxed(std::move(same), 80, 80).get(), raw);
}

// mix.quantize holds a style switch and a preset recall to the next beat
// (bar) of the tempo, and lets them through there; off, they go at once.
TEST(Quantize, StyleSwitchesAndPresetRecallsWaitForTheBeat) {
  live::ParamSet params;
  const BankParamIds ids = declare_bank_params(params);
  Controls controls(params);
  controls.quantize_by(ids.quantize);
  ASSERT_EQ(params.set_text("mix.quantize=beat"), "");
  // The tempo at rest: 120 bpm, beat 0 at time 0, a beat every 0.5 s.
  constexpr std::int64_t kMs = 1'000'000;
  controls.act(controllers::ActionKind::style, -1.0, "voronoi");
  EXPECT_FALSE(controls.before_slice(0.0, 100 * kMs).switch_style);  // beat 0.2: held to beat 1
  EXPECT_FALSE(controls.before_slice(1.0, 450 * kMs).switch_style);
  const FrameActions on_the_beat = controls.before_slice(2.0, 510 * kMs);
  EXPECT_TRUE(on_the_beat.switch_style);
  EXPECT_EQ(on_the_beat.style.view(), "voronoi");
  EXPECT_FALSE(controls.before_slice(3.0, 520 * kMs).switch_style);  // once
  ASSERT_EQ(params.set_text("mix.quantize=bar"), "");
  controls.act(controllers::ActionKind::style, -1.0, "mosaic");
  EXPECT_FALSE(controls.before_slice(4.0, 1600 * kMs).switch_style);  // beat 3.2: held to beat 4
  EXPECT_TRUE(controls.before_slice(5.0, 2010 * kMs).switch_style);
  ASSERT_EQ(params.set_text("mix.quantize=off"), "");
  controls.act(controllers::ActionKind::style, -1.0, "voronoi");
  EXPECT_TRUE(controls.before_slice(6.0, 2100 * kMs).switch_style);
}

// MIDI notes trigger inputs through the bindings (`action = "input"`,
// `target` a number or a name), and a cue; a target that is missing or
// out of range is the binding file's one line.
TEST(Bindings, NotesTriggerInputsByNumberOrNameAndCueThem) {
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"input\"\ntarget = 2\n"
                                        "[[binding]]\nmidi = \"note\"\nnumber = 37\naction = \"input\"\ntarget = \"ball\"\n"
                                        "[[binding]]\nmidi = \"note\"\nnumber = 38\naction = \"cue\"\ntarget = 1\n",
                                        "b.toml", bindings),
            "");
  live::ParamSet params;
  declare_bank_params(params);
  controllers::ControlRouter router(params);
  ASSERT_EQ(router.set_bindings(bindings), "");
  auto note = [](int number) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::midi;
    e.device.assign("cubism");
    for (int b : {0x90, number, 100}) e.bytes[e.byte_count++] = static_cast<std::uint8_t>(b);
    return e;
  };
  for (int number : {36, 37, 38}) router.handle(note(number), -1, 0);
  std::vector<controllers::AppliedChange> applied;
  std::vector<controllers::Action> actions;
  router.apply(0, applied, actions);
  ASSERT_EQ(actions.size(), 3u);
  EXPECT_EQ(actions[0].kind, controllers::ActionKind::input);
  EXPECT_EQ(actions[0].target, "2");
  EXPECT_EQ(actions[1].target, "ball");
  EXPECT_EQ(actions[2].kind, controllers::ActionKind::cue);
  EXPECT_EQ(actions[2].target, "1");
  EXPECT_NE(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"input\"\n", "b.toml", bindings)
                .find("an input or cue action needs `target`"),
            std::string::npos);
  EXPECT_NE(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"input\"\ntarget = -3\n",
                                        "b.toml", bindings)
                .find("0 .. 999"),
            std::string::npos);
}

TEST(Deck, ABadKeyIsOneClearLine) {
  Deck deck;
  const std::string error =
      parse_deck("[[scene]]\ninput = \"synth:ball\"\nstyle = \"mosaic\"\nduration = 3\n", "deck.toml", ".", "", deck);
  EXPECT_NE(error.find("deck.toml:4:1: scene 1: unknown key \"duration\""), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  EXPECT_NE(parse_deck("[transport]\ntempo = 2\n[[scene]]\ninput = \"synth:ball\"\n", "d", ".", "", deck).find(
                "transport: unknown key \"tempo\""),
            std::string::npos);
  EXPECT_NE(parse_deck("[[scene]]\ninput = \"synth:ball\"\nloop = 1\n", "d", ".", "", deck).find("scene 1.loop: expected true or false"),
            std::string::npos);
  EXPECT_NE(parse_deck("[[scene]]\nname = \"a\"\ninput = \"synth:ball\"\n[[scene]]\nname = \"a\"\ninput = \"synth:pan\"\n",
                       "d", ".", "", deck)
                .find("the name \"a\" is taken"),
            std::string::npos);
  EXPECT_NE(parse_deck("[[scene]]\ninput = \"synth:ball\"\nstyle = \"mosiac\"\n", "d", ".", "", deck).find("unknown style"),
            std::string::npos);
  ASSERT_EQ(parse_deck("[transport]\nloop = false\n[[scene]]\nname = \"cam\"\ninput = \"synth:ball\"\n[[scene]]\n"
                       "input = \"synth:pan\"\nloop = true\n",
                       "d", ".", "", deck),
            "");
  ASSERT_EQ(deck.scenes.size(), 2u);
  EXPECT_FALSE(deck.scenes[0].transport.loop);
  EXPECT_TRUE(deck.scenes[1].transport.loop);
  EXPECT_EQ(find_deck_input(deck.scenes, "cam"), 0u);
  EXPECT_EQ(find_deck_input(deck.scenes, "1"), 1u);
  EXPECT_EQ(find_deck_input(deck.scenes, "2"), std::nullopt);
  EXPECT_EQ(find_deck_input(deck.scenes, "synth:pan"), 1u);
}

TEST(Deck, TheExampleDeckReads) {
  Deck deck;
  ASSERT_EQ(load_deck(std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "deck.toml", "/nonexistent", deck), "");
  ASSERT_EQ(deck.scenes.size(), 3u);
  EXPECT_EQ(deck.scenes[1].config.name, "ball");
  EXPECT_EQ(deck.scenes[2].config.style_b, "mosaic");
}

TEST(Deck, TheCommandLineSaysABadDeckInOneLineWithStatus2) {
  test::TempFolder folder("bad-deck");
  const std::string path = (folder.path() / "deck.toml").string();
  std::ofstream(path) << "[[scene]]\ninput = \"synth:ball\"\ncolour = \"red\"\n";
  const test::CommandResult run = test::run_cubism("live --deck " + path + " --frames 3 --no-midi --osc-port -1");
  EXPECT_EQ(run.status, 2) << run.output;
  EXPECT_NE(run.output.find("deck.toml:3:1: scene 1: unknown key \"colour\""), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find('\n'), run.output.size() - 1) << run.output;  // one line
  const test::CommandResult both =
      test::run_cubism("live --deck " + path + " --input synth:ball --frames 3 --no-midi --osc-port -1");
  EXPECT_EQ(both.status, 2) << both.output;
}

// The performer's window with a bank (`--control-monitor window`, under the
// suite's Xvfb): the output window opens beside it and the cued input's own
// picture is what the "cued" preview is given: nothing before the cue, the
// grey input 1 after /cubism/cue 1 while input 0 is shown, then the colour
// input 2 after /cubism/cue ball.
TEST(InputBank, ThePerformersScreenPreviewsTheCuedInput) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  test::TempFolder folder("input-bank-cue");
  SessionOptions o;
  o.deck_file = write_deck(folder);
  o.window = true;
  o.control_monitor = "window";
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.frames = 110;
  lo_address to = nullptr;
  struct Preview {
    std::int64_t k;
    int input;
    bool cued;
    Look look;
  };
  std::vector<Preview> previews;
  const SessionResult result = run_live(
      o,
      [&](FrameReport& report) {
        Preview p{report.k, report.input, report.cued != nullptr, kIndex};
        capture::IndexReading reading;
        // read_back binds the target's framebuffer (GL state), it changes nothing of the picture.
        if (report.cued) p.look = look_of(const_cast<render::RenderTarget*>(report.cued)->read_back(), reading);
        previews.push_back(p);
        if (report.k == 20) lo_send(to, "/cubism/cue", "i", 1);
        if (report.k == 60) lo_send(to, "/cubism/cue", "s", "ball");
      },
      [&](Controls& c) { to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str()); });
  if (to) lo_address_free(to);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(previews.size(), 110u);
  EXPECT_EQ(result.stats.input_switches, 0) << "a cue switches nothing";
  int first_grey = -1, first_colour = -1;
  for (const Preview& p : previews) {
    EXPECT_EQ(p.input, 0) << "frame " << p.k;
    if (p.k <= 20) {
      EXPECT_FALSE(p.cued) << "frame " << p.k << ": a preview before the cue";
      continue;
    }
    if (!p.cued) continue;  // the OSC message on its way
    if (p.look == kGrey && first_grey < 0) first_grey = static_cast<int>(p.k);
    if (p.look == kColour && first_colour < 0) first_colour = static_cast<int>(p.k);
    if (first_colour < 0) {
      EXPECT_EQ(p.look, kGrey) << "frame " << p.k << ": input 1 is cued";
    } else {
      EXPECT_EQ(p.look, kColour) << "frame " << p.k << ": input 2 is cued";
    }
  }
  EXPECT_GT(first_grey, 20);
  EXPECT_LT(first_grey, 45);
  EXPECT_GT(first_colour, 60);
  EXPECT_LT(first_colour, 85);
}

// A deck scene's `set` may name the bank's own parameters: the switch into
// that scene. They are kept apart from the scene's other values (which its
// prepare() checks against the styles'), checked when the deck is read.
TEST(Deck, ASceneSetNamesTheBanksFadeAndQuantizeForTheSwitchIntoIt) {
  Deck deck;
  ASSERT_EQ(parse_deck("[[scene]]\ninput = \"synth:ball\"\n[[scene]]\ninput = \"synth:pan\"\n"
                       "set = [\"mix.input_fade=2\", \"post.saturation=0\", \"mix.quantize=bar\"]\n",
                       "d", ".", "", deck),
            "");
  ASSERT_EQ(deck.scenes.size(), 2u);
  EXPECT_TRUE(deck.scenes[0].bank_sets.empty());
  EXPECT_EQ(deck.scenes[1].bank_sets, (std::vector<std::string>{"mix.input_fade=2", "mix.quantize=bar"}));
  EXPECT_EQ(deck.scenes[1].config.sets, (std::vector<std::string>{"post.saturation=0"}));
  const std::string too_long =
      parse_deck("[[scene]]\ninput = \"synth:ball\"\nset = [\"mix.input_fade=11\"]\n", "d", ".", "", deck);
  EXPECT_NE(too_long.find("d:3:8: scene 1.set: "), std::string::npos) << too_long;
  EXPECT_NE(too_long.find("mix.input_fade"), std::string::npos) << too_long;
  EXPECT_NE(parse_deck("[[scene]]\ninput = \"synth:ball\"\nset = [\"mix.quantize=bars\"]\n", "d", ".", "", deck)
                .find("scene 1.set: "),
            std::string::npos);
  // An installation has no input bank: its scenes' `set` cannot name them.
  InstallConfig install;
  const std::string no_bank = parse_install_config(
      "[[scene]]\ninput = \"synth:ball\"\nstyle = \"mosaic\"\nduration = 3\nset = [\"mix.input_fade=2\"]\n", "site.toml",
      ".", install);
  EXPECT_NE(no_bank.find("site.toml:5:8: scene 1.set: "), std::string::npos) << no_bank;
}

// A scene's own mix.input_fade is the crossfade into it: the switch to the
// grey input (its scene sets 0.4 s) crossfades, the switches to the others
// (the command line's 0: a cut) cut, until the knob (input 0's, passed on
// to every scene) moves the fade for all of them.
TEST(InputBank, ASceneOwnInputFadeIsTheCrossfadeIntoIt) {
  test::TempFolder folder("input-bank-own-fade");
  const std::string recordings = test::recordings_folder().string();
  const std::string deck = (folder.path() / "deck.toml").string();
  std::ofstream(deck) << "[[scene]]\nname = \"index\"\ninput = \"synth:index?fps=25\"\nstyle = \"mosaic\"\nset = ["
                      << kIdentity << "]\n\n[[scene]]\nname = \"mandel\"\ninput = \"" << recordings
                      << "/mandelbrot-640x480.mp4\"\nset = [" << kIdentity
                      << ", \"post.saturation=0\", \"mix.input_fade=0.4\"]\n\n[[scene]]\nname = \"ball\"\ninput = \""
                      << recordings << "/ball-320x240.mp4\"\nset = [" << kIdentity << "]\n";
  SessionOptions o;
  o.deck_file = deck;
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.panel = false;
  constexpr int kPerTrigger = 25;
  // Frame 30 on, one a second: to mandel (its own fade), ball and index (cuts), then
  // the knob to 0.4 s and ball again (a crossfade now).
  const int targets[] = {1, 2, 0, 2};
  o.frames = 30 + kPerTrigger * 5;
  lo_address to = nullptr;
  std::size_t sent = 0;
  std::int64_t knob_frame = -1;
  std::vector<Shown> shown;
  const SessionResult result = run_live(
      o,
      [&](FrameReport& report) {
        Shown s;
        s.k = report.k;
        s.input = report.input;
        s.fade = report.input_fade;
        s.look = look_of(report.target->read_back(), s.reading);
        shown.push_back(s);
        if (report.k >= 30 && (report.k - 30) % kPerTrigger == 0 && sent < std::size(targets)) {
          if (sent == 3) {
            lo_send(to, "/cubism/mix/input_fade/raw", "f", 0.4f);
            knob_frame = report.k;
          }
          lo_send(to, "/cubism/input", "i", targets[sent++]);
        }
      },
      [&](Controls& c) {
        if (c.osc()) to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str());
      });
  if (to) lo_address_free(to);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(sent, std::size(targets));
  ASSERT_GT(knob_frame, 0);
  EXPECT_EQ(result.stats.input_switches, 4);
  std::int64_t into_mandel = 0, into_others = 0, after_knob = 0;
  for (const Shown& s : shown) {
    if (!(s.fade > 0.0f && s.fade < 1.0f)) {
      EXPECT_EQ(static_cast<int>(s.look), s.input) << "frame " << s.k;
      continue;
    }
    if (s.k > knob_frame) ++after_knob;
    else if (s.input == 1) ++into_mandel;
    else ++into_others;
  }
  // 0.4 s at 25 fps: about ten frames (more on a slow frame loop, never none).
  EXPECT_GE(into_mandel, 4);
  EXPECT_EQ(into_others, 0) << "the switches to ball and index cut";
  EXPECT_GE(after_knob, 4) << "the knob's 0.4 s holds for ball too";
  EXPECT_EQ(shown.back().input, 2);
}

// A style line of a bank's log names the input it took effect in, written
// and read back; a line without it (an older log) names none; a bad one is
// its line's one message.
TEST(ControlLog, AStyleLineNamesTheBankInputItTookEffectIn) {
  test::TempFolder folder("style-line-input");
  const std::filesystem::path path = folder.path() / "log.jsonl";
  live::ParamSet params;
  {
    controllers::ControlLogWriter writer;
    ASSERT_EQ(writer.open(path), "");
    controllers::Action style;
    style.kind = controllers::ActionKind::style;
    style.target.assign("voronoi");
    EXPECT_EQ(writer.action(1.0, style, 2), 1);
    EXPECT_EQ(writer.action(2.0, style), 2);
  }
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(path, params, events), "");
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].input, 2);
  EXPECT_EQ(events[1].input, -1);
  const controllers::ControlReplay replay(events);
  EXPECT_EQ(replay.action_input(1), 2);
  EXPECT_EQ(replay.action_input(2), -1);
  EXPECT_TRUE(replay.is_action_line(2));
  EXPECT_FALSE(replay.is_action_line(3));
  const std::string bad = controllers::parse_control_log(
      R"({"t": 1.0, "source": "action", "action": "style", "target": "mosaic", "input": -1})", "log", params, events);
  EXPECT_EQ(bad, "log:1: \"input\" must be an input's number, 0 .. 999");
}

// Two scenes of one synthetic input ("a" and "b", the index pattern drawn
// as it is, style switches cut): which of them shows is the report's input,
// which style it shows its look (the pattern reads under the identity
// mosaic, not under voronoi).
std::string write_twin_deck(const test::TempFolder& folder) {
  const std::string path = (folder.path() / "twins.toml").string();
  std::ofstream deck(path);
  for (const char* name : {"a", "b"})
    deck << "[[scene]]\nname = \"" << name << "\"\ninput = \"synth:index?fps=25\"\nstyle = \"mosaic\"\nset = ["
         << kIdentity << ", \"mix.switch_time=0\"]\n\n";
  return path;
}

SessionOptions twin_render(const std::string& deck, const std::string& log) {
  SessionOptions r;
  r.deck_file = deck;
  r.controls_file = log;
  r.fps = 25.0;
  r.lookahead = 6;
  r.past = 10;
  r.presets_folder = "/nonexistent";
  r.progress = false;
  return r;
}

// A bank's log names the input each style line took effect in, and render
// switches that input, and only it, at its line's frame; a line that names
// none (a log of one input, an older log) switches every input. Input 1 is
// shown while input 0 switches to voronoi (frame 10): it keeps mosaic until
// its own line (frame 30); input 0, shown from frame 40, has voronoi; the
// old form (frame 50) turns both back.
TEST(InputBank, RenderSwitchesEachInputsStyleAtTheFrameItsOwnLineSays) {
  test::TempFolder folder("input-bank-style-lines");
  const std::string deck = write_twin_deck(folder), log = (folder.path() / "controls.jsonl").string();
  {
    std::ofstream out(log);
    for (int k = 0; k < 70; ++k) {
      const char* action = k == 0    ? R"("action": "input", "target": "1")"
                           : k == 10 ? R"("action": "style", "target": "voronoi", "input": 0)"
                           : k == 30 ? R"("action": "style", "target": "voronoi", "input": 1)"
                           : k == 40 ? R"("action": "input", "target": "0")"
                           : k == 50 ? R"("action": "style", "target": "mosaic")"
                           : k == 60 ? R"("action": "input", "target": "1")"
                                     : nullptr;
      if (action) out << "{\"t\": " << k << ".0, \"source\": \"action\", " << action << "}\n";
      out << "{\"t\": " << k << ".0, \"source\": \"frame\"}\n";
    }
  }
  std::vector<Shown> rendered;
  const SessionResult result = run_render(twin_render(deck, log), [&](FrameReport& report) {
    Shown s;
    s.k = report.k;
    s.input = report.input;
    s.look = look_of(report.target->read_back(), s.reading);
    rendered.push_back(s);
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(rendered.size(), 70u);
  for (const Shown& s : rendered) {
    const int input = s.k < 40 || s.k >= 60 ? 1 : 0;
    const bool voronoi = (s.k >= 30 && s.k < 50);  // input 1 from 30, input 0 (shown from 40) from 10; both until 50
    EXPECT_EQ(s.input, input) << "frame " << s.k;
    if (voronoi) EXPECT_NE(s.look, kIndex) << "frame " << s.k << ": input " << s.input << " shows voronoi";
    else EXPECT_EQ(s.look, kIndex) << "frame " << s.k << ": input " << s.input << " shows mosaic";
  }
}

// A log of a bigger bank rendered with a smaller one: its lines for the
// inputs this bank lacks are said, once, and the render goes on.
TEST(InputBank, ALogNamingAnInputTheBankLacksIsSaid) {
  test::TempFolder folder("input-bank-style-missing");
  const std::string deck = write_twin_deck(folder), log = (folder.path() / "controls.jsonl").string();
  {
    std::ofstream out(log);
    out << R"({"t": 0.0, "source": "action", "action": "style", "target": "voronoi", "input": 5})" << "\n";
    for (int k = 0; k < 5; ++k) out << "{\"t\": " << k << ".0, \"source\": \"frame\"}\n";
  }
  std::int64_t frames = 0;
  const SessionResult result = run_render(twin_render(deck, log), [&](FrameReport&) { ++frames; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(frames, 5);
  live::RecentLog recent;
  ASSERT_TRUE(live::copy_recent_log(recent));
  int said = 0;
  for (std::size_t i = 0; i < recent.count; ++i)
    said += std::string(recent.lines[i].data()).find("names input 5 and this bank has 2 inputs") != std::string::npos;
  EXPECT_EQ(said, 1);
}

// A style switch while input 1 shows and input 0 does not: each scene's
// switch is logged at the frame it took effect there (input 0's, unseen,
// too), and the render shows, frame for frame, the input and the style
// the live run showed. Live, each input's switch waits for its own style
// to catch up, in either order (seconds apart on a loaded machine): the
// show goes back to input 0 once input 0 has switched and input 1 has shown
// voronoi for 25 frames. Frames near a stand-in (the shared synthetic
// input skipped one under load) hold no readable pattern live: not compared.
TEST(InputBank, RenderReplaysEachInputsStyleSwitchAtItsOwnFrame) {
  test::TempFolder folder("input-bank-style-replay");
  const std::string deck = write_twin_deck(folder), log = (folder.path() / "controls.jsonl").string();
  SessionOptions o;
  o.deck_file = deck;
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.panel = false;
  o.frames = 1000;  // at most 40 s
  o.record_controls = log;
  lo_address to = nullptr;
  Controls* controls = nullptr;
  std::vector<Shown> live;
  std::vector<bool> near_stand_in;
  std::int64_t voronoi_run = 0, input0_switched = -1, input1_switched = -1, back = -1;
  const SessionResult shown = run_live(
      o,
      [&](FrameReport& report) {
        Shown s;
        s.k = report.k;
        s.input = report.input;
        s.look = look_of(report.target->read_back(), s.reading);
        live.push_back(s);
        near_stand_in.push_back(report.near_stand_in);
        if (report.k == 10) lo_send(to, "/cubism/input", "i", 1);
        if (report.k == 30) lo_send(to, "/cubism/style", "s", "voronoi");
        // Input 0's switch lists its presets for the performer (Controls::set_style).
        if (input0_switched < 0 && controls->presets().style() == "voronoi") input0_switched = report.k;
        if (report.k > 30 && s.input == 1) voronoi_run = s.look != kIndex ? voronoi_run + 1 : 0;
        if (voronoi_run == 3 && input1_switched < 0) input1_switched = report.k - 2;
        if (back < 0 && voronoi_run >= 25 && input0_switched >= 0) {
          lo_send(to, "/cubism/input", "i", 0);
          back = report.k;
        }
        report.quit = back >= 0 && report.k >= back + 40;
      },
      [&](Controls& c) {
        controls = &c;
        to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str());
      });
  if (to) lo_address_free(to);
  ASSERT_EQ(shown.exit_code, 0) << shown.error;
  ASSERT_GE(back, 0) << "input 0 switched at frame " << input0_switched << ", input 1 at " << input1_switched << " of "
                     << live.size();

  // The log: one style line an input, each naming it; and input 0's times, frame by frame.
  std::ifstream log_file(log);
  std::string line;
  int style_lines[2] = {0, 0};
  std::vector<double> frame_t;
  while (std::getline(log_file, line)) {
    if (line.find("\"action\": \"style\"") != std::string::npos) {
      for (int input : {0, 1}) style_lines[input] += line.find("\"input\": " + std::to_string(input)) != std::string::npos;
    }
    if (line.find("\"source\": \"frame\"") != std::string::npos) frame_t.push_back(std::stod(line.substr(6)));
  }
  EXPECT_EQ(style_lines[0], 1);
  EXPECT_EQ(style_lines[1], 1);
  ASSERT_EQ(frame_t.size(), live.size());

  std::vector<Shown> rendered;
  const SessionResult result = run_render(twin_render(deck, log), [&](FrameReport& report) {
    Shown s;
    s.k = report.k;
    s.input = report.input;
    s.look = look_of(report.target->read_back(), s.reading);
    rendered.push_back(s);
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(rendered.size(), live.size());
  std::int64_t compared = 0, voronoi = 0;
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    // A frame whose input-0 time the live clock held (the analysis behind):
    // the replay, by t, takes its lines a frame early. Not this test's.
    const bool held = (k > 0 && frame_t[k] == frame_t[k - 1]) || (k + 1 < frame_t.size() && frame_t[k + 1] == frame_t[k]);
    if (held || near_stand_in[k]) continue;
    ++compared;
    voronoi += live[k].look != kIndex;
    EXPECT_EQ(rendered[k].input, live[k].input) << "frame " << k;
    EXPECT_EQ(rendered[k].look == kIndex, live[k].look == kIndex)
        << "frame " << k << ": input " << live[k].input << (live[k].look == kIndex ? " showed mosaic" : " showed voronoi")
        << " live";
  }
  EXPECT_GT(compared, static_cast<std::int64_t>(rendered.size()) / 2);
  EXPECT_GT(voronoi, 20);  // of input 1's 25 frames and input 0's 40
  std::printf("%zu frames, %lld compared, %lld of them voronoi; switched live: input 0 at frame %lld, input 1 at %lld\n",
              rendered.size(), static_cast<long long>(compared), static_cast<long long>(voronoi),
              static_cast<long long>(input0_switched), static_cast<long long>(input1_switched));
}

// The performer's screen with a bank: the layer previews are the shown
// input's layers (every scene has a layer b, at half the crossfader, so
// layer a is drawn apart): input 0's index pattern, then, once input 1 is
// shown, the colour ball; and layer b's preview is layer b's own input
// where /cubism/b/input gave it one (the ball over input 0).
TEST(InputBank, ThePerformersLayerPreviewsAreTheShownInputs) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  test::TempFolder folder("input-bank-layers");
  const std::string deck_path = (folder.path() / "layers.toml").string();
  {
    std::ofstream deck(deck_path);
    deck << "[[scene]]\nname = \"index\"\ninput = \"synth:index?fps=25\"\nstyle = \"mosaic\"\nstyle_b = \"mosaic\"\n"
         << "set = [" << kIdentity << ", \"mix.crossfade=0.5\"]\n\n"
         << "[[scene]]\nname = \"ball\"\ninput = \"" << (test::recordings_folder() / "ball-320x240.mp4").string()
         << "\"\nstyle = \"mosaic\"\nstyle_b = \"mosaic\"\nset = [" << kIdentity << ", \"mix.crossfade=0.5\"]\n";
  }
  SessionOptions o;
  o.deck_file = deck_path;
  o.window = true;
  o.control_monitor = "window";
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = 0;
  o.midi = false;
  o.frames = 100;
  lo_address to = nullptr;
  struct Previews {
    std::int64_t k;
    int input;
    bool a, b;
    Look look_a = kIndex, look_b = kIndex;
  };
  std::vector<Previews> previews;
  const SessionResult result = run_live(
      o,
      [&](FrameReport& report) {
        Previews p{report.k, report.input, report.layer_a != nullptr, report.layer_b != nullptr};
        capture::IndexReading reading;
        // read_back binds the target's framebuffer (GL state), it changes nothing of the picture.
        if (p.a) p.look_a = look_of(const_cast<render::RenderTarget*>(report.layer_a)->read_back(), reading);
        if (p.b) p.look_b = look_of(const_cast<render::RenderTarget*>(report.layer_b)->read_back(), reading);
        previews.push_back(p);
        if (report.k == 20) lo_send(to, "/cubism/input", "i", 1);
        if (report.k == 50) lo_send(to, "/cubism/input", "i", 0);
        if (report.k == 55) lo_send(to, "/cubism/b/input", "i", 1);
      },
      [&](Controls& c) { to = lo_address_new("127.0.0.1", std::to_string(c.osc()->port()).c_str()); });
  if (to) lo_address_free(to);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(previews.size(), 100u);
  int ball_a = 0, index_a = 0, ball_b = 0;
  bool b_input_seen = false;
  for (const Previews& p : previews) {
    ASSERT_TRUE(p.a) << "frame " << p.k << ": layer a has a preview (drawn apart: b shows)";
    ASSERT_TRUE(p.b) << "frame " << p.k;
    // Layer a: the shown input's, whichever it is.
    EXPECT_EQ(p.look_a, p.input == 1 ? kColour : kIndex) << "frame " << p.k << " shows input " << p.input;
    (p.input == 1 ? ball_a : index_a) += 1;
    if (p.k > 55 && p.input == 0 && p.look_b == kColour) b_input_seen = true;
    if (b_input_seen) {
      EXPECT_EQ(p.look_b, kColour) << "frame " << p.k << ": layer b's own input is the ball";
      ++ball_b;
    } else if (p.input == 0) {
      EXPECT_NE(p.look_b, kColour) << "frame " << p.k << ": input 0's own layer b";
    }
  }
  EXPECT_GT(ball_a, 15);
  EXPECT_GT(index_a, 40);
  EXPECT_GT(ball_b, 20);
}

}  // namespace
}  // namespace cubism::app
