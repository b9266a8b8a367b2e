// Cameras: the V4L2 source against a fake of the device layer (negotiation,
// streaming in order, EAGAIN, EIO and ENODEV mid-stream and the recovery,
// a camera found again under another /dev/videoN, a stall, the errors a
// user can act on, --wait-camera), the pixel conversions against reference
// images, and what the command line says with no cameras at all.
#include <gtest/gtest.h>

#include <linux/videodev2.h>

#include <chrono>
#include <random>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "app/pipeline.hpp"
#include "capture/input_recorder.hpp"
#include "capture/pixel_convert.hpp"
#include "capture/v4l2_source.hpp"
#include "live/camera_params.hpp"
#include "live/engine.hpp"
#include "live/log.hpp"
#include "live/style.hpp"
#include "fake_v4l2.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using capture::CameraMode;
using capture::CameraRequest;
using namespace std::chrono_literals;

std::vector<CameraMode> webcam_modes() {
  return {{V4L2_PIX_FMT_MJPEG, 1280, 720, 30.0}, {V4L2_PIX_FMT_MJPEG, 640, 480, 30.0},
          {V4L2_PIX_FMT_YUYV, 1280, 720, 10.0},  {V4L2_PIX_FMT_YUYV, 640, 480, 30.0},
          {V4L2_PIX_FMT_YUYV, 320, 240, 30.0},   {V4L2_PIX_FMT_NV12, 1920, 1080, 30.0}};
}

CameraRequest request(int w, int h, double fps) {
  CameraRequest r;
  r.width = w;
  r.height = h;
  r.fps = fps;
  r.stall_ms = 150;
  r.first_retry_ms = 20;
  r.max_retry_ms = 80;
  return r;
}

struct Rig {
  std::shared_ptr<test::FakeCamera> camera = std::make_shared<test::FakeCamera>();
  std::shared_ptr<test::FakeCamera> other = std::make_shared<test::FakeCamera>();  // another camera, unplugged at first
  test::FakeV4l2* device = nullptr;
  std::unique_ptr<capture::V4l2Source> source;
  explicit Rig(std::vector<CameraMode> modes = webcam_modes()) {
    camera->modes = std::move(modes);
    other->card = "Other Cam";
    other->bus = "usb-0000:00:14.0-2";
    other->by_id = "usb-Other_Cam-video-index0";
    other->modes = webcam_modes();
    other->node.clear();
  }
  std::string open(const std::string& target, CameraRequest r) {
    auto fake = std::make_unique<test::FakeV4l2>(std::vector<std::shared_ptr<test::FakeCamera>>{camera, other});
    device = fake.get();
    source = std::make_unique<capture::V4l2Source>(target, r, capture::SourceOptions{}, std::move(fake));
    return source->open();
  }
  // The next frame within `patience`, skipping timeouts (a recovery in progress).
  capture::NextResult next_frame(std::chrono::milliseconds patience = 3s) {
    const auto until = std::chrono::steady_clock::now() + patience;
    capture::NextResult r;
    do r = source->next(50ms);
    while (r.status == capture::NextStatus::timeout && std::chrono::steady_clock::now() < until);
    return r;
  }
};

// The grey level a frame shows (its centre pixel).
int level(const capture::Frame& frame) { return frame.pixels->pixel(frame.width / 2, frame.height / 2)[1]; }

TEST(CameraModes, NegotiationPicksTheNearestModeItCanConvert) {
  auto chosen = [](CameraRequest r) {
    CameraMode m;
    EXPECT_TRUE(capture::choose_camera_mode(webcam_modes(), r, m));
    return m;
  };
  CameraMode m = chosen(request(1280, 720, 30));
  EXPECT_EQ(m.fourcc, V4L2_PIX_FMT_MJPEG) << "MJPEG before YUYV at the same mode";
  EXPECT_EQ(m.width, 1280);
  m = chosen(request(320, 240, 30));
  EXPECT_EQ(m.fourcc, V4L2_PIX_FMT_YUYV);
  EXPECT_EQ(m.width, 320);
  m = chosen(request(1920, 1080, 30));
  EXPECT_EQ(m.fourcc, V4L2_PIX_FMT_NV12);
  m = chosen(request(1280, 720, 60));  // no 60: the nearest rate at that size
  EXPECT_EQ(m.width, 1280);
  EXPECT_EQ(m.fps, 30.0);
  m = chosen(request(1000, 700, 30));  // no such size: the nearest by area and aspect
  EXPECT_EQ(m.width, 1280);
  CameraMode none;
  EXPECT_FALSE(capture::choose_camera_mode({{V4L2_PIX_FMT_H264, 1280, 720, 30.0}}, request(1280, 720, 30), none));
}

