// A live show's style switch replays frame for frame: `render --controls`
// of the run's control log (and its input) shows exactly the frames the
// show presented, whichever style the switch goes to. Two things live
// decided by its timing: the frame the switched-to style caught up from
// (counted back from the newest frame when the analysis thread began the
// switch: a Mondrian's growth and the impressionist's strokes depend on
// it), now logged with the switch and followed; and the crossfade's
// progress, which ran on the steady clock and now runs on the shown time.
// Each failed about one run in two under load before (--gtest_repeat=5).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <cstdint>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

constexpr int kFrames = 40;
constexpr int kSwitchAt = 8;  // output frame whose controls ask for the switch

// Live for kFrames output frames, switching from mosaic to `style` at
// output frame kSwitchAt, then its render from the log; every presented
// frame must equal the rendered one.
void expect_switch_replays(const std::string& style, double switch_time = 0.0) {
  test::TempFolder dir("switch-replay");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = "synth:ball?size=160x120&fps=25&frames=200";
  live.style = "mosaic";
  live.window = false;
  live.frames = kFrames;
  live.lookahead = 4;
  live.past = 12;
  live.osc_port = -1;
  live.presets_folder = "/nonexistent";
  live.panel = false;
  live.record_controls = log.string();
  live.sets = {"mix.switch_time=" + std::to_string(switch_time)};
  std::vector<capture::PixelBuffer> presented;
  std::vector<double> shown_t;
  app::Controls* controls = nullptr;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        shown_t.push_back(r.t);
        if (r.k == kSwitchAt) controls->act(controllers::ActionKind::style, -1.0, style);
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), static_cast<std::size_t>(kFrames));
  ASSERT_EQ(result.stats.switches, 1) << "the switch took effect within the run";
  {
    // The switch's line names the frame its catch-up began at ("value"), for the replay to begin there too.
    std::ifstream in(log);
    int switches = 0;
    for (std::string line; std::getline(in, line);)
      if (line.find("\"action\": \"style\"") != std::string::npos) {
        ++switches;
        EXPECT_NE(line.find("\"value\": "), std::string::npos) << line;
      }
    EXPECT_EQ(switches, 1);
  }

  app::SessionOptions o = live;
  o.record_controls.clear();
  o.controls_file = log.string();
  o.frames = -1;
  std::vector<capture::PixelBuffer> rendered;
  const app::SessionResult replay =
      app::run_render(o, [&](app::FrameReport& r) { rendered.push_back(r.target->read_back()); });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  int differing = 0;
  for (std::size_t k = 0; k < rendered.size(); ++k)
    if (!std::isinf(test::psnr(rendered[k], presented[k]))) {
      ++differing;
      ADD_FAILURE() << style << ": frame " << k << " (t " << shown_t[k] << ") differs, psnr "
                    << test::psnr(rendered[k], presented[k]);
    }
  EXPECT_EQ(differing, 0);
  if (differing > 0 && std::getenv("SWITCH_REPLAY_DEBUG")) {
    std::ifstream in(log);
    for (std::string line; std::getline(in, line);)
      if (line.find("\"frame\"}") == std::string::npos) std::printf("%s\n", line.c_str());
  }
}

TEST(SwitchReplay, ASwitchToVoronoiReplaysFrameForFrame) { expect_switch_replays("voronoi"); }
TEST(SwitchReplay, ASwitchToImpressionistReplaysFrameForFrame) { expect_switch_replays("impressionist"); }
TEST(SwitchReplay, ASwitchToMondrianReplaysFrameForFrame) { expect_switch_replays("mondrian"); }
TEST(SwitchReplay, ASwitchToShardsReplaysFrameForFrame) { expect_switch_replays("shards"); }
TEST(SwitchReplay, ACrossfadedSwitchToVoronoiReplaysFrameForFrame) { expect_switch_replays("voronoi", 1.0); }

}  // namespace
}  // namespace cubism
