// Tests for capture/: the frame pool, the synthetic scenes and the index pattern,
// make_source's URI handling, and FileSource on clips made here with the ffmpeg CLI.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <random>
#include <string_view>
#include <vector>

#include "capture/file_source.hpp"
#include "capture/frame.hpp"
#include "capture/frame_source.hpp"
#include "capture/shared_source.hpp"
#include "capture/source_log.hpp"
#include "capture/synthetic_source.hpp"

#ifndef CUBISM_RECORDINGS_DIR
#error "CUBISM_RECORDINGS_DIR must name the recordings folder"
#endif

namespace cubism::capture {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

constexpr milliseconds kNoWait{0};

bool have_ffmpeg() { return std::system("ffmpeg -version >/dev/null 2>&1") == 0; }

// A scratch folder per test, removed afterwards.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("cubism_capture_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

bool run(const std::string& command) { return std::system(command.c_str()) == 0; }

// The 20-frame 160x120 test clip from the brief, with the index up front so a truncated copy still opens.
bool make_test_clip(const fs::path& out) {
  return run("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc2=size=160x120:rate=25 -frames:v 20 "
             "-pix_fmt yuv420p -c:v libx264 -movflags +faststart '" + out.string() + "'");
}

cv::Mat as_mat(const PixelBuffer& b) {
  return cv::Mat(b.height, b.width, CV_8UC3, const_cast<std::uint8_t*>(b.rgb.data()));
}

PixelBuffer pattern(std::int64_t index, int w = 320, int h = 240) {
  PixelBuffer b;
  b.resize(w, h);
  draw_index_pattern(index, b);
  return b;
}

// (1 - w) * frame k + w * frame k+1, rounded to 8 bits as a renderer would.
cv::Mat blend(std::int64_t k, double w, int width = 320, int height = 240) {
  const PixelBuffer a = pattern(k, width, height);
  const PixelBuffer b = pattern(k + 1, width, height);
  cv::Mat out;
  cv::addWeighted(as_mat(a), 1.0 - w, as_mat(b), w, 0.0, out);
  return out;
}

IndexReading read(const cv::Mat& m, bool bottom_up = false) {
  return read_index_pattern(m.data, m.cols, m.rows, static_cast<int>(m.step), bottom_up);
}

std::unique_ptr<FrameSource> open_source(const std::string& uri, SourceOptions options = {}) {
  std::string error;
  auto source = make_source(uri, options, error);
  EXPECT_NE(source, nullptr) << error;
  if (!source) return nullptr;
  const std::string open_error = source->open();
  EXPECT_EQ(open_error, "");
  return open_error.empty() ? std::move(source) : nullptr;
}

// Pulls frames until the source stops; checks they are numbered 0, 1, ...
std::vector<Frame> drain(FrameSource& source, std::size_t limit, NextStatus& last) {
  std::vector<Frame> frames;
  while (frames.size() < limit) {
    NextResult r = source.next(milliseconds(1000));
    last = r.status;
    if (r.status != NextStatus::frame) break;
    EXPECT_EQ(r.frame.index, static_cast<std::int64_t>(frames.size()));
    frames.push_back(std::move(r.frame));
  }
  return frames;
}

bool same_pixels(const Frame& a, const Frame& b) {
  return a.width == b.width && a.height == b.height && a.pixels->rgb == b.pixels->rgb;
}

// ---- FramePool

// A hub shares one source: every view gets the very frames the others get,
// numbered from 0 from when it joined; one closing leaves the rest; the
// source's end reaches them all.
TEST(SourceHub, ViewsShareEveryFrameNumberedFromWhenTheyJoined) {
  SourceOptions options;
  options.paced = true;
  std::string error;
  // Quiet for 0.3 s (the views join meanwhile), then 30 frames at 100 fps, then the end.
  auto source = make_source("synth:ball?size=64x48&fps=100&frames=30&stall_after=0&stall_seconds=0.3", options, error);
  ASSERT_TRUE(source) << error;
  ASSERT_EQ(source->open(), "");
  std::shared_ptr<SourceHub> hub = SourceHub::start(std::move(source));
  std::unique_ptr<FrameSource> a = hub->view(), b = hub->view();
  EXPECT_EQ(a->describe().width, 64);
  hub.reset();  // the views keep it going
  std::vector<const PixelBuffer*> seen_by_a;
  for (std::int64_t i = 0; i < 30; ++i) {
    const NextResult fa = a->next(std::chrono::seconds(2));
    ASSERT_EQ(fa.status, NextStatus::frame) << i;
    EXPECT_EQ(fa.frame.index, i);
    seen_by_a.push_back(fa.frame.pixels.get());
    if (i < 10) {
      const NextResult fb = b->next(std::chrono::seconds(2));
      ASSERT_EQ(fb.status, NextStatus::frame) << i;
      EXPECT_EQ(fb.frame.index, i);
      EXPECT_EQ(fb.frame.pixels.get(), fa.frame.pixels.get()) << "the same frame, not a copy";
    }
    if (i == 10) b->close();  // a leaves alone from here
  }
  EXPECT_EQ(a->next(std::chrono::seconds(2)).status, NextStatus::end);
  EXPECT_EQ(b->next(std::chrono::milliseconds(10)).status, NextStatus::error);  // closed: nothing more
}

TEST(SourceHub, AViewThatJoinsLateStartsAtZeroWithTheFrameOfTheMoment) {
  SourceOptions options;
  options.paced = true;
  std::string error;
  auto source = make_source("synth:index?size=64x48&fps=100&stall_after=0&stall_seconds=0.3", options, error);
  ASSERT_TRUE(source) << error;
  ASSERT_EQ(source->open(), "");
  std::shared_ptr<SourceHub> hub = SourceHub::start(std::move(source));
  std::unique_ptr<FrameSource> early = hub->view();
  NextResult first;
  for (int i = 0; i < 20; ++i) first = early->next(std::chrono::seconds(2));
  ASSERT_EQ(first.frame.index, 19);
  std::unique_ptr<FrameSource> late = hub->view();
  const NextResult joined = late->next(std::chrono::seconds(2));
  ASSERT_EQ(joined.status, NextStatus::frame);
  EXPECT_EQ(joined.frame.index, 0);
  // It is one of the frames `early` gets next, not one from before it joined.
  bool found = false;
  for (int i = 0; i < 8 && !found; ++i) found = early->next(std::chrono::seconds(2)).frame.pixels == joined.frame.pixels;
  EXPECT_TRUE(found);
}

TEST(FramePool, RecyclesReleasedBuffersWithoutGrowing) {
  FramePool pool(3);
  const std::uint8_t* first_data = nullptr;
  for (int i = 0; i < 100; ++i) {
    std::shared_ptr<PixelBuffer> b = pool.acquire(64, 48);
    ASSERT_EQ(b->rgb.size(), 64u * 48u * 3u);
    if (i == 0) first_data = b->rgb.data();
    Frame f;
    f.pixels = b;  // handed over, then dropped: the buffer is free again
  }
  EXPECT_EQ(pool.growths(), 0u);
  EXPECT_EQ(pool.size(), 3u);
  // Steady state reuses the same storage: a same-size acquire must not reallocate.
  bool seen_again = false;
  for (int i = 0; i < 3; ++i) seen_again |= pool.acquire(64, 48)->rgb.data() == first_data;
  EXPECT_TRUE(seen_again);
}

TEST(FramePool, GrowsOnlyWhenEveryBufferIsHeld) {
  FramePool pool(2);
  std::vector<std::shared_ptr<const PixelBuffer>> held;
  held.push_back(pool.acquire(32, 32));
  held.push_back(pool.acquire(32, 32));
  EXPECT_EQ(pool.growths(), 0u);
  held.push_back(pool.acquire(32, 32));
  EXPECT_EQ(pool.growths(), 1u);
  EXPECT_EQ(pool.size(), 3u);
  EXPECT_NE(held[0], held[1]);
  EXPECT_NE(held[1], held[2]);
  held.clear();
  for (int i = 0; i < 20; ++i) held.push_back(pool.acquire(32, 32)), held.erase(held.begin());
  EXPECT_EQ(pool.growths(), 1u);
  EXPECT_EQ(pool.size(), 3u);
}

TEST(FramePool, ResizesARecycledBuffer) {
  FramePool pool(1);
  { auto b = pool.acquire(10, 10); }
  auto b = pool.acquire(20, 5);
  EXPECT_EQ(b->width, 20);
  EXPECT_EQ(b->height, 5);
  EXPECT_EQ(b->rgb.size(), 20u * 5u * 3u);
  EXPECT_EQ(pool.growths(), 0u);
}

// ---- index pattern

TEST(IndexPattern, RoundTripsExactFrames) {
  std::vector<std::int64_t> indices;
  for (std::int64_t i = 0; i < 300; ++i) indices.push_back(i);
  for (std::int64_t i : {1023LL, 1024LL, 65535LL, (1LL << 20) + 3, (1LL << 23) - 1, (1LL << 23), (1LL << 24) - 1})
    indices.push_back(i);
  for (std::int64_t index : indices) {
    const PixelBuffer b = pattern(index);
    const IndexReading r = read_index_pattern(b.rgb.data(), b.width, b.height, b.width * 3, false);
    ASSERT_TRUE(r.ok) << index;
    EXPECT_EQ(r.rounded, index);
    EXPECT_NEAR(r.time, static_cast<double>(index), 0.02) << index;
  }
}

TEST(IndexPattern, ReadsBlendsOfConsecutiveFrames) {
  for (std::int64_t k : {0LL, 1LL, 2LL, 3LL, 7LL, 8LL, 15LL, 254LL, 255LL, 1023LL, (1LL << 20) + 3}) {
    for (double w : {0.1, 0.3, 0.7, 0.9}) {
      const IndexReading r = read(blend(k, w));
      ASSERT_TRUE(r.ok) << k << " w " << w;
      EXPECT_EQ(r.rounded, k + (w > 0.5 ? 1 : 0)) << k << " w " << w;
      EXPECT_NEAR(r.time, static_cast<double>(k) + w, 0.02) << k << " w " << w;
    }
  }
}

TEST(IndexPattern, SurvivesScalingAndBottomUpRows) {
  for (std::int64_t k : {5LL, 6LL, 100LL, (1LL << 20) + 3}) {
    for (double w : {0.0, 0.1, 0.3, 0.7, 0.9}) {
      const cv::Mat frame = blend(k, w);
      for (cv::Size size : {cv::Size(640, 480), cv::Size(160, 120)}) {
        cv::Mat scaled;
        cv::resize(frame, scaled, size, 0, 0, cv::INTER_LINEAR);
        const IndexReading r = read(scaled);
        ASSERT_TRUE(r.ok) << k << " w " << w << " at " << size.width;
        EXPECT_NEAR(r.time, static_cast<double>(k) + w, 0.02) << k << " w " << w << " at " << size.width;
      }
      cv::Mat flipped;
      cv::flip(frame, flipped, 0);  // rows bottom-up, as glReadPixels returns them
      const IndexReading up = read(flipped, true);
      ASSERT_TRUE(up.ok) << k << " w " << w;
      EXPECT_NEAR(up.time, static_cast<double>(k) + w, 0.02);
      EXPECT_FALSE(read(flipped, false).ok) << "upside-down must not pass as a pattern";
    }
  }
}

TEST(IndexPattern, HonoursRowStride) {
  const PixelBuffer b = pattern(4242);
  const int stride = b.width * 3 + 64;
  std::vector<std::uint8_t> padded(static_cast<std::size_t>(stride) * b.height, 77);
  for (int y = 0; y < b.height; ++y) std::copy_n(b.pixel(0, y), b.width * 3, padded.data() + y * stride);
  const IndexReading r = read_index_pattern(padded.data(), b.width, b.height, stride, false);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.rounded, 4242);
}