TEST(V4l2Source, StreamsFramesInOrderWithTheDriversTimestamps) {
  Rig rig;
  ASSERT_EQ(rig.open("/dev/video0", request(640, 480, 30)), "");
  EXPECT_EQ(rig.source->mode().fourcc, V4L2_PIX_FMT_MJPEG);
  const capture::SourceInfo info = rig.source->describe();
  EXPECT_EQ(info.width, 640);
  EXPECT_EQ(info.height, 480);
  std::int64_t previous_time = -1;
  for (int n = 0; n < 8; ++n) {
    const capture::NextResult r = rig.next_frame();
    ASSERT_EQ(r.status, capture::NextStatus::frame) << n;
    EXPECT_EQ(r.frame.index, n);
    EXPECT_NEAR(level(r.frame), test::level_of_frame(n), 2) << "frame " << n << " in order";
    EXPECT_GT(r.frame.capture_time_ns, previous_time);
    previous_time = r.frame.capture_time_ns;
  }
  EXPECT_EQ(rig.source->outages(), 0);
}

TEST(V4l2Source, AnEagainIsNoFrameYetNotAnOutage) {
  Rig rig;
  rig.camera->eagain_every = 3;
  ASSERT_EQ(rig.open("/dev/video0", request(320, 240, 30)), "");
  for (int n = 0; n < 6; ++n) {
    const capture::NextResult r = rig.next_frame();
    ASSERT_EQ(r.status, capture::NextStatus::frame);
    EXPECT_EQ(r.frame.index, n);
    EXPECT_NEAR(level(r.frame), test::level_of_frame(n), 1) << "YUYV, exact within a level";
  }
  EXPECT_EQ(rig.source->outages(), 0);
}

TEST(V4l2Source, AnEioMidStreamIsRecoveredAndTheFramesGoOn) {
  Rig rig;
  rig.camera->fail_at = 4;
  rig.camera->failure = EIO;
  ASSERT_EQ(rig.open("/dev/video0", request(320, 240, 30)), "");
  for (int n = 0; n < 9; ++n) {
    const capture::NextResult r = rig.next_frame();
    ASSERT_EQ(r.status, capture::NextStatus::frame) << n;
    EXPECT_EQ(r.frame.index, n) << "numbered on across the outage";
  }
  EXPECT_EQ(rig.source->outages(), 1);
  EXPECT_EQ(rig.device->formats_set, 2) << "the mode set again on reopening";
}

TEST(V4l2Source, AnUnpluggedCameraIsFoundAgainByIdentityUnderAnotherNode) {
  Rig rig;
  rig.camera->fail_at = 3;
  rig.camera->failure = ENODEV;  // unplugged at its fourth frame
  ASSERT_EQ(rig.open("/dev/video0", request(1280, 720, 30)), "");
  const CameraMode before = rig.source->mode();
  for (int n = 0; n < 3; ++n) ASSERT_EQ(rig.next_frame().status, capture::NextStatus::frame);
  // Gone: next() says timeout (the show holds its frames) while it looks.
  for (int i = 0; i < 5; ++i) EXPECT_EQ(rig.source->next(20ms).status, capture::NextStatus::timeout);
  EXPECT_EQ(rig.source->outages(), 1);
  // A different camera appears at /dev/video0, and ours comes back as /dev/video2.
  rig.other->node = "/dev/video0";
  rig.camera->node = "/dev/video2";
  const capture::NextResult r = rig.next_frame();
  ASSERT_EQ(r.status, capture::NextStatus::frame);
  EXPECT_EQ(rig.source->node(), "/dev/video2") << "ours, not the other camera now at /dev/video0";
  EXPECT_EQ(r.frame.index, 3);
  EXPECT_EQ(rig.other->frames, 0);
  EXPECT_EQ(rig.source->mode().fourcc, before.fourcc);
  EXPECT_EQ(rig.source->mode().width, before.width);
}

