// Outputs for shows: the recorded output of a live run equals what was
// drawn, a recording cut off as by a crash still plays, and a recorder that
// cannot keep up drops and counts frames instead of waiting. The output set:
// one read-back a frame, each pixel output given frame k's own pixels with
// its number, in order; none lost in render, dropped and counted by the
// slow output alone in live; a failure said once; the watch at its rate;
// nothing allocated on the frame loop in a steady frame.
#include <gtest/gtest.h>

#include <linux/videodev2.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <new>
#include <thread>

#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "capture/pixel_convert.hpp"
#include "render/output.hpp"
#include "render/gl_context.hpp"
#include "render/h264_writer.hpp"
#include "render/output_recorder.hpp"
#include "render/output_set.hpp"
#include "render/v4l2_output.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

// Allocations made on a thread while it counts them (the frame loop's, in
// the steady-frame test); other threads (the outputs' writers) are not counted.
// GCC cannot see that this new and delete are a malloc/free pair.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
thread_local bool counting_allocations = false;
std::atomic<long> allocations_counted{0};
}  // namespace
void* operator new(std::size_t size) {
  if (counting_allocations) allocations_counted.fetch_add(1);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
// The nothrow new too, so that every new this delete frees is one of these
// (LLVM inside Mesa allocates with nothrow new and frees with plain delete;
// without this one, AddressSanitizer's nothrow new is paired with free).
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  if (counting_allocations) allocations_counted.fetch_add(1);
  return std::malloc(size ? size : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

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
    // Each frame once the one before is written (10 s at most), whatever the machine's load:
    // this is about what a crash leaves, not about keeping up.
    auto written_within = [&](std::int64_t n) {
      const auto deadline = std::chrono::steady_clock::now() + 10s;
      while (recorder.written() < n && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(2ms);
      return recorder.written() >= n;
    };
    for (int k = 0; k < 60; ++k) {
      std::fill(frame.rgb.begin(), frame.rgb.end(), static_cast<std::uint8_t>(20 + 3 * k));
      ASSERT_TRUE(recorder.offer(frame)) << name << " frame " << k;
      ASSERT_TRUE(written_within(k + 1)) << name << " frame " << k;
    }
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
  // The still while the input is quiet, at whichever frame a busy machine gets there: the
  // nearest the show came to it is the still, before the ball came back.
  std::size_t nearest = 0;
  for (std::size_t k = 0; k < shown.size(); ++k)
    if (distance(shown[k]) < distance(shown[nearest])) nearest = k;
  EXPECT_LT(distance(shown[nearest]), 2.0) << "the still, faded in while the input was quiet (frame " << nearest << ")";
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

// ---- The output set ----

// Frame k's picture: the top half one colour, the bottom half another, both
// from k, so a frame's number can be checked against its pixels (and a
// picture upside down is caught).
std::array<std::uint8_t, 3> top_colour(std::int64_t k) {
  return {static_cast<std::uint8_t>(k % 251), static_cast<std::uint8_t>((k * 7 + 3) % 256), 200};
}
std::array<std::uint8_t, 3> bottom_colour(std::int64_t k) {
  return {static_cast<std::uint8_t>(255 - k % 251), 40, static_cast<std::uint8_t>((k * 13 + 5) % 256)};
}

void draw_frame(render::RenderTarget& target, std::int64_t k) {
  target.bind();
  glEnable(GL_SCISSOR_TEST);
  const auto top = top_colour(k), bottom = bottom_colour(k);
  glScissor(0, target.height() / 2, target.width(), target.height() - target.height() / 2);  // GL's y runs up
  glClearColor(top[0] / 255.0f, top[1] / 255.0f, top[2] / 255.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  glScissor(0, 0, target.width(), target.height() / 2);
  glClearColor(bottom[0] / 255.0f, bottom[1] / 255.0f, bottom[2] / 255.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  target.invalidate();
}

bool shows_frame(const capture::PixelBuffer& picture, std::int64_t k) {
  const auto top = top_colour(k), bottom = bottom_colour(k);
  const std::uint8_t* first = picture.pixel(picture.width - 1, 0);
  const std::uint8_t* last = picture.pixel(0, picture.height - 1);
  return std::equal(top.begin(), top.end(), first) && std::equal(bottom.begin(), bottom.end(), last);
}

// A pixel output that checks each frame against its number, and may be
// slow (sleeps per write) or fail (from frame `fail_at` on).
class FakePixelOutput final : public render::Output {
 public:
  explicit FakePixelOutput(int queued = 2, std::chrono::milliseconds sleep = 0ms, std::int64_t fail_at = -1)
      : queued_(queued), sleep_(sleep), fail_at_(fail_at) {}
  Needs needs() const override { return Needs::pixels; }
  int frames_queued() const override { return queued_; }
  render::OutputStatus begin(const render::OutputFormat&) override {
    numbers_.reserve(4096);
    return {};
  }
  render::OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override {
    if (fail_at_ >= 0 && number >= fail_at_) return render::OutputStatus::failure("fake: disk full");
    if (sleep_ > 0ms) std::this_thread::sleep_for(sleep_);
    std::lock_guard lock(mutex_);
    numbers_.push_back(number);
    if (!shows_frame(pixels, number)) ++mismatched_;
    return {};
  }
  render::OutputStatus finish() override {
    finished_ = true;
    return {};
  }
  void abort() override { aborted_ = true; }

  std::vector<std::int64_t> numbers() const {
    std::lock_guard lock(mutex_);
    return numbers_;
  }
  int mismatched() const {
    std::lock_guard lock(mutex_);
    return mismatched_;
  }
  bool finished_ = false, aborted_ = false;

 private:
  int queued_;
  std::chrono::milliseconds sleep_;
  std::int64_t fail_at_;
  mutable std::mutex mutex_;
  std::vector<std::int64_t> numbers_;
  int mismatched_ = 0;
};

// A target output (as the window is) that may fail at a frame.
class FakeTargetOutput final : public render::Output {
 public:
  explicit FakeTargetOutput(std::int64_t fail_at = -1) : fail_at_(fail_at) {}
  Needs needs() const override { return Needs::target; }
  render::OutputStatus begin(const render::OutputFormat&) override { return {}; }
  render::OutputStatus present(render::RenderTarget&, std::int64_t number) override {
    if (fail_at_ >= 0 && number >= fail_at_) return render::OutputStatus::failure("fake window: lost");
    ++presented;
    return {};
  }
  render::OutputStatus finish() override { return {}; }
  void abort() override {}
  int presented = 0;

 private:
  std::int64_t fail_at_;
};

std::vector<std::int64_t> zero_to(std::int64_t n) {
  std::vector<std::int64_t> all;
  for (std::int64_t k = 0; k < n; ++k) all.push_back(k);
  return all;
}

class OutputSetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    context = render::make_headless_context(error);
    ASSERT_TRUE(context) << error;
    target = std::make_unique<render::RenderTarget>(64, 48);
  }
  // The set's next frames, each drawn and presented; `settle`: the GPU done with each
  // before it is presented (as render's loop is), so the read-back is never behind.
  void present_frames(render::OutputSet& set, std::int64_t frames, bool settle,
                      std::vector<render::OutputStatus>* said = nullptr) {
    for (std::int64_t i = 0; i < frames; ++i) {
      draw_frame(*target, set.presented());  // frame k shows k
      if (settle) glFinish();
      ASSERT_TRUE(set.present(*target).ok());
      if (said)
        for (render::OutputStatus& s : set.take_messages()) said->push_back(std::move(s));
    }
  }
  const render::OutputFormat format{64, 48, 25.0};
  std::unique_ptr<render::GlContext> context;
  std::unique_ptr<render::RenderTarget> target;
};

TEST_F(OutputSetTest, EachPixelOutputGetsFrameKsOwnPixelsInOrderNoneLostInRender) {
  render::OutputSet set(render::OutputPolicy::render);
  auto& slow = set.add(std::make_unique<FakePixelOutput>(2, 3ms));  // slower than the loop: waited for
  auto& fast = set.add(std::make_unique<FakePixelOutput>());
  ASSERT_TRUE(set.begin(format).ok());
  for (std::int64_t k = 0; k < 40; ++k) {
    draw_frame(*target, k);  // not settled: the read-back may be behind, and is waited for
    ASSERT_TRUE(set.present(*target).ok());
    for (const std::int64_t got : fast.numbers()) ASSERT_LT(got, k) << "frame k's pixels come a frame or more after present(k)";
  }
  ASSERT_TRUE(set.finish().ok());
  for (const FakePixelOutput* output : {&slow, &fast}) {
    EXPECT_EQ(output->numbers(), zero_to(40)) << "every frame, in order";
    EXPECT_EQ(output->mismatched(), 0) << "each number with its own frame's pixels";
    EXPECT_EQ(output->counts().written, 40);
    EXPECT_EQ(output->counts().dropped, 0);
    EXPECT_TRUE(output->finished_);
  }
  EXPECT_EQ(set.presented(), 40);
}

TEST_F(OutputSetTest, AfterFinishEveryFrameIsDelivered) {
  render::OutputSet set(render::OutputPolicy::live);
  auto& output = set.add(std::make_unique<FakePixelOutput>(16));
  ASSERT_TRUE(set.begin(format).ok());
  present_frames(set, 10, true);
  EXPECT_LT(output.numbers().size(), 10u) << "the last frame is still in flight";
  ASSERT_TRUE(set.finish().ok());
  EXPECT_EQ(output.numbers(), zero_to(10));
  EXPECT_EQ(output.mismatched(), 0);
  EXPECT_EQ(output.counts().offered, 10);
}

TEST_F(OutputSetTest, ASlowOutputInLiveDropsAndCountsItsOwnFramesAndTheOthersGetEvery) {
  render::OutputSet set(render::OutputPolicy::live);
  auto& window = set.add(std::make_unique<FakeTargetOutput>());
  auto& slow = set.add(std::make_unique<FakePixelOutput>(2, 40ms));
  auto& fast = set.add(std::make_unique<FakePixelOutput>(64));
  ASSERT_TRUE(set.begin(format).ok());
  present_frames(set, 30, true);
  EXPECT_LT(slow.numbers().size(), 30u) << "the loop did not wait for it";
  ASSERT_TRUE(set.finish().ok());
  EXPECT_EQ(window.presented, 30);
  EXPECT_EQ(fast.numbers(), zero_to(30));
  EXPECT_EQ(fast.mismatched(), 0);
  const render::OutputCounts counts = slow.counts();
  EXPECT_GT(counts.dropped, 0) << "40 ms a frame cannot keep up";
  EXPECT_EQ(counts.offered, 30);
  EXPECT_EQ(counts.written + counts.dropped, counts.offered);
  EXPECT_EQ(static_cast<std::int64_t>(slow.numbers().size()), counts.written);
  EXPECT_EQ(slow.mismatched(), 0) << "what it did write is each frame's own";
  const std::vector<std::int64_t> written = slow.numbers();
  EXPECT_TRUE(std::is_sorted(written.begin(), written.end()));
}

TEST_F(OutputSetTest, AFailingOutputSaysOneMessageAndTheOthersGoOn) {
  render::OutputSet set(render::OutputPolicy::live);
  auto& failing = set.add(std::make_unique<FakePixelOutput>(8, 0ms, 5));
  auto& window = set.add(std::make_unique<FakeTargetOutput>(12));
  auto& fine = set.add(std::make_unique<FakePixelOutput>(64));
  ASSERT_TRUE(set.begin(format).ok());
  std::vector<render::OutputStatus> said;
  present_frames(set, 20, true, &said);
  ASSERT_TRUE(set.finish().ok());
  for (render::OutputStatus& s : set.take_messages()) said.push_back(std::move(s));
  ASSERT_EQ(said.size(), 2u);
  EXPECT_TRUE(said[0].failed() && said[1].failed());
  int disk = 0, lost = 0;
  for (const auto& s : said) {
    disk += s.message == "fake: disk full";
    lost += s.message == "fake window: lost";
  }
  EXPECT_EQ(disk, 1) << "said once";
  EXPECT_EQ(lost, 1);
  EXPECT_EQ(fine.numbers(), zero_to(20)) << "the others go on";
  EXPECT_EQ(failing.counts().written, 5);
  EXPECT_EQ(failing.counts().dropped, 15) << "a failed output's frames count as dropped";
  EXPECT_EQ(window.presented, 12);
  EXPECT_EQ(window.counts().dropped, 8);

  // In render, a failure stops the run: present says it (status 1), and abort() follows.
  render::OutputSet render(render::OutputPolicy::render);
  auto& broken = render.add(std::make_unique<FakePixelOutput>(2, 0ms, 3));
  ASSERT_TRUE(render.begin(format).ok());
  render::OutputStatus status;
  for (std::int64_t k = 0; k < 20 && status.ok(); ++k) {
    draw_frame(*target, k);
    status = render.present(*target);
  }
  EXPECT_EQ(status.exit_status(), 1);
  EXPECT_EQ(status.message, "fake: disk full");
  render.abort();
  EXPECT_TRUE(broken.aborted_);
}

TEST_F(OutputSetTest, ABadOutputAtBeginIsBadInputAndTheOthersAreAborted) {
  test::TempFolder folder("set-begin");
  render::OutputSet set(render::OutputPolicy::render);
  set.add(std::make_unique<render::PngSequenceOutput>(folder.path() / "frames"));
  auto& before = set.add(std::make_unique<FakePixelOutput>());
  auto missing = std::make_shared<Loopback>();
  missing->present = false;
  set.add(std::make_unique<render::V4l2Output>("/dev/video10", std::make_unique<FakeLoopback>(missing)));
  const render::OutputStatus status = set.begin(format);
  EXPECT_EQ(status.exit_status(), 2);
  EXPECT_NE(status.message.find("/dev/video10: no such device"), std::string::npos) << status.message;
  EXPECT_TRUE(before.aborted_);
  EXPECT_TRUE(std::filesystem::is_empty(folder.path() / "frames")) << "the PNG sequence's partial folder is gone";
}

TEST_F(OutputSetTest, BuffersGlCannotMakeAreAFailureNotAnException) {
  render::ReadBackRing ring;
  const std::string error = ring.create(1 << 20, 1 << 20);  // 3 TiB a buffer
  EXPECT_NE(error.find("cannot make 3 pixel buffers"), std::string::npos) << error;
  render::OutputSet set(render::OutputPolicy::live);
  set.add(std::make_unique<FakePixelOutput>());
  const render::OutputStatus status = set.begin({1 << 20, 1 << 20, 25.0});
  EXPECT_EQ(status.exit_status(), 1) << status.message;
  EXPECT_NE(status.message.find("pixel buffers"), std::string::npos) << status.message;
}

TEST_F(OutputSetTest, TheWatchIsCalledAtItsRateWithACorrectSmallPicture) {
  render::OutputSet set(render::OutputPolicy::live);
  std::vector<std::int64_t> looked;
  int wrong = 0, wrong_size = 0;
  render::RenderTarget other(64, 48);
  bool watching_other = false;
  auto& watch = set.add(std::make_unique<render::WatchOutput>(32, 5.0, [&](std::int64_t k, const capture::PixelBuffer& picture) {
    looked.push_back(k);
    if (picture.width != 32 || picture.height != 24) ++wrong_size;
    if (!shows_frame(picture, watching_other ? 1000 : k)) ++wrong;
  }));
  ASSERT_TRUE(set.begin(format).ok());
  EXPECT_EQ(watch.picture_height(), 24);
  present_frames(set, 31, false);
  ASSERT_TRUE(set.finish().ok());
  EXPECT_EQ(looked, (std::vector<std::int64_t>{0, 5, 10, 15, 20, 25, 30})) << "5 looks a second at 25 fps";
  EXPECT_EQ(wrong, 0) << "each picture the frame it was taken at, scaled down";
  EXPECT_EQ(wrong_size, 0);

  // Another picture than the frame (the installation's scene), and paused (a crossfade).
  render::OutputSet again(render::OutputPolicy::live);
  auto& scene_watch = again.add(std::make_unique<render::WatchOutput>(32, 25.0, [&](std::int64_t k, const capture::PixelBuffer& picture) {
    looked.push_back(k);
    if (!shows_frame(picture, 1000)) ++wrong;
  }));
  ASSERT_TRUE(again.begin(format).ok());
  draw_frame(other, 1000);
  watching_other = true;
  looked.clear();
  for (std::int64_t k = 0; k < 6; ++k) {
    scene_watch.set_paused(k == 2 || k == 3);
    scene_watch.set_source(&other);  // for this frame's look
    draw_frame(*target, k);
    ASSERT_TRUE(again.present(*target).ok());
  }
  ASSERT_TRUE(again.finish().ok());
  EXPECT_EQ(looked, (std::vector<std::int64_t>{0, 1, 4, 5}));
  EXPECT_EQ(wrong, 0);
}

TEST_F(OutputSetTest, ASnapshotIsTheFrameAfterTheRequestAndSaysWhereItWent) {
  test::TempFolder folder("set-snapshot");
  render::OutputSet set(render::OutputPolicy::live);
  auto& snapshot = set.add(std::make_unique<render::SnapshotOutput>());
  ASSERT_TRUE(set.begin(format).ok());
  std::vector<render::OutputStatus> said;
  present_frames(set, 3, true, &said);
  snapshot.request(folder.path() / "shot.png");
  present_frames(set, 3, true, &said);
  ASSERT_TRUE(set.finish().ok());
  for (render::OutputStatus& s : set.take_messages()) said.push_back(std::move(s));
  ASSERT_EQ(said.size(), 1u);
  EXPECT_TRUE(said[0].ok());
  EXPECT_EQ(said[0].message, "snapshot: " + (folder.path() / "shot.png").string());
  EXPECT_TRUE(shows_frame(test::read_png(folder.path() / "shot.png"), 3)) << "frame 3, the first after the request";
  EXPECT_EQ(snapshot.counts().written, 1);
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "shot.png.partial.png"));
}

TEST_F(OutputSetTest, RendersPngSequenceIsMovedIntoPlaceOnFinish) {
  test::TempFolder folder("set-png");
  render::OutputSet set(render::OutputPolicy::render);
  set.add(std::make_unique<render::PngSequenceOutput>(folder.path()));
  ASSERT_TRUE(set.begin(format).ok());
  present_frames(set, 6, false);
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "frame_00000.png")) << "nothing under its final name before finish";
  ASSERT_TRUE(set.finish().ok());
  for (int k = 0; k < 6; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", k);
    EXPECT_TRUE(shows_frame(test::read_png(folder.path() / name), k)) << name;
  }
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(folder.path())) ++entries;
  EXPECT_EQ(entries, 6) << "no partial folder left";
}

