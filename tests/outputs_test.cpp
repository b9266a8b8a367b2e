// Outputs for shows: the recorded output of a live run equals what was
// drawn, a recording cut off as by a crash still plays, and a recorder that
// cannot keep up drops and counts frames instead of waiting.
#include <gtest/gtest.h>

#include <linux/videodev2.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>

#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "capture/pixel_convert.hpp"
#include "render/output.hpp"
#include "render/output_recorder.hpp"
#include "render/v4l2_output.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;

std::vector<capture::PixelBuffer> decode_all(const std::filesystem::path& file) {
  std::vector<capture::PixelBuffer> frames;
  std::string error;
  auto source = capture::make_source(file.string(), {}, error);
  EXPECT_TRUE(source) << error;
  if (!source || !source->open().empty()) return frames;
  for (;;) {
    const capture::NextResult r = source->next(5s);
    if (r.status != capture::NextStatus::frame) break;
    frames.push_back(*r.frame.pixels);
  }
  return frames;
}

TEST(RecordOutput, TheRecordingOfALiveRunIsWhatWasDrawn) {
  test::TempFolder folder("record-output");
  const std::filesystem::path file = folder.path() / "show.mkv";
  app::SessionOptions o;
  o.input = "synth:ball?fps=25";
  o.style = "mosaic";
  o.window = false;
  o.frames = 40;
  o.presets_folder = "/nonexistent";
  o.record_output = file.string();
  std::vector<capture::PixelBuffer> drawn;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { drawn.push_back(r.target->read_back()); });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(result.stats.output_record_dropped, 0) << "a 320x240 show at 25 fps is well within the encoder";
  EXPECT_EQ(result.stats.output_recorded, 40);
  const auto recorded = decode_all(file);
  ASSERT_EQ(recorded.size(), drawn.size());
  for (std::size_t k = 0; k < drawn.size(); ++k)
    EXPECT_GT(test::psnr(recorded[k], drawn[k]), 33.0) << "frame " << k << " (x264 ultrafast, CRF 18)";
}

// A recording abandoned mid-way (no trailer, no index, as a crash leaves it) plays up to there.
TEST(RecordOutput, ACrashMidRecordingLeavesAPlayableFile) {
  for (const char* name : {"cut.mkv", "cut.mp4"}) {
    test::TempFolder folder("record-crash");
    const std::filesystem::path file = folder.path() / name;
    render::OutputRecorder recorder;
    ASSERT_EQ(recorder.open(file, 320, 240, 25.0), "");
    capture::PixelBuffer frame;
    frame.resize(320, 240);
    for (int k = 0; k < 60; ++k) {
      std::fill(frame.rgb.begin(), frame.rgb.end(), static_cast<std::uint8_t>(20 + 3 * k));
      recorder.offer(frame);
      std::this_thread::sleep_for(4ms);
    }
    std::this_thread::sleep_for(100ms);
    recorder.abandon();
    const auto played = decode_all(file);
    EXPECT_GE(played.size(), 40u) << name << ": most of what was written plays";
    ASSERT_FALSE(played.empty()) << name;
    EXPECT_NEAR(played[0].rgb[0], 20, 3) << name;
  }
}

TEST(RecordOutput, AnEncoderThatCannotKeepUpDropsAndCountsNeverWaits) {
  test::TempFolder folder("record-flood");
  render::OutputRecorder recorder;
  ASSERT_EQ(recorder.open(folder.path() / "flood.mkv", 1280, 720, 30.0), "");
  capture::PixelBuffer frame;
  frame.resize(1280, 720);
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < 120; ++k) {
    std::fill(frame.rgb.begin(), frame.rgb.end(), static_cast<std::uint8_t>(k));
    recorder.offer(frame);
  }
  const double offer_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / 120;
  ASSERT_EQ(recorder.finish(), "");
  EXPECT_EQ(recorder.offered(), 120);
  EXPECT_GT(recorder.dropped(), 0) << "a flood of 720p frames outruns one encoder thread";
  EXPECT_EQ(recorder.written() + recorder.dropped(), recorder.offered());
  EXPECT_LT(offer_ms, 5.0) << "an offer copies, it does not encode";
}