// Fault injection: a camera pulled out and plugged in again 100 times in a
// row (a loose cable). Every time it is lost once and found again, the
// frames go on numbered in order and the mode stays what was negotiated.
TEST(V4l2Source, ACameraUnpluggedAndPluggedInAHundredTimesComesBackEveryTime) {
  Rig rig;
  ASSERT_EQ(rig.open("/dev/video0", request(640, 480, 30)), "");
  const CameraMode before = rig.source->mode();
  std::int64_t last_index = -1, frames = 0;
  auto frames_in_order = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const capture::NextResult r = rig.next_frame(10s);
      if (r.status != capture::NextStatus::frame) return false;
      EXPECT_GT(r.frame.index, last_index);
      last_index = r.frame.index;
      ++frames;
    }
    return true;
  };
  ASSERT_TRUE(frames_in_order(3));
  for (int plug = 1; plug <= 100; ++plug) {
    test::FakeV4l2::unplug(*rig.camera);
    EXPECT_EQ(rig.source->next(20ms).status, capture::NextStatus::timeout) << "plug " << plug;
    rig.camera->node = "/dev/video0";
    ASSERT_TRUE(frames_in_order(3)) << "plug " << plug << ": found again";
    ASSERT_EQ(rig.source->outages(), plug) << "each unplug is one outage";
  }
  EXPECT_EQ(frames, 303);
  EXPECT_EQ(rig.source->mode().fourcc, before.fourcc);
  EXPECT_EQ(rig.source->mode().width, before.width);
  EXPECT_EQ(rig.source->mode().height, before.height);
  EXPECT_EQ(rig.device->formats_set, 101) << "the mode set again on every reopening";
}

TEST(V4l2Source, AStalledCameraIsLostAfterTheStallTimeAndResumes) {
  Rig rig;
  ASSERT_EQ(rig.open("/dev/video0", request(320, 240, 30)), "");
  ASSERT_EQ(rig.next_frame().status, capture::NextStatus::frame);
  rig.camera->stalled = true;
  const auto start = std::chrono::steady_clock::now();
  while (rig.source->outages() == 0 && std::chrono::steady_clock::now() - start < 2s) rig.source->next(20ms);
  EXPECT_EQ(rig.source->outages(), 1);
  EXPECT_GE(std::chrono::steady_clock::now() - start, 140ms) << "not before the stall time (150 ms)";
  rig.camera->stalled = false;
  EXPECT_EQ(rig.next_frame().status, capture::NextStatus::frame);
}

TEST(V4l2Source, ErrorsSayWhatIsWrong) {
  auto error_of = [](std::function<void(test::FakeCamera&)> setup, const std::string& target) {
    Rig rig;
    setup(*rig.camera);
    return rig.open(target, request(640, 480, 30));
  };
  EXPECT_NE(error_of([](auto&) {}, "/dev/video9").find("v4l2:/dev/video9: no such camera"), std::string::npos);
  EXPECT_NE(error_of([](auto& c) { c.open_error = EBUSY; }, "/dev/video0").find("busy"), std::string::npos);
  EXPECT_NE(error_of([](auto& c) { c.open_error = EACCES; }, "/dev/video0").find("no permission"), std::string::npos);
  EXPECT_NE(error_of([](auto& c) { c.modes = {{V4L2_PIX_FMT_H264, 1280, 720, 30.0}}; }, "/dev/video0")
                .find("offers none of MJPEG, YUYV, NV12 (it has H264)"),
            std::string::npos);
  EXPECT_NE(error_of([](auto&) {}, "Nonexistent Cam").find("no such camera"), std::string::npos);
  // By /dev/v4l/by-id name and by card name, the same camera opens.
  EXPECT_EQ(error_of([](auto&) {}, "usb-Fake_Cam-video-index0"), "");
  EXPECT_EQ(error_of([](auto&) {}, "Fake Cam"), "");
}

TEST(V4l2Source, WaitCameraAcceptsACameraThatComesLater) {
  Rig rig;
  rig.camera->node.clear();  // not plugged in yet
  CameraRequest r = request(320, 240, 30);
  EXPECT_NE(rig.open("/dev/video0", r), "") << "without --wait-camera: an error";
  r.wait = true;
  ASSERT_EQ(rig.open("/dev/video0", r), "");
  EXPECT_EQ(rig.source->next(20ms).status, capture::NextStatus::timeout);
  rig.camera->node = "/dev/video0";
  const capture::NextResult frame = rig.next_frame();
  ASSERT_EQ(frame.status, capture::NextStatus::frame);
  EXPECT_EQ(frame.frame.width, 320);
}