TEST(IndexPattern, RejectsOtherImages) {
  auto ball = open_source("synth:ball");
  ASSERT_NE(ball, nullptr);
  const NextResult f = ball->next(kNoWait);
  ASSERT_EQ(f.status, NextStatus::frame);
  EXPECT_FALSE(read_index_pattern(f.frame.pixels->rgb.data(), f.frame.width, f.frame.height, f.frame.width * 3, false).ok);

  cv::Mat grey(240, 320, CV_8UC3, cv::Scalar(128, 128, 128));
  EXPECT_FALSE(read(grey).ok);
  // A blend of two frames that are not neighbours changes several Gray bits at once.
  cv::Mat a = as_mat(pattern(10)).clone(), b = as_mat(pattern(21)).clone(), mixed;
  cv::addWeighted(a, 0.5, b, 0.5, 0.0, mixed);
  EXPECT_FALSE(read(mixed).ok);
  EXPECT_FALSE(read_index_pattern(nullptr, 320, 240, 960, false).ok);
}

TEST(IndexPattern, SurvivesH264) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  // 30 plain frames, then 4 blends: what a renderer interpolating between inputs writes.
  std::vector<double> times;
  {
    std::ofstream raw(dir / "index.rgb", std::ios::binary);
    for (std::int64_t i = 0; i < 30; ++i) {
      const PixelBuffer b = pattern(1000 + i);
      raw.write(reinterpret_cast<const char*>(b.rgb.data()), static_cast<std::streamsize>(b.rgb.size()));
      times.push_back(1000.0 + i);
    }
    for (double w : {0.1, 0.3, 0.7, 0.9}) {
      const cv::Mat m = blend(1040, w);
      raw.write(reinterpret_cast<const char*>(m.data), static_cast<std::streamsize>(m.total() * 3));
      times.push_back(1040.0 + w);
    }
  }
  ASSERT_TRUE(run("ffmpeg -nostdin -loglevel error -y -f rawvideo -pix_fmt rgb24 -s 320x240 -r 25 -i '" +
                  (dir / "index.rgb").string() + "' -c:v libx264 -crf 30 -pix_fmt yuv420p '" +
                  (dir / "index.mp4").string() + "'"));
  FileSource source((dir / "index.mp4").string(), {});
  ASSERT_EQ(source.open(), "");
  NextStatus last{};
  const std::vector<Frame> frames = drain(source, 100, last);
  ASSERT_EQ(frames.size(), times.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    const IndexReading r = read_index_pattern(f.pixels->rgb.data(), f.width, f.height, f.width * 3, false);
    ASSERT_TRUE(r.ok) << "frame " << i;
    EXPECT_NEAR(r.time, times[i], 0.02) << "frame " << i;
  }
}

