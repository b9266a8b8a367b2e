// Tests for the input recorder and its playback: frames recorded from a synthetic
// source (or noise, at odd sizes too) come back through FileSource bit exact, with
// their exact indices (gaps kept, at 25, 29.97, 50 and 60 fps) and capture times at the
// nominal rate, from the file's own tags; a partial file plays while recording; abort
// leaves nothing under the final name and a partial in the way is never replaced; a
// write error stops the recording with one message and leaves what was written
// playable; malformed tags are named and not used; an older recording with its
// `.frames` sidecar still replays with the sidecar's times; the encoder keeps up at
// 320x240.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "capture/file_source.hpp"
#include "capture/frame.hpp"
#include "capture/frame_source.hpp"
#include "capture/frame_times.hpp"
#include "capture/input_recorder.hpp"
#include "test_support.hpp"

namespace cubism::capture {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

std::vector<Frame> drain(FrameSource& source, std::size_t at_most) {
  std::vector<Frame> frames;
  while (frames.size() < at_most) {
    NextResult r = source.next(milliseconds(1000));
    if (r.status != NextStatus::frame) break;
    frames.push_back(std::move(r.frame));
  }
  return frames;
}

// Frames from a synth: URI; with `skip_every` > 1, every skip_every-th frame is left
// out, as the live queue drops frames before they enter the cube.
std::vector<Frame> synthetic_frames(const std::string& uri, std::size_t count, int skip_every = 0) {
  std::string error;
  std::unique_ptr<FrameSource> source = make_source(uri, {}, error);
  EXPECT_NE(source, nullptr) << error;
  EXPECT_EQ(source->open(), "");
  std::vector<Frame> frames;
  while (frames.size() < count) {
    NextResult r = source->next(milliseconds(1000));
    EXPECT_EQ(r.status, NextStatus::frame);
    if (r.status != NextStatus::frame) break;
    if (skip_every > 0 && r.frame.index % skip_every == skip_every - 1) continue;
    frames.push_back(std::move(r.frame));
  }
  return frames;
}

// Noise over every channel: any loss of chroma or rounding shows.
Frame noise_frame(std::int64_t index, std::int64_t time_ns, int width, int height, unsigned seed) {
  auto pixels = std::make_shared<PixelBuffer>();
  pixels->resize(width, height);
  std::mt19937 random(seed);
  for (std::uint8_t& byte : pixels->rgb) byte = static_cast<std::uint8_t>(random());
  Frame frame;
  frame.index = index;
  frame.capture_time_ns = time_ns;
  frame.width = width;
  frame.height = height;
  frame.pixels = std::move(pixels);
  return frame;
}

// Waits (at most 10 s) until the encoder has written all but `behind` of the queued
// frames, or has failed.
bool wait_for_encoder(const InputRecorder& recorder, std::int64_t behind = 0) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (recorder.stats().written + behind < recorder.stats().queued && !recorder.failed()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(milliseconds(1));
  }
  return true;
}

// Writes every frame without ever letting the queue fill: these tests are about what
// is written, not about keeping up.
void write_all(InputRecorder& recorder, const std::vector<Frame>& frames) {
  for (const Frame& frame : frames) {
    ASSERT_EQ(recorder.write(frame), "");
    ASSERT_TRUE(wait_for_encoder(recorder, 2));
  }
}

void record(const fs::path& file, const std::vector<Frame>& frames, double fps = 25.0) {
  ASSERT_FALSE(frames.empty());
  InputRecorder recorder;
  ASSERT_EQ(recorder.open(file, frames[0].width, frames[0].height, fps), "");
  write_all(recorder, frames);
  ASSERT_EQ(recorder.finish(), "");
  EXPECT_EQ(recorder.stats().dropped, 0);
  EXPECT_EQ(recorder.stats().written, static_cast<std::int64_t>(frames.size()));
}

std::size_t differing_bytes(const Frame& a, const Frame& b) {
  if (a.pixels->rgb.size() != b.pixels->rgb.size()) return static_cast<std::size_t>(-1);
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.pixels->rgb.size(); ++i) n += a.pixels->rgb[i] != b.pixels->rgb[i];
  return n;
}

// A recording's capture times on replay: the first frame's, plus (index - first) / fps at
// the rate exactly (num / den frames a second), rounded to the nearest nanosecond.
std::int64_t nominal_time(const Frame& first, std::int64_t index, std::int64_t num, std::int64_t den) {
  const __int128 elapsed = static_cast<__int128>(index - first.index) * 1'000'000'000 * den;
  return first.capture_time_ns + static_cast<std::int64_t>((2 * elapsed + num) / (2 * num));
}