// The recent log's lines since `from` (copy_recent_log) that hold `what`.
int recent_lines_with(const live::RecentLog& log, std::uint64_t from, const std::string& what) {
  int count = 0;
  const std::uint64_t new_lines = std::min<std::uint64_t>(log.written - from, log.count);
  for (std::size_t i = log.count - new_lines; i < log.count; ++i)
    if (std::string_view(log.lines[i].data()).find(what) != std::string_view::npos) ++count;
  return count;
}

// --wait-camera says that it waits, for which camera and why, once; and
// when the camera arrives (its first frame), once.
TEST(V4l2Source, WaitCameraSaysWhatItWaitsForAndWhenItArrives) {
  Rig rig;
  rig.camera->node.clear();  // not plugged in yet
  CameraRequest r = request(320, 240, 30);
  const std::string missing = rig.open("/dev/video0", r);
  ASSERT_NE(missing, "");
  r.wait = true;
  ASSERT_EQ(rig.open("/dev/video0", r), "");
  live::RecentLog log;
  live::copy_recent_log(log);
  const std::uint64_t before = log.written;
  std::unique_ptr<capture::FrameSource> waited = app::waited_camera(std::move(rig.source), "v4l2:/dev/video0", missing);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(waited->next(20ms).status, capture::NextStatus::timeout);
  live::copy_recent_log(log);
  EXPECT_EQ(recent_lines_with(log, before, "--wait-camera: waiting for v4l2:/dev/video0 ("), 1);
  EXPECT_EQ(recent_lines_with(log, before, "the camera arrived"), 0);
  rig.camera->node = "/dev/video0";
  capture::NextResult frame;
  const auto until = std::chrono::steady_clock::now() + 3s;
  do frame = waited->next(50ms);
  while (frame.status == capture::NextStatus::timeout && std::chrono::steady_clock::now() < until);
  ASSERT_EQ(frame.status, capture::NextStatus::frame);
  for (int i = 0; i < 3; ++i) waited->next(50ms);
  live::copy_recent_log(log);
  EXPECT_EQ(recent_lines_with(log, before, "v4l2:/dev/video0: the camera arrived after "), 1);
  EXPECT_EQ(recent_lines_with(log, before, "(320x240); its frames play"), 1);
  EXPECT_EQ(recent_lines_with(log, before, "--wait-camera: waiting for"), 1) << "said once";
}