// ---- synthetic sources

TEST(SyntheticSource, ScenesAreDeterministic) {
  for (const char* uri : {"synth:ball", "synth:pan", "synth:index"}) {
    auto a = open_source(uri);
    auto b = open_source(uri);
    ASSERT_TRUE(a && b);
    NextResult fa, fb;
    for (int i = 0; i <= 17; ++i) fa = a->next(kNoWait);
    for (int i = 0; i <= 17; ++i) fb = b->next(kNoWait);
    ASSERT_EQ(fa.status, NextStatus::frame);
    ASSERT_EQ(fb.status, NextStatus::frame);
    EXPECT_EQ(fa.frame.index, 17);
    EXPECT_TRUE(same_pixels(fa.frame, fb.frame)) << uri;
  }
}

TEST(SyntheticSource, BallMovesAndIsRedWhereExpected) {
  auto source = open_source("synth:ball");
  ASSERT_NE(source, nullptr);
  std::vector<Frame> frames;
  for (int i = 0; i <= 10; ++i) frames.push_back(source->next(kNoWait).frame);
  EXPECT_FALSE(same_pixels(frames[0], frames[10]));
  for (int i : {0, 10}) {
    const auto ball = SyntheticSource::ball_at(i, 320, 240);
    EXPECT_NEAR(ball.radius, 30.0, 0.01);
    const std::uint8_t* p = frames[i].pixels->pixel(static_cast<int>(ball.x), static_cast<int>(ball.y));
    EXPECT_GT(p[0], 150) << "frame " << i;
    EXPECT_LT(p[1], 80) << "frame " << i;
    EXPECT_LT(p[2], 80) << "frame " << i;
  }
  const auto b0 = SyntheticSource::ball_at(0, 320, 240);
  const auto b10 = SyntheticSource::ball_at(10, 320, 240);
  EXPECT_GT(std::hypot(b10.x - b0.x, b10.y - b0.y), 20.0);
  // The old position shows background again: not red.
  const std::uint8_t* q = frames[10].pixels->pixel(static_cast<int>(b0.x), static_cast<int>(b0.y));
  EXPECT_FALSE(q[0] > 150 && q[1] < 80 && q[2] < 80);
}