// Played back from the file's tags: the same pixels and indices, nominal capture times.
void expect_same_frames(const std::vector<Frame>& recorded, const std::vector<Frame>& played, std::int64_t num = 25,
                        std::int64_t den = 1) {
  ASSERT_EQ(played.size(), recorded.size());
  for (std::size_t k = 0; k < recorded.size(); ++k) {
    EXPECT_EQ(played[k].index, recorded[k].index) << "frame " << k;
    EXPECT_EQ(played[k].capture_time_ns, nominal_time(recorded[0], recorded[k].index, num, den)) << "frame " << k;
    ASSERT_EQ(played[k].width, recorded[k].width);
    ASSERT_EQ(played[k].height, recorded[k].height);
    EXPECT_EQ(differing_bytes(played[k], recorded[k]), 0u) << "frame " << k;
  }
}

std::vector<std::string> read_lines(const fs::path& path) {
  std::ifstream file(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(file, line);) lines.push_back(line);
  return lines;
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << text;
}

bool run(const std::string& command) { return std::system(command.c_str()) == 0; }

fs::path partial_of(const fs::path& file) {
  fs::path partial = file;
  partial += ".partial.mkv";
  return partial;
}

std::size_t entries_in(const fs::path& folder) {
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(folder)) ++entries;
  return entries;
}

TEST(RecordInput, ReplaysBallFramesBitExactWithTheirIndicesAndNominalTimesFromTheFileAlone) {
  test::TempFolder dir("record-ball");
  const fs::path file = dir.path() / "take.mkv";
  // Every 5th frame left out: the recorded indices have gaps, as after live drops.
  const std::vector<Frame> frames = synthetic_frames("synth:ball?size=320x240", 40, 5);
  ASSERT_EQ(frames.size(), 40u);
  record(file, frames);
  ASSERT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(frame_times_path(file))) << "no sidecar: the times are in the file";
  EXPECT_EQ(entries_in(dir.path()), 1u);

  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.times, FrameTimes::recorded);
  EXPECT_EQ(info.times_file, file.string());
  EXPECT_EQ(info.warning, "");
  EXPECT_EQ(info.width, 320);
  EXPECT_EQ(info.height, 240);
  EXPECT_DOUBLE_EQ(info.fps, 25.0);
  EXPECT_EQ(info.frame_count, 40) << "the frames in the file, not the span of their indices";
  expect_same_frames(frames, drain(source, 100));
  EXPECT_EQ(source.next(milliseconds(0)).status, NextStatus::end);
}