// A supervisor's view: the heartbeat file says how many frames were
// presented, and under systemd (NOTIFY_SOCKET) READY=1 comes first and
// WATCHDOG=1 follows every second while frames are presented.
TEST(Heartbeat, TheFileAndSystemdsWatchdogHearFromTheFrameLoop) {
  test::TempFolder folder("heartbeat");
  const std::string socket_path = (folder.path() / "notify").string();
  const int listener = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(listener, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, socket_path.c_str(), sizeof address.sun_path - 1);
  ASSERT_EQ(::bind(listener, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
  ::setenv("NOTIFY_SOCKET", socket_path.c_str(), 1);
  app::SessionOptions o;
  o.input = "synth:ball?fps=25";
  o.window = false;
  o.frames = 60;  // 2.4 s
  o.presets_folder = "/nonexistent";
  o.heartbeat = (folder.path() / "heartbeat").string();
  const app::SessionResult result = app::run_live(o);
  ::unsetenv("NOTIFY_SOCKET");
  ASSERT_EQ(result.exit_code, 0) << result.error;
  std::vector<std::string> messages;
  char buffer[256];
  for (;;) {
    const ssize_t got = ::recv(listener, buffer, sizeof buffer, MSG_DONTWAIT);
    if (got <= 0) break;
    messages.emplace_back(buffer, static_cast<std::size_t>(got));
  }
  ::close(listener);
  ASSERT_GE(messages.size(), 3u);
  EXPECT_EQ(messages[0], "READY=1");
  for (std::size_t i = 1; i < messages.size(); ++i) EXPECT_EQ(messages[i], "WATCHDOG=1");
  EXPECT_LE(messages.size(), 6u) << "about one a second, not one a frame";
  std::ifstream in(o.heartbeat);
  std::string word;
  std::int64_t frames = 0;
  in >> word >> frames;
  EXPECT_EQ(word, "frames");
  EXPECT_GE(frames, 25) << "rewritten as the show went on";
}

// A camera gone quiet (synth:ball stops after 15 frames, as a pulled cable
// does): the show holds, then fades to --outage-still over a second, a
// second after the last frame came.
TEST(OutageStill, AQuietInputFadesToTheStillAndTheShowGoesOn) {
  test::TempFolder folder("outage-still");
  capture::PixelBuffer green;
  green.resize(320, 240);
  for (std::size_t i = 0; i < green.rgb.size(); i += 3) {
    green.rgb[i] = 20;
    green.rgb[i + 1] = 200;
    green.rgb[i + 2] = 40;
  }
  const std::filesystem::path still = folder.path() / "still.png";
  ASSERT_EQ(render::write_png(green, still), "");
  app::SessionOptions o;
  o.input = "synth:ball?fps=25&stall_after=15";
  o.window = false;
  o.frames = 110;
  o.lookahead = 3;
  o.presets_folder = "/nonexistent";
  o.outage_still = still.string();
  std::vector<capture::PixelBuffer> shown;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { shown.push_back(r.target->read_back()); });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(shown.size(), 110u) << "the show went on";
  auto distance = [&](const capture::PixelBuffer& image) {
    double sum = 0.0;
    for (std::size_t i = 0; i < image.rgb.size(); ++i) sum += std::abs(image.rgb[i] - green.rgb[i]);
    return sum / static_cast<double>(image.rgb.size());
  };
  EXPECT_GT(distance(shown[8]), 30.0) << "the ball while frames come";
  EXPECT_LT(distance(shown.back()), 2.0) << "the still, faded in";
  // The camera back (after 3 s quiet): the still fades out, the live picture returns.
  o.input = "synth:ball?fps=25&stall_after=15&stall_seconds=3";
  o.frames = 175;  // 7 s
  shown.clear();
  ASSERT_EQ(app::run_live(o, [&](app::FrameReport& r) { shown.push_back(r.target->read_back()); }).exit_code, 0);
  ASSERT_EQ(shown.size(), 175u);
  EXPECT_LT(distance(shown[80]), 2.0) << "the still, 3.2 s in";
  EXPECT_GT(distance(shown.back()), 30.0) << "the ball again, the still faded out";
  // A bad still is refused at start.
  o.outage_still = (folder.path() / "missing.png").string();
  EXPECT_EQ(app::run_live(o).exit_code, 2);
}

// A fake v4l2loopback node: the output formats it takes, a consumer that
// falls behind (EAGAIN), a device that goes away and comes back.
struct Loopback {
  std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_RGB24};
  bool present = true;
  int open_error = 0;
  int full_for = 0;         // the next n writes find no room
  bool vanish_next = false; // the next write finds the device gone
  std::uint32_t format = 0;
  std::vector<std::vector<std::uint8_t>> frames;  // what the consumer got
  int formats_set = 0;
};