TEST(SyntheticSource, BallStaysInsideAndBounces) {
  for (std::int64_t i = 0; i < 2000; ++i) {
    const auto b = SyntheticSource::ball_at(i, 320, 240);
    ASSERT_GE(b.x - b.radius, -1e-9);
    ASSERT_LE(b.x + b.radius, 320 + 1e-9);
    ASSERT_GE(b.y - b.radius, -1e-9);
    ASSERT_LE(b.y + b.radius, 240 + 1e-9);
  }
}

TEST(SyntheticSource, PanMovesByItsStatedFlow) {
  auto source = open_source("synth:pan");
  ASSERT_NE(source, nullptr);
  const Frame a = source->next(kNoWait).frame;
  const Frame b = source->next(kNoWait).frame;
  const int dx = SyntheticSource::pan_dx, dy = SyntheticSource::pan_dy;
  for (int y = dy; y < 240; y += 7) {
    for (int x = dx; x < 320; x += 5) {
      const std::uint8_t* pa = a.pixels->pixel(x - dx, y - dy);
      const std::uint8_t* pb = b.pixels->pixel(x, y);
      ASSERT_TRUE(pa[0] == pb[0] && pa[1] == pb[1] && pa[2] == pb[2]) << x << "," << y;
    }
  }
  EXPECT_FALSE(same_pixels(a, b));
}

TEST(SyntheticSource, IndexSceneShowsTheFrameIndex) {
  auto source = open_source("synth:index?size=640x360");
  ASSERT_NE(source, nullptr);
  EXPECT_EQ(source->describe().width, 640);
  EXPECT_EQ(source->describe().height, 360);
  for (std::int64_t i = 0; i < 40; ++i) {
    const NextResult r = source->next(kNoWait);
    ASSERT_EQ(r.status, NextStatus::frame);
    const IndexReading reading =
        read_index_pattern(r.frame.pixels->rgb.data(), r.frame.width, r.frame.height, r.frame.width * 3, false);
    ASSERT_TRUE(reading.ok);
    EXPECT_EQ(reading.rounded, i);
  }
}

TEST(SyntheticSource, FramesQueryEndsAfterExactlyN) {
  auto source = open_source("synth:ball?frames=7");
  ASSERT_NE(source, nullptr);
  EXPECT_EQ(source->describe().frame_count, 7);
  NextStatus last{};
  EXPECT_EQ(drain(*source, 100, last).size(), 7u);
  EXPECT_EQ(last, NextStatus::end);
  EXPECT_EQ(source->next(kNoWait).status, NextStatus::end);
}

TEST(SyntheticSource, LoopRestartsTheSceneAndKeepsNumbering) {
  auto source = open_source("synth:index?frames=5", SourceOptions{.paced = false, .loop = true, .camera = {}});
  ASSERT_NE(source, nullptr);
  NextStatus last{};
  const std::vector<Frame> frames = drain(*source, 12, last);
  ASSERT_EQ(frames.size(), 12u);
  for (const Frame& f : frames) {
    const IndexReading r = read_index_pattern(f.pixels->rgb.data(), f.width, f.height, f.width * 3, false);
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(r.rounded, f.index % 5);
  }
}