TEST(RecordInput, NoiseIsBitExact) {
  test::TempFolder dir("record-noise");
  const fs::path file = dir.path() / "noise.mkv";
  std::vector<Frame> frames;
  // Even, but no multiple of 4 or 16: no alignment to hide behind.
  for (int k = 0; k < 6; ++k) frames.push_back(noise_frame(100 + 3 * k, 5'000'000'000 + k * 33'366'667, 330, 250, k));
  record(file, frames, 29.97);

  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  EXPECT_EQ(source.describe().times, FrameTimes::recorded);
  expect_same_frames(frames, drain(source, 100), 2997, 100);
}

// Before, OpenCV's FFmpeg path cropped an odd last column or row: odd sizes were refused.
TEST(RecordInput, OddSizesAreRecordedBitExact) {
  test::TempFolder dir("record-odd");
  // Below 32 a side FFV1 version 1, from 32 version 3 in slices: both sides of it.
  const std::vector<std::pair<int, int>> sizes = {{1, 1}, {2, 2}, {3, 5}, {33, 1}, {31, 300}, {33, 33}, {161, 121}, {333, 37}};
  for (const auto& [width, height] : sizes) {
    const fs::path file = dir.path() / ("odd-" + std::to_string(width) + "x" + std::to_string(height) + ".mkv");
    std::vector<Frame> frames;
    for (int k = 0; k < 3; ++k) frames.push_back(noise_frame(k, 1000 + k * 40'000'000, width, height, 7 * k + 1));
    record(file, frames);
    FileSource source(file.string(), {});
    ASSERT_EQ(source.open(), "") << width << "x" << height;
    EXPECT_EQ(source.describe().width, width);
    EXPECT_EQ(source.describe().height, height);
    expect_same_frames(frames, drain(source, 10));
  }
}

// Matroska keeps milliseconds; the indices must come back exactly, at each common rate,
// with gaps of every length and hours into a recording, from a first index far from 0.
TEST(RecordInput, IndicesComeBackExactWithGapsAtEachRate) {
  test::TempFolder dir("record-rates");
  struct Rate {
    double fps;
    std::int64_t num, den;  // as the recording stores it (av_d2q)
  };
  const std::vector<Rate> rates = {{25.0, 25, 1}, {29.97, 2997, 100}, {30000.0 / 1001.0, 30000, 1001},
                                   {50.0, 50, 1}, {60.0, 60, 1}};
  for (const Rate& rate : rates) {
    const fs::path file = dir.path() / ("rate-" + std::to_string(rate.num) + ".mkv");
    std::vector<Frame> frames;
    std::int64_t index = 1'234'567'890;
    std::mt19937 random(static_cast<unsigned>(rate.num));
    for (std::int64_t k = 0; k < 60; ++k) {
      // Gaps of 0..7 frames, a jump of about two hours after frame 30.
      frames.push_back(noise_frame(index, 86'400'000'000'000 + k * 41'000'000 + (k % 3) * 999'999, 16, 8,
                                   static_cast<unsigned>(k)));
      index += 1 + static_cast<std::int64_t>(random() % 8) + (k == 30 ? std::llround(7200 * rate.fps) : 0);
    }
    record(file, frames, rate.fps);
    FileSource source(file.string(), {});
    ASSERT_EQ(source.open(), "");
    EXPECT_DOUBLE_EQ(source.describe().fps, static_cast<double>(rate.num) / static_cast<double>(rate.den));
    SCOPED_TRACE("at " + std::to_string(rate.fps) + " fps");
    expect_same_frames(frames, drain(source, 100), rate.num, rate.den);
  }
}

TEST(RecordInput, WhileRecordingOnlyThePartialFileExistsAndItPlays) {
  test::TempFolder dir("record-partial");
  const fs::path file = dir.path() / "take.mkv";
  const std::vector<Frame> frames = synthetic_frames("synth:pan?size=160x120", 10, 4);
  InputRecorder recorder;
  ASSERT_EQ(recorder.open(file, 160, 120, 25.0), "");
  write_all(recorder, frames);
  ASSERT_TRUE(wait_for_encoder(recorder));
  ASSERT_EQ(recorder.stats().written, 10);
  EXPECT_FALSE(fs::exists(file));
  const fs::path partial = partial_of(file);
  EXPECT_TRUE(fs::exists(partial));
  EXPECT_EQ(entries_in(dir.path()), 1u);
  // Every frame encoded is in the file already: what a crash leaves replays exactly.
  {
    FileSource source(partial.string(), {});
    ASSERT_EQ(source.open(), "");
    EXPECT_EQ(source.describe().times, FrameTimes::recorded);
    EXPECT_EQ(source.describe().frame_count, -1) << "no index yet: unknown";
    expect_same_frames(frames, drain(source, 100));
  }
  ASSERT_EQ(recorder.finish(), "");
  EXPECT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(partial));
}

TEST(RecordInput, AbortLeavesNothingUnderTheFinalName) {
  test::TempFolder dir("record-abort");
  const fs::path file = dir.path() / "take.mkv";
  const std::vector<Frame> frames = synthetic_frames("synth:ball?size=160x120", 12);
  {
    InputRecorder recorder;
    ASSERT_EQ(recorder.open(file, 160, 120, 25.0), "");
    write_all(recorder, frames);
    recorder.abort();
    EXPECT_FALSE(recorder.is_open());
  }
  EXPECT_TRUE(fs::is_empty(dir.path())) << "abort left files in " << dir.path();

  // A recorder destroyed mid-recording is an abort too.
  {
    InputRecorder recorder;
    ASSERT_EQ(recorder.open(file, 160, 120, 25.0), "");
    write_all(recorder, frames);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(RecordInput, AbortKeepsAnEarlierRecordingUnderTheName) {
  test::TempFolder dir("record-abort-keeps");
  const fs::path file = dir.path() / "take.mkv";
  const std::vector<Frame> first = synthetic_frames("synth:ball?size=160x120", 5);
  record(file, first);
  const auto size = fs::file_size(file);

  InputRecorder recorder;
  ASSERT_EQ(recorder.open(file, 160, 120, 25.0), "");
  write_all(recorder, synthetic_frames("synth:pan?size=160x120", 8));
  recorder.abort();
  EXPECT_EQ(fs::file_size(file), size);
  EXPECT_EQ(entries_in(dir.path()), 1u);
  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  expect_same_frames(first, drain(source, 100));
}

// FILE.mkv.partial.mkv already there is another recording's, or what a crash left (a
// recording that plays): open() refuses it and leaves it as it is.
TEST(RecordInput, APartialAlreadyThereIsRefusedAndLeftAsItIs) {
  test::TempFolder dir("record-partial-there");
  const fs::path file = dir.path() / "take.mkv";
  write_text(partial_of(file), "what a crash left");
  InputRecorder recorder;
  const std::string error = recorder.open(file, 32, 16, 25.0);
  EXPECT_NE(error.find(partial_of(file).string()), std::string::npos) << error;
  EXPECT_NE(error.find("in the way"), std::string::npos) << error;
  EXPECT_FALSE(recorder.is_open());
  EXPECT_EQ(read_lines(partial_of(file)), std::vector<std::string>{"what a crash left"});
  EXPECT_EQ(entries_in(dir.path()), 1u);

  // Nor is a folder under the final name replaced.
  fs::remove(partial_of(file));
  fs::create_directory(file);
  const std::string folder = recorder.open(file, 32, 16, 25.0);
  EXPECT_NE(folder.find("not a regular file"), std::string::npos) << folder;
  EXPECT_TRUE(fs::is_directory(file));
  EXPECT_EQ(entries_in(dir.path()), 1u);
}

// A symlink records into its target, and stays a link.
TEST(RecordInput, ASymlinkRecordsIntoItsTarget) {
  test::TempFolder dir("record-symlink");
  fs::create_directory(dir.path() / "takes");
  const fs::path target = dir.path() / "takes" / "real.mkv";
  const fs::path link = dir.path() / "take.mkv";
  fs::create_symlink(target, link);
  std::vector<Frame> frames;
  for (int k = 0; k < 3; ++k) frames.push_back(noise_frame(k, k, 32, 16, k));
  record(link, frames);
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_TRUE(fs::is_regular_file(target));
  FileSource source(link.string(), {});
  ASSERT_EQ(source.open(), "");
  expect_same_frames(frames, drain(source, 10));
}

TEST(RecordInput, RejectsOtherNamesOtherFrameSizesAndIndicesThatDoNotIncrease) {
  test::TempFolder dir("record-reject");
  InputRecorder recorder;
  const std::string mp4 = recorder.open(dir.path() / "take.mp4", 160, 120, 25.0);
  EXPECT_NE(mp4.find("take.mp4"), std::string::npos) << mp4;
  EXPECT_NE(mp4.find(".mkv"), std::string::npos) << mp4;
  EXPECT_NE(recorder.write(noise_frame(0, 0, 160, 120, 1)), "");  // not open
  const std::string empty = recorder.open(dir.path() / "take.mkv", 0, 120, 25.0);
  EXPECT_NE(empty.find("0x120"), std::string::npos) << empty;
  const std::string rate = recorder.open(dir.path() / "take.mkv", 160, 120, std::nan(""));
  EXPECT_NE(rate.find("frame rate"), std::string::npos) << rate;
  const std::string slow = recorder.open(dir.path() / "take.mkv", 160, 120, 1e-9);
  EXPECT_NE(slow.find("frame rate"), std::string::npos) << slow;
  EXPECT_FALSE(recorder.is_open());
  EXPECT_TRUE(fs::is_empty(dir.path()));

  ASSERT_EQ(recorder.open(dir.path() / "take.mkv", 160, 120, 25.0), "");
  const std::string wrong = recorder.write(noise_frame(7, 0, 320, 240, 1));
  EXPECT_NE(wrong.find("320x240"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("160x120"), std::string::npos) << wrong;
  EXPECT_EQ(recorder.write(noise_frame(8, 0, 160, 120, 1)), "");
  const std::string back = recorder.write(noise_frame(8, 0, 160, 120, 2));
  EXPECT_NE(back.find("index 8 does not follow 8"), std::string::npos) << back;
  EXPECT_EQ(recorder.finish(), "");
  EXPECT_EQ(recorder.stats().written, 1);
}

TEST(RecordInput, AFullQueueDropsAndWarnsOnce) {
  test::TempFolder dir("record-drop");
  const fs::path file = dir.path() / "take.mkv";
  InputRecorder recorder(2);
  ASSERT_EQ(recorder.open(file, 640, 480, 25.0), "");
  // Handed over far faster than FFV1 encodes 640x480: the queue of 2 must overflow.
  const Frame frame = noise_frame(0, 0, 640, 480, 3);
  for (int k = 0; k < 40; ++k) {
    Frame copy = frame;
    copy.index = k;
    ASSERT_EQ(recorder.write(copy), "");
  }
  const std::string warning = recorder.take_warning();
  EXPECT_NE(warning.find("take.mkv"), std::string::npos) << warning;
  EXPECT_NE(warning.find("missing"), std::string::npos) << warning;
  EXPECT_EQ(recorder.take_warning(), "");
  ASSERT_EQ(recorder.finish(), "");
  const RecorderStats stats = recorder.stats();
  EXPECT_GT(stats.dropped, 0);
  EXPECT_EQ(stats.queued + stats.dropped, 40);
  EXPECT_EQ(stats.written, stats.queued);
  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  EXPECT_EQ(static_cast<std::int64_t>(drain(source, 100).size()), stats.written);
}

// Whether the encoder keeps up at a rate is a speed, measured in
// bench/stages_bench.cpp (BM_RecordInputFrame), not here: a loaded machine
// may fall behind for a moment. Here the queue holds the whole take, and
// every frame of a paced source comes back exact.
TEST(RecordInput, APacedTakeAt320x240Of100FramesComesBackExact) {
  test::TempFolder dir("record-keeps-up");
  const fs::path file = dir.path() / "take.mkv";
  // A paced source at 50 fps: twice the default live rate, 2 s in all.
  std::string error;
  std::unique_ptr<FrameSource> source =
      make_source("synth:ball?size=320x240&fps=50&frames=100", SourceOptions{.paced = true, .loop = false, .camera = {}}, error);
  ASSERT_NE(source, nullptr) << error;
  ASSERT_EQ(source->open(), "");
  InputRecorder recorder(100);
  ASSERT_EQ(recorder.open(file, 320, 240, 50.0), "");
  std::vector<Frame> frames;
  for (;;) {
    NextResult r = source->next(milliseconds(1000));
    if (r.status != NextStatus::frame) break;
    ASSERT_EQ(recorder.write(r.frame), "");
    frames.push_back(std::move(r.frame));
  }
  ASSERT_EQ(frames.size(), 100u);
  EXPECT_EQ(recorder.take_warning(), "");
  ASSERT_EQ(recorder.finish(), "");
  EXPECT_EQ(recorder.stats().dropped, 0);
  EXPECT_EQ(recorder.stats().written, 100);

  FileSource playback(file.string(), {});
  ASSERT_EQ(playback.open(), "");
  expect_same_frames(frames, drain(playback, 200), 50, 1);
}

// Files may be no larger than `bytes` while one of these lives (RLIMIT_FSIZE): writes past
// it fail with EFBIG ("File too large"), as a full disk's fail with ENOSPC, for any user.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &saved_);
    ::signal(SIGXFSZ, SIG_IGN);  // the write fails instead of the process being killed
    rlimit limit = saved_;
    limit.rlim_cur = bytes;
    ok_ = ::setrlimit(RLIMIT_FSIZE, &limit) == 0;
  }
  ~FileSizeLimit() { ::setrlimit(RLIMIT_FSIZE, &saved_); }
  bool ok() const { return ok_; }

 private:
  rlimit saved_{};
  bool ok_ = false;
};

// Each message the recording gives, as the engine takes them: write() until it returns
// an error (then no more frames), and finish().
struct RecordingMessages {
  std::vector<std::string> said;
  std::int64_t written = 0;
};

RecordingMessages record_until_it_fails(const fs::path& file, const std::vector<Frame>& frames, bool wait_each) {
  RecordingMessages messages;
  InputRecorder recorder(frames.size());
  EXPECT_EQ(recorder.open(file, frames[0].width, frames[0].height, 25.0), "");
  for (const Frame& frame : frames) {
    if (std::string error = recorder.write(frame); !error.empty()) {
      messages.said.push_back(error);
      break;
    }
    if (wait_each) {
      EXPECT_TRUE(wait_for_encoder(recorder));
    }
  }
  if (std::string error = recorder.finish(); !error.empty()) messages.said.push_back(error);
  EXPECT_TRUE(recorder.failed());
  messages.written = recorder.stats().written;
  return messages;
}

// The file fills up (as a disk does) after some frames: the recording stops with one line
// naming the file, the reason and where what was written is left; that partial file plays
// the frames written before, bit exact with their indices; the final name never appears.
// Whether the write error comes with a write() (frames one at a time) or while finish()
// drains the queue (all at once), it is said once.
TEST(RecordInput, AWriteErrorStopsTheRecordingWithOneMessageAndWhatWasWrittenPlays) {
  test::TempFolder dir("record-write-error");
  std::vector<Frame> frames;
  for (int k = 0; k < 30; ++k) frames.push_back(noise_frame(2 * k, std::int64_t{k} * 80'000'000, 64, 48, k));  // ~12 KB each
  for (const bool wait_each : {true, false}) {
    SCOPED_TRACE(wait_each ? "one frame at a time" : "all at once");
    const fs::path file = dir.path() / (wait_each ? "slow.mkv" : "fast.mkv");
    RecordingMessages messages;
    {
      FileSizeLimit limit(120 * 1024);
      ASSERT_TRUE(limit.ok());
      messages = record_until_it_fails(file, frames, wait_each);
    }
    ASSERT_EQ(messages.said.size(), 1u) << "said once";
    const std::string& line = messages.said[0];
    EXPECT_NE(line.find("input recording " + file.string()), std::string::npos) << line;
    EXPECT_NE(line.find("File too large"), std::string::npos) << line;
    EXPECT_NE(line.find("left in " + partial_of(file).string()), std::string::npos) << line;
    EXPECT_EQ(line.find('\n'), std::string::npos) << line;
    EXPECT_FALSE(fs::exists(file));
    ASSERT_TRUE(fs::exists(partial_of(file)));
    EXPECT_GT(messages.written, 0);
    EXPECT_LT(messages.written, 30);

    FileSource source(partial_of(file).string(), {});
    ASSERT_EQ(source.open(), "");
    EXPECT_EQ(source.describe().times, FrameTimes::recorded);
    const std::vector<Frame> played = drain(source, 100);
    EXPECT_GT(played.size(), 0u);
    EXPECT_LE(static_cast<std::int64_t>(played.size()), messages.written);
    for (std::size_t k = 0; k < played.size() && k < frames.size(); ++k) {
      EXPECT_EQ(played[k].index, frames[k].index);
      EXPECT_EQ(differing_bytes(played[k], frames[k]), 0u) << "frame " << k;
    }
  }
}

// An older recording (before the times went into the file): FFV1 BGRA in Matroska, timed
// 0, 1, 2 ... at its rate, no tags, with FILE.frames beside it. Made here as OpenCV's
// writer made them (the FFmpeg command line); `frames` are its frames and sidecar lines.
fs::path older_take(const test::TempFolder& dir, std::vector<Frame>& frames) {
  const fs::path file = dir.path() / "older.mkv";
  const fs::path raw = dir.path() / "older.rgb";
  {
    std::ofstream out(raw, std::ios::binary);
    for (int k = 0; k < 5; ++k) {
      frames.push_back(noise_frame(10 + 2 * k, 7'000'000'000 + k * 41'000'017, 48, 32, k));
      out.write(reinterpret_cast<const char*>(frames.back().pixels->rgb.data()),
                static_cast<std::streamsize>(frames.back().pixels->rgb.size()));
    }
  }
  EXPECT_TRUE(run("ffmpeg -nostdin -loglevel error -y -f rawvideo -pix_fmt rgb24 -s 48x32 -r 25 -i '" + raw.string() +
                  "' -c:v ffv1 -pix_fmt bgra '" + file.string() + "'"));
  fs::remove(raw);
  std::string lines = std::string(kFrameTimesHeader) + "\n";
  for (const Frame& frame : frames) append_frame_time(lines, {frame.index, frame.capture_time_ns});
  write_text(frame_times_path(file), lines);
  return file;
}

// The sidecar's times exactly, as they were recorded.
void expect_sidecar_frames(const std::vector<Frame>& recorded, const std::vector<Frame>& played) {
  ASSERT_EQ(played.size(), recorded.size());
  for (std::size_t k = 0; k < recorded.size(); ++k) {
    EXPECT_EQ(played[k].index, recorded[k].index) << "frame " << k;
    EXPECT_EQ(played[k].capture_time_ns, recorded[k].capture_time_ns) << "frame " << k;
    EXPECT_EQ(differing_bytes(played[k], recorded[k]), 0u) << "frame " << k;
  }
}

TEST(RecordInput, AnOlderRecordingWithASidecarStillReplaysWithItsTimes) {
  test::TempFolder dir("record-older");
  std::vector<Frame> frames;
  const fs::path file = older_take(dir, frames);
  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.times, FrameTimes::recorded);
  EXPECT_EQ(info.times_file, frame_times_path(file).string());
  EXPECT_EQ(info.warning, "");
  EXPECT_EQ(info.frame_count, 5);
  expect_sidecar_frames(frames, drain(source, 100));
}

// A sidecar beside a new recording is read in preference to its tags (it was put there).
TEST(RecordInput, ASidecarBesideARecordingWithTagsIsRead) {
  test::TempFolder dir("record-both");
  const fs::path file = dir.path() / "take.mkv";
  std::vector<Frame> frames;
  for (int k = 0; k < 3; ++k) frames.push_back(noise_frame(3 * k, 1000 + k, 32, 16, k));  // gaps: a span of 7
  record(file, frames);
  std::string lines = std::string(kFrameTimesHeader) + "\n";
  for (Frame& frame : frames) {
    frame.index += 100;
    frame.capture_time_ns += 5;
    append_frame_time(lines, {frame.index, frame.capture_time_ns});
  }
  write_text(frame_times_path(file), lines);
  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  EXPECT_EQ(source.describe().times_file, frame_times_path(file).string());
  EXPECT_EQ(source.describe().frame_count, 3) << "the frames in the file, not their span";
  EXPECT_EQ(source.describe().warning, "");
  expect_sidecar_frames(frames, drain(source, 10));
}

void expect_clock_times(FileSource& source, std::size_t count) {
  const std::vector<Frame> played = drain(source, 100);
  ASSERT_EQ(played.size(), count);
  for (std::size_t k = 0; k < played.size(); ++k) EXPECT_EQ(played[k].index, static_cast<std::int64_t>(k));
}

TEST(RecordInput, MalformedSidecarIsReportedWithItsLineAndNotUsed) {
  test::TempFolder dir("record-malformed");
  std::vector<Frame> frames;
  const fs::path file = older_take(dir, frames);
  const fs::path sidecar = frame_times_path(file);
  std::vector<std::string> lines = read_lines(sidecar);
  ASSERT_EQ(lines.size(), 6u);
  lines[3] = "12 soon";
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  write_text(sidecar, text);

  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.times, FrameTimes::clock);
  EXPECT_EQ(info.times_file, "");
  EXPECT_NE(info.warning.find(sidecar.string() + " line 4:"), std::string::npos) << info.warning;
  EXPECT_NE(info.warning.find("\"12 soon\""), std::string::npos) << info.warning;
  EXPECT_NE(info.warning.find("clock"), std::string::npos) << info.warning;
  EXPECT_EQ(info.warning.find('\n'), std::string::npos) << "one line";
  expect_clock_times(source, frames.size());
}

// Tags rewritten by hand (FFmpeg's command line copies the stream and sets one): a bad
// one is named, with its value cut short, and the times come from the clock.
TEST(RecordInput, MalformedTagsAreNamedAndNotUsed) {
  test::TempFolder dir("record-bad-tags");
  const fs::path file = dir.path() / "take.mkv";
  std::vector<Frame> frames;
  for (int k = 0; k < 4; ++k) frames.push_back(noise_frame(5 + k, 1000 + k, 32, 16, k));
  record(file, frames);
  struct Case {
    std::string tag, value, expect;
  };
  const std::string long_value(300, '7');
  const std::vector<Case> cases = {
      {"CUBISM_FPS", "fast", "its CUBISM_FPS tag is \"fast\", expected NUM/DEN"},
      {"CUBISM_FPS", "0/1", "its CUBISM_FPS tag is \"0/1\""},
      {"CUBISM_FPS", "1000001/1000", "its CUBISM_FPS tag is \"1000001/1000\""},
      {"CUBISM_FIRST_INDEX", "1e3", "its CUBISM_FIRST_INDEX tag is \"1e3\", expected an integer"},
      {"CUBISM_FIRST_INDEX", long_value, "its CUBISM_FIRST_INDEX tag is \"" + long_value.substr(0, 40) + "...\""},
      {"CUBISM_FIRST_CAPTURE_NS", "9223372036854775807", "its CUBISM_FIRST_CAPTURE_NS tag is"},
  };
  for (std::size_t n = 0; n < cases.size(); ++n) {
    const Case& c = cases[n];
    const fs::path bad = dir.path() / ("bad-" + std::to_string(n) + ".mkv");
    ASSERT_TRUE(run("ffmpeg -nostdin -loglevel error -y -i '" + file.string() + "' -c copy -metadata " + c.tag + "=" +
                    c.value + " '" + bad.string() + "'"));
    FileSource source(bad.string(), {});
    ASSERT_EQ(source.open(), "");
    const SourceInfo info = source.describe();
    EXPECT_EQ(info.times, FrameTimes::clock) << c.tag << "=" << c.value;
    EXPECT_NE(info.warning.find("input \"" + bad.string() + "\" is an input recording, but " + c.expect),
              std::string::npos)
        << info.warning;
    EXPECT_NE(info.warning.find("clock"), std::string::npos) << info.warning;
    EXPECT_LT(info.warning.size(), 400u) << info.warning;
    expect_clock_times(source, frames.size());
  }
}

TEST(RecordInput, SidecarReaderNamesEachKindOfFault) {
  test::TempFolder dir("record-reader");
  const fs::path path = dir.path() / "x.mkv.frames";
  const std::string header = std::string(kFrameTimesHeader) + "\n";
  struct Case {
    std::string text;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {"", "line 1: expected the header"},
      {"cubism-frames 2\n0 1\n", "line 1: expected the header"},
      {header + "0 1\n1 2 3\n", "line 3: expected \"INDEX TIMESTAMP_NS\""},
      {header + "0 1\n\n", "line 3: expected \"INDEX TIMESTAMP_NS\""},
      {header + "0 1\n0 2\n", "line 3: index 0 does not follow 0"},
      {header + "0 5\n1 4\n", "line 3: timestamp 4 is earlier"},
      {header + "0 1\n1 2", "line 3: cut short"},
      {header + "0 1\n+1 2\n", "line 3: expected"},
      {header + "0 1\n1\x1b[2J 2\n", "line 3: expected \"INDEX TIMESTAMP_NS\" (two integers), got \"1\\x1B[2J 2\""},
  };
  for (const Case& c : cases) {
    write_text(path, c.text);
    const FrameTimesReading reading = read_frame_times(path);
    EXPECT_NE(reading.error.find(path.string() + " " + c.expect), std::string::npos)
        << "for " << c.text << " got: " << reading.error;
    EXPECT_TRUE(reading.frames.empty());
  }
  write_text(path, header + "-3 -100\n0 0\n4 9223372036854775807\n");
  const FrameTimesReading good = read_frame_times(path);
  EXPECT_EQ(good.error, "");
  ASSERT_EQ(good.frames.size(), 3u);
  EXPECT_EQ(good.frames[2].time_ns, INT64_MAX);
}

TEST(RecordInput, ShortSidecarContinuesAtTheVideoRate) {
  test::TempFolder dir("record-short");
  std::vector<Frame> frames;
  const fs::path file = older_take(dir, frames);
  const fs::path sidecar = frame_times_path(file);
  std::vector<std::string> lines = read_lines(sidecar);
  std::string text;
  for (std::size_t k = 0; k < 4; ++k) text += lines[k] + "\n";  // header and frames 0..2
  write_text(sidecar, text);

  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.times, FrameTimes::recorded);
  EXPECT_NE(info.warning.find("lists 3 frames, the video has 5"), std::string::npos) << info.warning;
  const std::vector<Frame> played = drain(source, 100);
  ASSERT_EQ(played.size(), 5u);
  EXPECT_EQ(played[2].index, frames[2].index);
  EXPECT_EQ(played[3].index, frames[2].index + 1);
  EXPECT_EQ(played[4].capture_time_ns, frames[2].capture_time_ns + 2 * 40'000'000);
  EXPECT_EQ(differing_bytes(played[4], frames[4]), 0u);
}

TEST(RecordInput, LoopingPlaybackKeepsIndicesAndTimesIncreasing) {
  test::TempFolder dir("record-loop");
  // A recording (times from its tags): frames 10, 12, ... 18 at 25 fps from 7 s.
  const fs::path file = dir.path() / "take.mkv";
  std::vector<Frame> frames;
  for (int k = 0; k < 5; ++k) frames.push_back(noise_frame(10 + 2 * k, 7'000'000'000 + k * 80'000'000, 48, 32, k));
  record(file, frames);
  {
    FileSource source(file.string(), SourceOptions{.paced = false, .loop = true, .camera = {}});
    ASSERT_EQ(source.open(), "");
    const std::vector<Frame> played = drain(source, 12);
    ASSERT_EQ(played.size(), 12u);
    // The second pass follows one frame after the first, its gaps kept.
    EXPECT_EQ(played[4].index, 18);
    EXPECT_EQ(played[5].index, 19);
    EXPECT_EQ(played[6].index, 21);
    EXPECT_EQ(played[5].capture_time_ns, played[4].capture_time_ns + 40'000'000);
    EXPECT_EQ(played[11].index, 19 + 9 + 2);
    EXPECT_EQ(played[11].capture_time_ns, frames[0].capture_time_ns + (30 - 10) * 40'000'000);
    EXPECT_EQ(differing_bytes(played[11], frames[1]), 0u);
  }
  // An older one (times from its sidecar): frames 10, 12, ... 18, the same.
  test::TempFolder older_dir("record-loop-older");
  std::vector<Frame> older;
  const fs::path older_file = older_take(older_dir, older);
  FileSource source(older_file.string(), SourceOptions{.paced = false, .loop = true, .camera = {}});
  ASSERT_EQ(source.open(), "");
  const std::vector<Frame> played = drain(source, 12);
  ASSERT_EQ(played.size(), 12u);
  EXPECT_EQ(played[4].index, 18);
  EXPECT_EQ(played[5].index, 19);
  EXPECT_EQ(played[5].capture_time_ns, played[4].capture_time_ns + 40'000'000);
  EXPECT_EQ(played[6].index, 21);
  EXPECT_EQ(played[6].capture_time_ns, played[5].capture_time_ns + older[1].capture_time_ns - older[0].capture_time_ns);
  EXPECT_EQ(differing_bytes(played[11], older[1]), 0u);
}

TEST(RecordInput, AVideoWithoutSidecarOrTagsKeepsClockTimes) {
  test::TempFolder dir("record-plain");
  std::vector<Frame> frames;
  const fs::path file = older_take(dir, frames);
  fs::remove(frame_times_path(file));
  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  EXPECT_EQ(source.describe().times, FrameTimes::clock);
  EXPECT_EQ(source.describe().warning, "");
  expect_clock_times(source, frames.size());
}

}  // namespace
}  // namespace cubism::capture