// The camera.* controls reach the camera (automatic modes first, manual
// values as fractions of its ranges) and are set again after it was
// unplugged and came back with its defaults.
TEST(V4l2Source, PictureControlsAreSetAndSetAgainAfterAReconnect) {
  Rig rig;
  ASSERT_EQ(rig.open("/dev/video0", request(320, 240, 30)), "");
  capture::CameraControls controls;
  controls.auto_exposure = false;
  controls.exposure = 0.25;
  controls.gain = 1.0;
  controls.auto_white_balance = false;
  controls.white_balance = 3200;
  rig.source->apply_controls(controls);
  auto expect_applied = [&](const char* when) {
    EXPECT_EQ(rig.camera->value(V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL) << when;
    EXPECT_EQ(rig.camera->value(V4L2_CID_EXPOSURE_ABSOLUTE), 3 + std::lround(0.25 * 2044)) << when;
    EXPECT_EQ(rig.camera->value(V4L2_CID_GAIN), 255) << when;
    EXPECT_EQ(rig.camera->value(V4L2_CID_AUTO_WHITE_BALANCE), 0) << when;
    EXPECT_EQ(rig.camera->value(V4L2_CID_WHITE_BALANCE_TEMPERATURE), 3200) << when;
    EXPECT_EQ(rig.camera->value(V4L2_CID_FOCUS_AUTO), 1) << when << ": auto focus stays on";
  };
  expect_applied("at once");
  rig.camera->fail_at = rig.camera->frames + 2;
  rig.camera->failure = ENODEV;
  for (int n = 0; n < 2; ++n) ASSERT_EQ(rig.next_frame().status, capture::NextStatus::frame);
  rig.source->next(20ms);  // unplugged: its controls back to the defaults
  EXPECT_EQ(rig.camera->value(V4L2_CID_GAIN), 0);
  rig.camera->node = "/dev/video1";
  ASSERT_EQ(rig.next_frame().status, capture::NextStatus::frame);
  expect_applied("after the reconnect");
}

// The engine hands the camera.* parameters to its source as they change.
TEST(V4l2Source, TheEngineHandsTheCameraParametersToTheSource) {
  Rig rig;
  ASSERT_EQ(rig.open("/dev/video0", request(320, 240, 30)), "");
  live::ParamSet params;
  auto mosaic = live::find_style("mosaic")->make(1);
  mosaic->declare(params);
  live::EngineOptions options;
  options.camera = live::declare_camera_params(params);
  test::FakeCamera& camera = *rig.camera;
  live::Engine engine(std::move(rig.source), {mosaic.get()}, 0, params, options);
  engine.step_until(2);
  EXPECT_EQ(camera.value(V4L2_CID_FOCUS_AUTO), 1);
  ASSERT_EQ(params.set_text("camera.auto_focus=false"), "");
  ASSERT_EQ(params.set_text("camera.focus=0.5"), "");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  engine.publish_params(snapshot);
  engine.step_until(4);
  EXPECT_EQ(camera.value(V4L2_CID_FOCUS_AUTO), 0);
  EXPECT_EQ(camera.value(V4L2_CID_FOCUS_ABSOLUTE), 125);
}

// A camera's frames enter the cube and the input recording as any source's
// do: recorded through an outage, they replay with their levels in order.
TEST(V4l2Source, WhatACameraSawIsRecordedAndReplays) {
  Rig rig;
  rig.camera->fail_at = 5;
  rig.camera->failure = EIO;
  ASSERT_EQ(rig.open("/dev/video0", request(320, 240, 30)), "");
  test::TempFolder folder("camera-record");
  const std::filesystem::path file = folder.path() / "camera.mkv";
  capture::InputRecorder recorder;
  ASSERT_EQ(recorder.open(file, 320, 240, 30.0), "");
  for (int n = 0; n < 10; ++n) {
    const capture::NextResult r = rig.next_frame();
    ASSERT_EQ(r.status, capture::NextStatus::frame);
    ASSERT_EQ(recorder.write(r.frame), "");
    // A camera's pace, whatever the machine's load: the next frame comes once this one is
    // encoded (the recorder never waits; flooded, it would drop, which is another test's case).
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (recorder.stats().written < n + 1 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(2ms);
  }
  ASSERT_EQ(recorder.finish(), "");
  ASSERT_EQ(recorder.stats().dropped, 0);
  std::string error;
  auto replay = capture::make_source(file.string(), {}, error);
  ASSERT_TRUE(replay) << error;
  ASSERT_EQ(replay->open(), "");
  for (int n = 0; n < 10; ++n) {
    const capture::NextResult r = replay->next(5s);
    ASSERT_EQ(r.status, capture::NextStatus::frame) << n;
    EXPECT_NEAR(level(r.frame), test::level_of_frame(n), 1) << "frame " << n << ", lossless";
  }
  EXPECT_EQ(replay->next(5s).status, capture::NextStatus::end);
}

// ---- conversions against reference images

// A smooth random picture in Y, Cb, Cr (limited range).
struct YuvPicture {
  int width = 64, height = 48;
  std::vector<std::uint8_t> y, cb, cr;  // full resolution, subsampled by the tests as the format does
  YuvPicture() {
    std::mt19937 random(7);
    std::uniform_int_distribution<int> luma(16, 235), chroma(16, 240);
    for (int i = 0; i < width * height; ++i) {
      y.push_back(static_cast<std::uint8_t>(luma(random)));
      cb.push_back(static_cast<std::uint8_t>(chroma(random)));
      cr.push_back(static_cast<std::uint8_t>(chroma(random)));
    }
  }
};

TEST(PixelConvert, YuyvAndNv12AreWithinALevelOfTheReference) {
  const YuvPicture p;
  // YUYV: pixel pairs share the first pixel's chroma.
  std::vector<std::uint8_t> yuyv;
  for (int row = 0; row < p.height; ++row)
    for (int x = 0; x < p.width; x += 2) {
      const int i = row * p.width + x;
      yuyv.insert(yuyv.end(), {p.y[i], p.cb[i], p.y[i + 1], p.cr[i]});
    }
  capture::PixelBuffer out;
  out.resize(p.width, p.height);
  capture::yuyv_to_rgb(yuyv.data(), static_cast<std::size_t>(p.width) * 2, p.width, p.height, out);
  int worst = 0;
  for (int row = 0; row < p.height; ++row)
    for (int x = 0; x < p.width; ++x) {
      const int i = row * p.width + x, c = row * p.width + (x & ~1);
      std::uint8_t reference[3];
      capture::ycbcr_to_rgb_reference(p.y[i], p.cb[c], p.cr[c], reference);
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(out.pixel(x, row)[k] - reference[k]));
    }
  EXPECT_LE(worst, 1) << "YUYV";
  // An odd width (no library fast path): the same within a level.
  capture::PixelBuffer odd;
  odd.resize(p.width - 1, p.height);
  capture::yuyv_to_rgb(yuyv.data(), static_cast<std::size_t>(p.width) * 2, p.width - 1, p.height, odd);
  for (int row = 0; row < p.height; ++row)
    for (int x = 0; x < p.width - 1; ++x)
      for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(odd.pixel(x, row)[k] - out.pixel(x, row)[k]), 1) << x << "," << row;
  // NV12: chroma of each 2x2 block, from its top-left pixel.
  std::vector<std::uint8_t> y_plane = p.y, uv;
  for (int row = 0; row < p.height; row += 2)
    for (int x = 0; x < p.width; x += 2) uv.insert(uv.end(), {p.cb[row * p.width + x], p.cr[row * p.width + x]});
  capture::nv12_to_rgb(y_plane.data(), static_cast<std::size_t>(p.width), uv.data(), static_cast<std::size_t>(p.width),
                       p.width, p.height, out);
  worst = 0;
  for (int row = 0; row < p.height; ++row)
    for (int x = 0; x < p.width; ++x) {
      const int c = (row & ~1) * p.width + (x & ~1);
      std::uint8_t reference[3];
      capture::ycbcr_to_rgb_reference(p.y[row * p.width + x], p.cb[c], p.cr[c], reference);
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(out.pixel(x, row)[k] - reference[k]));
    }
  EXPECT_LE(worst, 1) << "NV12";
}