TEST(SyntheticSource, PacedDeliversAtItsRateAndTimesOut) {
  auto source = open_source("synth:index?fps=50", SourceOptions{.paced = true, .loop = false, .camera = {}});
  ASSERT_NE(source, nullptr);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(source->next(milliseconds(1000)).status, NextStatus::frame);  // frame 0 is due at once
  EXPECT_EQ(source->next(kNoWait).status, NextStatus::timeout);           // frame 1 is 20 ms away
  for (int i = 1; i <= 5; ++i) {
    const NextResult r = source->next(milliseconds(1000));
    ASSERT_EQ(r.status, NextStatus::frame);
    EXPECT_EQ(r.frame.index, i);
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(elapsed, 0.095);
  EXPECT_LT(elapsed, 1.0);
}

// ---- make_source

TEST(MakeSource, ParsesSyntheticQueries) {
  auto source = open_source("synth:pan?size=64x48&fps=30&frames=3");
  ASSERT_NE(source, nullptr);
  const SourceInfo info = source->describe();
  EXPECT_EQ(info.uri, "synth:pan?size=64x48&fps=30&frames=3");
  EXPECT_EQ(info.width, 64);
  EXPECT_EQ(info.height, 48);
  EXPECT_DOUBLE_EQ(info.fps, 30.0);
  EXPECT_EQ(info.frame_count, 3);
  const NextResult r = source->next(kNoWait);
  ASSERT_EQ(r.status, NextStatus::frame);
  EXPECT_EQ(r.frame.width, 64);
  EXPECT_EQ(r.frame.pixels->rgb.size(), 64u * 48u * 3u);
}

TEST(MakeSource, DefaultsAre320x240At25Endless) {
  auto source = open_source("synth:ball");
  ASSERT_NE(source, nullptr);
  const SourceInfo info = source->describe();
  EXPECT_EQ(info.width, 320);
  EXPECT_EQ(info.height, 240);
  EXPECT_DOUBLE_EQ(info.fps, 25.0);
  EXPECT_EQ(info.frame_count, -1);
}

TEST(MakeSource, RejectsBadUrisWithOneLine) {
  std::string error;
  EXPECT_EQ(make_source("synth:foo", {}, error), nullptr);
  EXPECT_EQ(error, "unknown synthetic scene \"foo\" (known: ball, pan, index, halves)");
  for (const char* uri : {"synth:ball?size=abc", "synth:ball?size=10x10", "synth:ball?fps=0", "synth:ball?fps=x",
                          "synth:ball?frames=0", "synth:ball?frames=2.5", "synth:ball?colour=red", "synth:ball?",
                          "synth:ball?size"}) {
    error.clear();
    EXPECT_EQ(make_source(uri, {}, error), nullptr) << uri;
    EXPECT_NE(error.find(uri), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos);
  }
  // A camera URI that names no camera; one that does is a source (whether it opens is open()'s to say).
  for (const char* uri : {"v4l2:", "libcamera:"}) {
    error.clear();
    EXPECT_EQ(make_source(uri, {}, error), nullptr) << uri;
    EXPECT_NE(error.find("names no camera"), std::string::npos) << error;
  }
  for (const char* uri : {"v4l2:/dev/video0", "libcamera:0"}) {
    error.clear();
    EXPECT_NE(make_source(uri, {}, error), nullptr) << uri;
  }
  error.clear();
  EXPECT_EQ(make_source("", {}, error), nullptr);
  EXPECT_FALSE(error.empty());
}

// What a synthetic input's message quotes of it is cut short and never
// half a UTF-8 character, wherever in the URI the long part is.
TEST(MakeSource, AMessageQuotesAHugeUriShort) {
  const std::string huge(1 << 20, 'k');
  for (const std::string& uri : {"synth:ball?" + huge, "synth:ball?" + huge + "=1", "synth:" + huge}) {
    std::string error;
    EXPECT_EQ(make_source(uri, {}, error), nullptr);
    EXPECT_NE(error.find("kkkk..."), std::string::npos) << error.substr(0, 300);
    EXPECT_LT(error.size(), 400u) << error.substr(0, 300);
  }
  // 79 bytes, then a two-byte character across the 80-byte cut.
  const std::string name = std::string(79, 'u') + "\xC3\xA9" + "x";
  std::string error;
  EXPECT_EQ(make_source("synth:" + name, {}, error), nullptr);
  EXPECT_EQ(error, "unknown synthetic scene \"" + std::string(79, 'u') + "...\" (known: ball, pan, index, halves)");
  // An exclusive scene that is busy says so with its URI cut short too.
  std::string uri = "synth:ball?exclusive=1&size=32x16";
  while (uri.size() < 100000) uri += "&fps=25";
  const auto first = open_source(uri);
  ASSERT_NE(first, nullptr);
  const auto second = make_source(uri, {}, error);
  ASSERT_NE(second, nullptr) << error;
  const std::string busy = second->open();
  EXPECT_NE(busy.find("is busy"), std::string::npos) << busy.substr(0, 300);
  EXPECT_LT(busy.size(), 300u) << busy.substr(0, 300);
}

// ---- FileSource

TEST(FileSource, MissingFileNamesIt) {
  ScratchDir dir;
  const std::string path = (dir / "no_such_clip.mp4").string();
  std::string error;
  auto source = make_source(path, {}, error);
  ASSERT_NE(source, nullptr);
  const std::string message = source->open();
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("does not exist"), std::string::npos) << message;
  EXPECT_EQ(source->next(kNoWait).status, NextStatus::error);
}