TEST_F(OutputSetTest, TheRecorderAndV4l2InLiveWriteWhatWasPresented) {
  test::TempFolder folder("set-live");
  auto device = std::make_shared<Loopback>();
  device->formats = {V4L2_PIX_FMT_RGB24};
  render::OutputSet set(render::OutputPolicy::live);
  auto& recorder = set.add(std::make_unique<render::RecorderOutput>(folder.path() / "show.mkv"));
  auto& loopback = set.add(std::make_unique<render::V4l2Output>("/dev/video10", std::make_unique<FakeLoopback>(device)));
  ASSERT_TRUE(set.begin(format).ok());
  for (std::int64_t k = 0; k < 20; ++k) {
    draw_frame(*target, k);
    glFinish();
    ASSERT_TRUE(set.present(*target).ok());
    std::this_thread::sleep_for(5ms);  // a show's pace, so the encoder keeps up on a loaded machine too
  }
  ASSERT_TRUE(set.finish().ok());
  EXPECT_EQ(recorder.counts().written + recorder.counts().dropped, 20);
  EXPECT_EQ(loopback.written() + loopback.dropped(), 20);
  ASSERT_EQ(static_cast<std::int64_t>(device->frames.size()), loopback.written());
  ASSERT_FALSE(device->frames.empty());
  capture::PixelBuffer first;
  first.resize(64, 48);
  std::copy(device->frames[0].begin(), device->frames[0].end(), first.rgb.begin());
  EXPECT_TRUE(shows_frame(first, 0)) << "RGB24, as presented";
  EXPECT_EQ(static_cast<std::int64_t>(decode_all(folder.path() / "show.mkv").size()), recorder.counts().written);
}