TEST(PixelConvert, MjpegDecodesAsOpenCvDecodesTheSameFrame) {
  // A committed picture, JPEG-encoded by OpenCV: our decoder against OpenCV's.
  const cv::Mat picture = cv::imread((test::golden_folder() / "voronoi_street.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(picture.empty());
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", picture, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90}));
  const cv::Mat reference = cv::imdecode(jpeg, cv::IMREAD_COLOR);  // BGR
  capture::JpegDecoder decoder;
  capture::PixelBuffer out;
  ASSERT_EQ(decoder.decode(jpeg.data(), jpeg.size(), out), "");
  ASSERT_EQ(out.width, reference.cols);
  ASSERT_EQ(out.height, reference.rows);
  double sum = 0.0;
  int worst = 0;
  for (int row = 0; row < out.height; ++row)
    for (int x = 0; x < out.width; ++x)
      for (int k = 0; k < 3; ++k) {
        const int d = std::abs(out.pixel(x, row)[k] - reference.at<cv::Vec3b>(row, x)[2 - k]);
        sum += d;
        worst = std::max(worst, d);
      }
  EXPECT_LT(sum / (3.0 * out.width * out.height), 0.5) << "mean difference, levels";
  EXPECT_LE(worst, 4);
  // A frame that is not JPEG at all is said, not a crash.
  std::vector<std::uint8_t> broken(400, 0x5a);
  EXPECT_NE(decoder.decode(broken.data(), broken.size(), out), "");
}

// ---- the command line with no cameras on this machine (a render of a camera needs --frames: it has no end)

TEST(CameraCommandLine, AMissingCameraIsStatusTwoNamingIt) {
  const test::CommandResult v4l2 = test::run_cubism("render --input v4l2:/dev/video9 --frames 10 --out /tmp/cubism-no-camera.mp4");
  EXPECT_EQ(v4l2.status, 2) << v4l2.output;
  EXPECT_NE(v4l2.output.find("v4l2:/dev/video9: no such camera"), std::string::npos) << v4l2.output;
  const test::CommandResult libcamera = test::run_cubism("render --input libcamera:0 --frames 10 --out /tmp/cubism-no-camera.mp4");
  EXPECT_EQ(libcamera.status, 2) << libcamera.output;
  EXPECT_NE(libcamera.output.find("libcamera:0: no cameras found"), std::string::npos) << libcamera.output;
}

}  // namespace
}  // namespace cubism