TEST(FileSource, GarbageFileIsNotDecodable) {
  ScratchDir dir;
  const fs::path path = dir / "x.mp4";
  {
    std::ofstream junk(path, std::ios::binary);
    for (int i = 0; i < 4096; ++i) junk.put(static_cast<char>((i * 7919 + 13) & 0xff));
  }
  FileSource source(path.string(), {});
  const std::string message = source.open();
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("cannot be decoded"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos);

  const fs::path text = dir / "notes.mp4";
  std::ofstream(text) << "this is a text file, not a video\n";
  FileSource text_source(text.string(), {});
  EXPECT_NE(text_source.open().find("cannot be decoded"), std::string::npos);

  FileSource folder(dir.path().string(), {});
  EXPECT_NE(folder.open().find("not a regular file"), std::string::npos);
}

TEST(FileSource, ReadsEveryFrameThenEnds) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "out.mp4";
  ASSERT_TRUE(make_test_clip(clip));
  FileSource source(clip.string(), {});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.uri, clip.string());
  EXPECT_EQ(info.width, 160);
  EXPECT_EQ(info.height, 120);
  EXPECT_DOUBLE_EQ(info.fps, 25.0);
  EXPECT_EQ(info.frame_count, 20);
  NextStatus last{};
  const std::vector<Frame> frames = drain(source, 100, last);
  EXPECT_EQ(frames.size(), 20u);
  EXPECT_EQ(last, NextStatus::end);
  EXPECT_EQ(source.next(kNoWait).status, NextStatus::end);
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames[0].width, 160);
  EXPECT_EQ(frames[0].pixels->rgb.size(), 160u * 120u * 3u);
  EXPECT_FALSE(same_pixels(frames[0], frames[10]));
  EXPECT_GT(frames[1].capture_time_ns, 0);
  EXPECT_GE(frames[1].capture_time_ns, frames[0].capture_time_ns);
}

TEST(FileSource, ConvertsToRgb) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "red.mp4";
  ASSERT_TRUE(run("ffmpeg -nostdin -loglevel error -y -f lavfi -i color=c=red:size=64x64:rate=25 -frames:v 3 "
                  "-pix_fmt yuv420p -c:v libx264 '" + clip.string() + "'"));
  FileSource source(clip.string(), {});
  ASSERT_EQ(source.open(), "");
  const NextResult r = source.next(kNoWait);
  ASSERT_EQ(r.status, NextStatus::frame);
  const std::uint8_t* p = r.frame.pixels->pixel(32, 32);
  EXPECT_GT(p[0], 200);
  EXPECT_LT(p[1], 40);
  EXPECT_LT(p[2], 40);
}

TEST(FileSource, LoopsWithConsecutiveNumbers) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "out.mp4";
  ASSERT_TRUE(make_test_clip(clip));
  FileSource source(clip.string(), SourceOptions{.paced = false, .loop = true, .camera = {}});
  ASSERT_EQ(source.open(), "");
  NextStatus last{};
  const std::vector<Frame> frames = drain(source, 45, last);
  ASSERT_EQ(frames.size(), 45u);
  EXPECT_EQ(frames.back().index, 44);
  // The second and third passes show the file's frames again from frame 0.
  EXPECT_TRUE(same_pixels(frames[0], frames[20]));
  EXPECT_TRUE(same_pixels(frames[19], frames[39]));
  EXPECT_TRUE(same_pixels(frames[4], frames[44]));
}

TEST(FileSource, TruncatedFileEndsCleanly) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "out.mp4";
  ASSERT_TRUE(make_test_clip(clip));
  const fs::path cut = dir / "cut.mp4";
  {
    std::ifstream in(clip, std::ios::binary);
    std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream out(cut, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() * 6 / 10));
  }
  FileSource source(cut.string(), {});
  ASSERT_EQ(source.open(), "");
  NextStatus last{};
  const std::vector<Frame> frames = drain(source, 100, last);
  EXPECT_EQ(last, NextStatus::end);
  EXPECT_GE(frames.size(), 1u);
  EXPECT_LT(frames.size(), 20u);
}

