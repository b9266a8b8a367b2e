// The one frame loop: nothing ends a show by accident. What a step throws
// mid-frame is one message; live goes on with the next frame, render stops
// with status 1 and the message. What a run cannot hold (a cube deeper than
// the GL's texture layers) is bad input, refused before the first frame.
#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "app/session.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

app::SessionOptions options(std::int64_t frames) {
  app::SessionOptions o;
  o.input = "synth:ball?size=160x120&fps=25";
  o.style = "mosaic";
  o.window = false;
  o.frames = frames;
  o.lookahead = 3;
  o.past = 10;
  o.presets_folder = "/nonexistent";
  o.osc_port = -1;
  o.midi = false;
  return o;
}

TEST(FrameLoop, LiveGoesOnPastAFrameThatThrew) {
  std::int64_t presented = 0;
  const app::SessionResult result = app::run_live(options(20), [&](app::FrameReport& r) {
    ++presented;
    if (r.k == 5) throw std::runtime_error("a texture could not be made");
  });
  EXPECT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(presented, 20) << "every frame after the one that threw was presented";
  EXPECT_EQ(result.stats.frames_out, 20);
}

TEST(FrameLoop, RenderStopsAtAFrameThatThrewWithItsMessage) {
  std::int64_t presented = 0;
  const app::SessionResult result = app::run_render(options(20), [&](app::FrameReport& r) {
    ++presented;
    if (r.k == 5) throw std::runtime_error("a texture could not be made");
  });
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_EQ(result.error, "frame 5: a texture could not be made");
  EXPECT_EQ(presented, 6);
}

TEST(FrameLoop, ACubeBeyondTheTextureLayersIsBadInputBeforeTheFirstFrame) {
  app::SessionOptions o = options(5);
  o.past = 3000;
  o.lookahead = 600;
  std::int64_t presented = 0;
  const app::SessionResult result = app::run_render(o, [&](app::FrameReport&) { ++presented; });
  EXPECT_EQ(result.exit_code, 2) << result.error;
  EXPECT_NE(result.error.find("texture layers"), std::string::npos) << result.error;
  EXPECT_EQ(presented, 0);
}

TEST(FrameLoop, AMissingMonitorIsBadInputByItsKindNotItsWording) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  app::SessionOptions o = options(5);
  o.window = true;
  o.fullscreen = true;
  o.monitor = "NoSuchMonitor";
  const app::SessionResult result = app::run_live(o);
  EXPECT_EQ(result.exit_code, 2) << result.error;
}

}  // namespace
}  // namespace cubism
