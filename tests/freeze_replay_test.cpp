// A live show frozen by OSC, a parameter changed while frozen, then released,
// recorded (--record-controls) and rendered from its log (render --controls):
// the render equals the show frame for frame. While frozen every frame shows
// the same t, so the log's lines stamped with that t belong to different
// frames; the replay must tell them apart by the frame lines between them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "controllers/control_log.hpp"
#include "controllers/control_router.hpp"
#include "controllers/device_event.hpp"
#include "live/all_params.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using controllers::DeviceEvent;
using controllers::DeviceKind;

DeviceEvent osc(const char* address, double number) {
  DeviceEvent e;
  e.kind = DeviceKind::osc;
  e.address.assign(address);
  e.arguments[0].type = 'f';
  e.arguments[0].number = number;
  e.argument_count = 1;
  return e;
}

// Freeze at frame 4, zoom changed at frame 9 while frozen, released at frame 14.
TEST(FreezeReplay, AChangeWhileFrozenShowsAtTheFrameItShowedLive) {
  constexpr std::int64_t kFreeze = 4, kChange = 9, kRelease = 14, kFrames = 20;
  test::TempFolder dir("freeze-replay");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = "synth:index?frames=60";
  live.window = false;
  live.frames = kFrames;
  live.osc_port = -1;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  std::vector<capture::PixelBuffer> presented;
  std::vector<double> times;
  app::Controls* controls = nullptr;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        times.push_back(r.t);
        // Pushed after frame k, applied before slicing frame k + 1 (as a device thread's would be).
        if (r.k + 1 == kFreeze) controls->inbox().push(osc("/cubism/freeze", 1));
        if (r.k + 1 == kChange) controls->inbox().push(osc("/cubism/mosaic/zoom", 0.8));
        if (r.k + 1 == kRelease) controls->inbox().push(osc("/cubism/freeze", 0));
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), static_cast<std::size_t>(kFrames));
  EXPECT_EQ(times[kFreeze + 1], times[kRelease]) << "frozen from the frame after the freeze through the release's";
  EXPECT_FALSE(std::isinf(test::psnr(presented[kChange - 1], presented[kChange]))) << "the zoom changed the frozen picture";
  EXPECT_TRUE(std::isinf(test::psnr(presented[kFreeze + 1], presented[kChange - 1]))) << "held until the change";

  app::SessionOptions o;
  o.input = live.input;
  o.presets_folder = live.presets_folder;
  o.controls_file = log.string();
  std::vector<capture::PixelBuffer> rendered;
  std::vector<double> rendered_times;
  const app::SessionResult replay = app::run_render(o, [&](app::FrameReport& r) {
    rendered.push_back(r.target->read_back());
    rendered_times.push_back(r.t);
  });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    EXPECT_EQ(rendered_times[k], times[k]) << "frame " << k;
    EXPECT_TRUE(std::isinf(test::psnr(rendered[k], presented[k]))) << "frame " << k;
  }
}

// The replay by itself: lines stamped with one t (a frozen clock's) are fed
// frame by frame, as the frame lines between them say; a log without frame
// lines (hand-written) is still fed by t.
TEST(FreezeReplay, LinesOfOneTAreFedAtTheirOwnFrames) {
  live::AllParams all;
  controllers::ControlRouter router(all.params);
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::parse_control_log(
                "{\"t\": 5.0, \"source\": \"frame\"}\n"
                "{\"t\": 5.0, \"source\": \"param\", \"name\": \"post.brightness\", \"value\": 0.1}\n"
                "{\"t\": 5.0, \"source\": \"frame\"}\n"
                "{\"t\": 5.0, \"source\": \"frame\"}\n"
                "{\"t\": 5.0, \"source\": \"param\", \"name\": \"post.brightness\", \"value\": 0.2}\n"
                "{\"t\": 5.0, \"source\": \"frame\"}\n"
                "{\"t\": 6.0, \"source\": \"frame\"}\n",
                "log", all.params, events),
            "");
  controllers::ControlReplay replay(std::move(events));
  std::vector<std::size_t> fed;
  for (int k = 0; k < 5; ++k) fed.push_back(replay.feed_until(k < 4 ? 5.0 : 6.0, 0, router));
  // Each frame's lines and the frame line that ends them.
  EXPECT_EQ(fed, (std::vector<std::size_t>{1, 2, 1, 2, 1}));

  std::vector<controllers::LoggedEvent> written;
  ASSERT_EQ(controllers::parse_control_log(
                "{\"t\": 5.0, \"source\": \"param\", \"name\": \"post.brightness\", \"value\": 0.1}\n"
                "{\"t\": 5.0, \"source\": \"param\", \"name\": \"post.brightness\", \"value\": 0.2}\n"
                "{\"t\": 7.0, \"source\": \"param\", \"name\": \"post.brightness\", \"value\": 0.3}\n",
                "log", all.params, written),
            "");
  controllers::ControlReplay by_t(std::move(written));
  EXPECT_EQ(by_t.feed_until(5.0, 0, router), 2u);
  EXPECT_EQ(by_t.feed_until(6.0, 0, router), 0u);
  EXPECT_EQ(by_t.feed_until(7.0, 0, router), 1u);
}

}  // namespace
}  // namespace cubism