TEST(FileSource, PacedTimesOutBeforeTheNextFrameIsDue) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "out.mp4";
  ASSERT_TRUE(make_test_clip(clip));
  FileSource source(clip.string(), SourceOptions{.paced = true, .loop = false, .camera = {}});
  ASSERT_EQ(source.open(), "");
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(source.next(milliseconds(1000)).status, NextStatus::frame);
  EXPECT_EQ(source.next(milliseconds(5)).status, NextStatus::timeout);  // due 40 ms after frame 0
  for (int i = 1; i <= 3; ++i) {
    const NextResult r = source.next(milliseconds(1000));
    ASSERT_EQ(r.status, NextStatus::frame);
    EXPECT_EQ(r.frame.index, i);  // the timed-out frame was kept, not skipped
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(elapsed, 0.115);
  EXPECT_LT(elapsed, 1.0);
}

// ---- committed recordings

TEST(Recordings, CommittedClipsOpen) {
  struct Clip {
    const char* name;
    int width, height;
    std::int64_t frames;
  };
  for (const Clip& clip : {Clip{"testsrc-320x240.mp4", 320, 240, 150}, Clip{"mandelbrot-640x480.mp4", 640, 480, 200},
                           Clip{"street-640x480.mp4", 640, 480, 150}, Clip{"ball-320x240.mp4", 320, 240, 150},
                           Clip{"index-320x240.mp4", 320, 240, 100}}) {
    const std::string path = std::string(CUBISM_RECORDINGS_DIR) + "/" + clip.name;
    FileSource source(path, {});
    ASSERT_EQ(source.open(), "") << "regenerate with recordings/make_recordings.sh";
    const SourceInfo info = source.describe();
    EXPECT_EQ(info.width, clip.width) << clip.name;
    EXPECT_EQ(info.height, clip.height) << clip.name;
    EXPECT_DOUBLE_EQ(info.fps, 25.0) << clip.name;
    EXPECT_EQ(info.frame_count, clip.frames) << clip.name;
    NextStatus last{};
    EXPECT_EQ(drain(source, 1000, last).size(), static_cast<std::size_t>(clip.frames)) << clip.name;
    EXPECT_EQ(last, NextStatus::end);
  }
}

// The index clip, rendered by cubism and encoded to H.264, decodes to frames
// 0..99 in order: the file path loses, repeats and reorders nothing.
TEST(Recordings, IndexClipDecodesEveryFrameInOrder) {
  FileSource source(std::string(CUBISM_RECORDINGS_DIR) + "/index-320x240.mp4", {});
  ASSERT_EQ(source.open(), "") << "regenerate with make recordings";
  NextStatus last{};
  const std::vector<Frame> frames = drain(source, 1000, last);
  ASSERT_EQ(frames.size(), 100u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const PixelBuffer& pixels = *frames[k].pixels;
    const IndexReading reading = read_index_pattern(pixels.rgb.data(), pixels.width, pixels.height,
                                                    pixels.width * 3, false);
    ASSERT_TRUE(reading.ok) << "frame " << k;
    EXPECT_EQ(reading.rounded, static_cast<std::int64_t>(k));
    EXPECT_NEAR(reading.time, static_cast<double>(k), 0.05);
  }
}

// What capture warned of, for the tests below (the program routes it to its log).
std::vector<std::string>& warnings_seen() {
  static std::vector<std::string> lines;
  return lines;
}
void collect(SourceLogLevel level, std::string_view line) {
  if (level == SourceLogLevel::warning) warnings_seen().emplace_back(line);
}
struct CollectWarnings {
  CollectWarnings() {
    warnings_seen().clear();
    set_source_log(collect);
  }
  ~CollectWarnings() { set_source_log(nullptr); }
};

// A copy of the committed 150-frame clip with bytes in its middle overwritten.
fs::path damaged_copy(const ScratchDir& dir) {
  const fs::path copy = dir / "damaged.mp4";
  fs::copy_file(fs::path(CUBISM_RECORDINGS_DIR) / "testsrc-320x240.mp4", copy);
  std::fstream file(copy, std::ios::in | std::ios::out | std::ios::binary);
  file.seekp(0, std::ios::end);
  const std::streamoff size = file.tellp();
  file.seekp(size / 2);
  std::mt19937 random(19);
  for (int i = 0; i < 20000; ++i) file.put(static_cast<char>(random() & 0xff));
  return copy;
}

// Issue 19: a decode error in the middle of a file silently ended the input
// (30 of 90 frames). Now the frames after it decode, with one warning that
// names the file and the frame.
TEST(FileSourceDamage, AMiddleThatDoesNotDecodeIsOneWarningAndTheFramesAfterItGoOn) {
  ScratchDir dir;
  const fs::path copy = damaged_copy(dir);
  CollectWarnings collecting;
  FileSource source(copy.string(), SourceOptions{});
  ASSERT_EQ(source.open(), "");
  int frames = 0;
  NextResult result;
  while ((result = source.next(milliseconds(1000))).status == NextStatus::frame) ++frames;
  EXPECT_EQ(result.status, NextStatus::end) << result.message;
  EXPECT_GT(frames, 100) << "the frames after the damage";
  EXPECT_LT(frames, 150) << "the damaged ones are not pictures of the file";
  ASSERT_EQ(warnings_seen().size(), 1u);
  EXPECT_NE(warnings_seen()[0].find(copy.string()), std::string::npos) << warnings_seen()[0];
  EXPECT_NE(warnings_seen()[0].find("damaged at frame "), std::string::npos) << warnings_seen()[0];
}