// Dear ImGui's rule, and ours: a steady frame allocates nothing on the frame loop.
TEST_F(OutputSetTest, ASteadyFrameAllocatesNothingOnTheFrameLoop) {
  test::TempFolder folder("set-steady");
  auto device = std::make_shared<Loopback>();
  render::OutputSet set(render::OutputPolicy::live);
  set.add(std::make_unique<FakeTargetOutput>());
  set.add(std::make_unique<render::WatchOutput>(32, 5.0, [](std::int64_t, const capture::PixelBuffer&) {}));
  set.add(std::make_unique<render::V4l2Output>("/dev/video10", std::make_unique<FakeLoopback>(device)));
  set.add(std::make_unique<render::RecorderOutput>(folder.path() / "steady.mkv"));
  set.add(std::make_unique<render::SnapshotOutput>());
  set.add(std::make_unique<FakePixelOutput>(2, 20ms));  // behind: drops
  ASSERT_TRUE(set.begin(format).ok());
  present_frames(set, 10, false);
  counting_allocations = true;
  std::vector<int>* seen = new std::vector<int>(100);  // the count works
  counting_allocations = false;
  delete seen;
  ASSERT_GT(allocations_counted.exchange(0), 0);
  for (std::int64_t k = 10; k < 40; ++k) {
    draw_frame(*target, k);
    counting_allocations = true;
    const render::OutputStatus status = set.present(*target);
    const std::vector<render::OutputStatus> said = set.take_messages();
    counting_allocations = false;
    ASSERT_TRUE(status.ok());
    ASSERT_TRUE(said.empty());
  }
  EXPECT_EQ(allocations_counted.load(), 0);
  ASSERT_TRUE(set.finish().ok());
}

// The H.264 writer names the file it cannot write cut to a sane length:
// a path of hundreds of bytes is not said whole.
TEST(H264File, AFileThatCannotBeOpenedIsNamedCutOnOneLine) {
  test::TempFolder folder("h264-long");
  const std::filesystem::path file = folder.path() / std::string(400, 'd') / "show.mp4";  // no such folder
  render::H264Writer writer;
  const std::string error = writer.open(file, 64, 48, 25.0);
  ASSERT_NE(error, "");
  EXPECT_LT(error.size(), 250u) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  EXPECT_NE(error.find("..."), std::string::npos) << error;
  EXPECT_FALSE(writer.is_open());
}

}  // namespace
}  // namespace cubism