class FakeLoopback final : public capture::V4l2Device {
 public:
  explicit FakeLoopback(std::shared_ptr<Loopback> device) : d_(std::move(device)) {}
  int open(const std::string& path) override {
    if (path != "/dev/video10" || !d_->present) return ENOENT;
    if (d_->open_error) return d_->open_error;
    open_ = true;
    return 0;
  }
  void close() override { open_ = false; }
  int ioctl(unsigned long request, void* argument) override {
    if (!open_) return EBADF;
    if (!d_->present) return ENODEV;
    if (request == VIDIOC_QUERYCAP) {
      auto* caps = static_cast<v4l2_capability*>(argument);
      *caps = {};
      caps->device_caps = V4L2_CAP_VIDEO_OUTPUT;  // exclusive_caps=1, before a producer writes
      caps->capabilities = caps->device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    if (request == VIDIOC_S_FMT) {
      auto& pix = static_cast<v4l2_format*>(argument)->fmt.pix;
      if (std::find(d_->formats.begin(), d_->formats.end(), pix.pixelformat) == d_->formats.end())
        pix.pixelformat = d_->formats.front();  // as a driver does: its own for one it lacks
      d_->format = pix.pixelformat;
      ++d_->formats_set;
      return 0;
    }
    return ENOTTY;
  }
  void* map(std::size_t, std::int64_t) override { return nullptr; }
  void unmap(void*, std::size_t) override {}
  int wait(int) override { return 0; }
  std::vector<std::string> nodes() override { return {"/dev/video10"}; }
  long write(const void* data, std::size_t size) override {
    if (!open_) return -EBADF;
    if (d_->vanish_next) {
      d_->vanish_next = false;
      d_->present = false;
    }
    if (!d_->present) return -ENODEV;
    if (d_->full_for > 0) {
      --d_->full_for;
      return -EAGAIN;
    }
    const auto* bytes = static_cast<const std::uint8_t*>(data);
    d_->frames.emplace_back(bytes, bytes + size);
    return static_cast<long>(size);
  }

 private:
  std::shared_ptr<Loopback> d_;
  bool open_ = false;
};

TEST(V4l2Out, NegotiatesYuyvOrRgb24AndSaysWhatIsWrong) {
  auto device = std::make_shared<Loopback>();
  render::V4l2Output out("/dev/video10", std::make_unique<FakeLoopback>(device));
  ASSERT_EQ(out.open(320, 240), "");
  EXPECT_EQ(out.format(), static_cast<std::uint32_t>(V4L2_PIX_FMT_YUYV));
  capture::PixelBuffer grey;
  grey.resize(320, 240);
  std::fill(grey.rgb.begin(), grey.rgb.end(), std::uint8_t{128});
  out.write(grey);
  ASSERT_EQ(device->frames.size(), 1u);
  ASSERT_EQ(device->frames[0].size(), 320u * 240 * 2);
  EXPECT_NEAR(device->frames[0][0], 16 + 128 * 219 / 255, 1) << "Y of mid grey";
  EXPECT_NEAR(device->frames[0][1], 128, 1) << "no chroma";
  // A device that takes only RGB24.
  auto rgb_only = std::make_shared<Loopback>();
  rgb_only->formats = {V4L2_PIX_FMT_RGB24};
  render::V4l2Output rgb("/dev/video10", std::make_unique<FakeLoopback>(rgb_only));
  ASSERT_EQ(rgb.open(320, 240), "");
  EXPECT_EQ(rgb.format(), static_cast<std::uint32_t>(V4L2_PIX_FMT_RGB24));
  // Errors, each naming the device.
  auto none = std::make_shared<Loopback>();
  none->formats = {V4L2_PIX_FMT_MJPEG};
  EXPECT_NE(render::V4l2Output("/dev/video10", std::make_unique<FakeLoopback>(none)).open(320, 240).find("neither YUYV nor RGB24"),
            std::string::npos);
  auto busy = std::make_shared<Loopback>();
  busy->open_error = EBUSY;
  EXPECT_NE(render::V4l2Output("/dev/video10", std::make_unique<FakeLoopback>(busy)).open(320, 240).find("/dev/video10: busy"),
            std::string::npos);
  auto missing = std::make_shared<Loopback>();
  const std::string absent = render::V4l2Output("/dev/video7", std::make_unique<FakeLoopback>(missing)).open(320, 240);
  EXPECT_NE(absent.find("/dev/video7: no such device"), std::string::npos) << absent;
  EXPECT_NE(absent.find("modprobe v4l2loopback"), std::string::npos) << absent;
}

TEST(V4l2Out, AConsumerBehindDropsFramesAndAVanishedDeviceIsReopened) {
  auto device = std::make_shared<Loopback>();
  render::V4l2Output out("/dev/video10", std::make_unique<FakeLoopback>(device));
  ASSERT_EQ(out.open(160, 120), "");
  capture::PixelBuffer frame;
  frame.resize(160, 120);
  device->full_for = 3;
  for (int k = 0; k < 5; ++k) out.write(frame);
  EXPECT_EQ(out.dropped(), 3);
  EXPECT_EQ(out.written(), 2);
  device->vanish_next = true;
  out.write(frame);  // gone
  device->present = true;
  out.write(frame);  // too soon to look again: dropped
  EXPECT_EQ(out.written(), 2);
  std::this_thread::sleep_for(1100ms);
  out.write(frame);
  EXPECT_EQ(out.written(), 3);
  EXPECT_EQ(out.reopened(), 1);
  EXPECT_EQ(device->formats_set, 2) << "the format set again";
}

TEST(V4l2Out, RgbToYuyvRoundTripsWithinTwoLevels) {
  capture::PixelBuffer rgb;
  rgb.resize(64, 4);
  for (int x = 0; x < 64; ++x)
    for (int y = 0; y < 4; ++y) {
      std::uint8_t* p = rgb.pixel(x, y);
      p[0] = p[1] = p[2] = static_cast<std::uint8_t>(x * 4);  // greys: chroma is exact, so only rounding remains
    }
  std::vector<std::uint8_t> yuyv(64 * 4 * 2);
  render::rgb_to_yuyv(rgb, yuyv.data());
  capture::PixelBuffer back;
  back.resize(64, 4);
  capture::yuyv_to_rgb(yuyv.data(), 128, 64, 4, back);
  for (std::size_t i = 0; i < rgb.rgb.size(); ++i) EXPECT_NEAR(back.rgb[i], rgb.rgb[i], 2) << i;
}

}  // namespace
}  // namespace cubism