TEST(FileSourceDamage, AnUndamagedFileDecodesEveryFrameWithoutAWarning) {
  CollectWarnings collecting;
  FileSource source((fs::path(CUBISM_RECORDINGS_DIR) / "testsrc-320x240.mp4").string(), SourceOptions{});
  ASSERT_EQ(source.open(), "");
  EXPECT_EQ(source.describe().frame_count, 150);
  int frames = 0;
  while (source.next(milliseconds(1000)).status == NextStatus::frame) ++frames;
  EXPECT_EQ(frames, 150);
  EXPECT_TRUE(warnings_seen().empty());
}

TEST(FileSourceDamage, RenderGoesOnPastTheDamageWithStatusZeroAndOneWarning) {
  ScratchDir dir;
  const fs::path copy = damaged_copy(dir);
  const std::string command = std::string(CUBISM_BINARY) + " render --input '" + copy.string() +
                              "' --style mosaic --out '" + (dir / "out").string() + "/' 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char chunk[4096];
  while (std::size_t n = std::fread(chunk, 1, sizeof chunk, pipe)) output.append(chunk, n);
  const int status = ::pclose(pipe);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << output;
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 1) << output;
  EXPECT_NE(output.find("damaged at frame "), std::string::npos) << output;
  int pictures = 0;
  for (const auto& entry : fs::directory_iterator(dir / "out")) pictures += entry.path().extension() == ".png";
  EXPECT_GT(pictures, 100);
}

// Variable frame rate: each frame carries its own presentation time.
TEST(FileSourceTimes, AVariableRateClipKeepsEachFramesPresentationTime) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "vfr.mkv";
  // Frame n at n^2 * 10 ms (Matroska counts milliseconds).
  ASSERT_TRUE(run("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc2=size=64x48:rate=25 -frames:v 12 "
                  "-vf 'settb=1/1000,setpts=N*N*10' -fps_mode passthrough -enc_time_base 1/1000 -c:v ffv1 '" + clip.string() + "'"));
  FileSource source(clip.string(), SourceOptions{});
  ASSERT_EQ(source.open(), "");
  for (int n = 0; n < 12; ++n) {
    NextResult result = source.next(milliseconds(1000));
    ASSERT_EQ(result.status, NextStatus::frame) << n;
    EXPECT_NEAR(static_cast<double>(result.frame.pts_ns), n * n * 10e6, 1.1e6) << n;
  }
  EXPECT_EQ(source.next(milliseconds(1000)).status, NextStatus::end);
}

TEST(FileSourceTimes, LoopPassesContinueThePresentationTimes) {
  SourceOptions options;
  options.loop = true;
  FileSource source((fs::path(CUBISM_RECORDINGS_DIR) / "testsrc-320x240.mp4").string(), options);
  ASSERT_EQ(source.open(), "");
  std::int64_t last = -1;
  for (int n = 0; n < 160; ++n) {
    NextResult result = source.next(milliseconds(1000));
    ASSERT_EQ(result.status, NextStatus::frame) << n;
    EXPECT_EQ(result.frame.index, n);
    EXPECT_GT(result.frame.pts_ns, last) << n;
    EXPECT_NEAR(static_cast<double>(result.frame.pts_ns), n * 40e6, 1e6) << n;  // 25 fps, across the loop
    last = result.frame.pts_ns;
  }
}

// The audio stream is found and described for later work (not decoded here).
TEST(FileSourceTimes, AClipsAudioStreamIsFoundWithItsTimeBase) {
  ASSERT_TRUE(have_ffmpeg()) << "the ffmpeg CLI is missing (make test installs it)";
  ScratchDir dir;
  const fs::path clip = dir / "sound.mkv";
  ASSERT_TRUE(run("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc2=size=64x48:rate=25 -f lavfi "
                  "-i sine=frequency=440:sample_rate=48000 -t 1 -c:v ffv1 -c:a flac '" + clip.string() + "'"));
  FileSource source(clip.string(), SourceOptions{});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.video_stream, 0);
  EXPECT_EQ(info.audio.index, 1);
  EXPECT_EQ(info.audio.sample_rate, 48000);
  EXPECT_EQ(info.audio.channels, 1);
  EXPECT_EQ(info.audio.codec, "flac");
  EXPECT_GT(info.audio.time_base.den, 0);
  FileSource silent((fs::path(CUBISM_RECORDINGS_DIR) / "testsrc-320x240.mp4").string(), SourceOptions{});
  ASSERT_EQ(silent.open(), "");
  EXPECT_EQ(silent.describe().audio.index, -1);
}

}  // namespace
}  // namespace cubism::capture
