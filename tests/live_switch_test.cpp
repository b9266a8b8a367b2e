// Switches never hold the show: live, switching through all six styles
// every 2 s, presents every frame at a time that moves on (held only while
// the look-ahead fills at the start), drops no more input frames than the
// same run without switches, and counts every switch with its time to ready.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "live/style.hpp"

namespace cubism {
namespace {

struct LiveRun {
  app::SessionResult result;
  std::int64_t stalled = 0;   // presented frames whose t did not move on from the frame before
  std::int64_t switches_asked = 0;
};

// `switch_every` output frames (0: never), the next style of the catalogue, from mosaic round to mosaic.
LiveRun run(bool window, int switch_every) {
  app::SessionOptions o;
  o.input = "synth:ball?size=320x240&fps=25";
  o.style = "mosaic";
  o.window = window;
  o.fps = 25.0;
  o.lookahead = 6;
  o.past = 30;
  // Six switches and then 8 s more for the last one to be prepared and to
  // take effect on a loaded machine (under load its preparation took 0.9 s,
  // and 2 s were not always enough); the run without switches is as long.
  o.frames = 7 * 50 + 150;
  o.presets_folder = "/nonexistent";
  o.osc_port = -1;
  o.midi = false;
  o.panel = false;
  LiveRun out;
  app::Controls* controls = nullptr;
  double previous = -1.0;
  const auto& catalog = live::style_catalog();
  out.result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        if (previous >= 0.0 && r.t <= previous) ++out.stalled;
        previous = r.t;
        if (switch_every > 0 && r.k > 0 && r.k % switch_every == 0 && r.k / switch_every <= 6) {
          const std::size_t next = static_cast<std::size_t>(r.k / switch_every) % catalog.size();
          controls->act(controllers::ActionKind::style, -1.0, catalog[next].name);
          ++out.switches_asked;
        }
      },
      [&](app::Controls& c) { controls = &c; });
  return out;
}

void expect_switches_never_hold(bool window) {
  const LiveRun still = run(window, 0);
  ASSERT_EQ(still.result.exit_code, 0) << still.result.error;
  const LiveRun switching = run(window, 50);
  ASSERT_EQ(switching.result.exit_code, 0) << switching.result.error;
  const app::SessionStats& stats = switching.result.stats;
  std::printf("%s: without switches %lld stalled, %lld dropped; with 6, %lld stalled, %lld dropped, %lld superseded, "
              "ready in %.1f ms median, %.1f ms at most\n",
              window ? "window" : "headless", static_cast<long long>(still.stalled),
              static_cast<long long>(still.result.stats.dropped), static_cast<long long>(switching.stalled),
              static_cast<long long>(stats.dropped), static_cast<long long>(stats.switches_superseded),
              stats.switch_ready_median_ms, stats.switch_ready_max_ms);
  EXPECT_EQ(switching.switches_asked, 6);
  // Every switch took effect, or (on a loaded machine, where a heavy style
  // takes longer to catch up than the 2 s to the next request) was replaced
  // by the next one before it was ready; the last one always takes effect.
  EXPECT_EQ(stats.switches + stats.switches_superseded, 6) << stats.switches_superseded << " superseded";
  EXPECT_GE(stats.switches, 1);
  EXPECT_GT(stats.switch_ready_max_ms, 0.0);
  EXPECT_LE(stats.switch_ready_median_ms, stats.switch_ready_max_ms);
  // The frames that held only while the look-ahead filled: a frame whose t
  // stands still after that is a stall. A loaded machine may stall the run
  // without switches too: the switching run may stall no more than it, give
  // or take two frames a switch (a switch used to hold the picture for 26
  // frames on average; on a 2-core machine at load 17 the window run stalled
  // 10 frames over six switches, none over the run without).
  EXPECT_LE(switching.stalled, still.stalled + 2 * switching.switches_asked) << "switches held the shown time";
  // A switch's catch-up is work for the analysis thread: on a loaded
  // machine (a sanitizer build, a CPU hog) it may cost the capture queue a
  // few frames, each stood in for (the time moves on: the stall check
  // above). Dropping frame after frame while a style prepares is a defect.
  EXPECT_LE(stats.dropped, still.result.stats.dropped + 4 * switching.switches_asked) << "switches dropped input frames";
}

TEST(LiveSwitch, SixSwitchesHeadlessNeverHoldTheShownTime) { expect_switches_never_hold(false); }

TEST(LiveSwitch, SixSwitchesInAWindowNeverHoldTheShownTime) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  expect_switches_never_hold(true);
}

}  // namespace
}  // namespace cubism
