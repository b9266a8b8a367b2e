// Tests for the input recorder and its playback: frames recorded from a synthetic
// source come back through FileSource bit exact, with their indices and timestamps;
// abort leaves nothing under the final name; a malformed sidecar is reported by line
// and not used; the encoder keeps up at 320x240.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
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

// Frames from a synth: URI; with `keep_every` > 1, every keep_every-th frame is left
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

// Waits (at most 10 s) until the encoder has written all but `behind` of the queued frames.
bool wait_for_encoder(const InputRecorder& recorder, std::int64_t behind = 0) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (recorder.stats().written + behind < recorder.stats().queued) {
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

void expect_same_frames(const std::vector<Frame>& recorded, const std::vector<Frame>& played) {
  ASSERT_EQ(played.size(), recorded.size());
  for (std::size_t k = 0; k < recorded.size(); ++k) {
    EXPECT_EQ(played[k].index, recorded[k].index) << "frame " << k;
    EXPECT_EQ(played[k].capture_time_ns, recorded[k].capture_time_ns) << "frame " << k;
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

TEST(RecordInput, ReplaysBallFramesBitExactWithTheirIndicesAndTimes) {
  test::TempFolder dir("record-ball");
  const fs::path file = dir.path() / "take.mkv";
  // Every 5th frame left out: the recorded indices have gaps, as after live drops.
  const std::vector<Frame> frames = synthetic_frames("synth:ball?size=320x240", 40, 5);
  ASSERT_EQ(frames.size(), 40u);
  record(file, frames);
  ASSERT_TRUE(fs::exists(file));
  ASSERT_TRUE(fs::exists(frame_times_path(file)));

  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  const SourceInfo info = source.describe();
  EXPECT_EQ(info.times, FrameTimes::recorded);
  EXPECT_EQ(info.times_file, frame_times_path(file).string());
  EXPECT_EQ(info.warning, "");
  EXPECT_EQ(info.width, 320);
  EXPECT_EQ(info.height, 240);
  EXPECT_DOUBLE_EQ(info.fps, 25.0);
  EXPECT_EQ(info.frame_count, 40);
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
  expect_same_frames(frames, drain(source, 100));
}

TEST(RecordInput, SidecarHasAHeaderAndOneLinePerFrame) {
  test::TempFolder dir("record-sidecar");
  const fs::path file = dir.path() / "take.mkv";
  std::vector<Frame> frames;
  for (int k = 0; k < 3; ++k) frames.push_back(noise_frame(k * 2, 1000 + k, 32, 16, k));
  record(file, frames);
  const std::vector<std::string> lines = read_lines(frame_times_path(file));
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], kFrameTimesHeader);
  EXPECT_EQ(lines[1], "0 1000");
  EXPECT_EQ(lines[2], "2 1001");
  EXPECT_EQ(lines[3], "4 1002");
}

TEST(RecordInput, WhileRecordingOnlyThePartialFilesExistAndTheyPlay) {
  test::TempFolder dir("record-partial");
  const fs::path file = dir.path() / "take.mkv";
  const std::vector<Frame> frames = synthetic_frames("synth:pan?size=160x120", 10);
  InputRecorder recorder;
  ASSERT_EQ(recorder.open(file, 160, 120, 25.0), "");
  write_all(recorder, frames);
  ASSERT_TRUE(wait_for_encoder(recorder));
  ASSERT_EQ(recorder.stats().written, 10);
  EXPECT_FALSE(fs::exists(file));
  EXPECT_FALSE(fs::exists(frame_times_path(file)));
  fs::path partial = file;
  partial += ".partial.mkv";
  EXPECT_TRUE(fs::exists(partial));
  // The sidecar reaches the disk within half a second of the frames, even with no new frame.
  std::this_thread::sleep_for(milliseconds(800));
  const std::vector<std::string> lines = read_lines(frame_times_path(partial));
  ASSERT_EQ(lines.size(), 11u);
  EXPECT_EQ(lines[10], std::to_string(frames[9].index) + " " + std::to_string(frames[9].capture_time_ns));
  ASSERT_EQ(recorder.finish(), "");
  EXPECT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_FALSE(fs::exists(frame_times_path(partial)));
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
  const std::vector<std::string> sidecar = read_lines(frame_times_path(file));

  InputRecorder recorder;
  ASSERT_EQ(recorder.open(file, 160, 120, 25.0), "");
  write_all(recorder, synthetic_frames("synth:pan?size=160x120", 8));
  recorder.abort();
  EXPECT_EQ(fs::file_size(file), size);
  EXPECT_EQ(read_lines(frame_times_path(file)), sidecar);
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 2u);
}

TEST(RecordInput, RejectsOtherNamesOddSizesAndOtherFrameSizes) {
  test::TempFolder dir("record-reject");
  InputRecorder recorder;
  const std::string mp4 = recorder.open(dir.path() / "take.mp4", 160, 120, 25.0);
  EXPECT_NE(mp4.find("take.mp4"), std::string::npos) << mp4;
  EXPECT_NE(mp4.find(".mkv"), std::string::npos) << mp4;
  EXPECT_NE(recorder.write(noise_frame(0, 0, 160, 120, 1)), "");  // not open

  // FFmpeg through OpenCV keeps only even sizes, writing and reading: an odd one would lose a column.
  const std::string odd = recorder.open(dir.path() / "take.mkv", 161, 120, 25.0);
  EXPECT_NE(odd.find("161x120"), std::string::npos) << odd;
  EXPECT_NE(odd.find("even"), std::string::npos) << odd;
  EXPECT_FALSE(recorder.is_open());
  EXPECT_TRUE(fs::is_empty(dir.path()));

  ASSERT_EQ(recorder.open(dir.path() / "take.mkv", 160, 120, 25.0), "");
  const std::string wrong = recorder.write(noise_frame(7, 0, 320, 240, 1));
  EXPECT_NE(wrong.find("320x240"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("160x120"), std::string::npos) << wrong;
  EXPECT_EQ(recorder.write(noise_frame(8, 0, 160, 120, 1)), "");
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
  EXPECT_EQ(read_lines(frame_times_path(file)).size(), static_cast<std::size_t>(stats.written) + 1);
}

TEST(RecordInput, KeepsUpAt320x240For100Frames) {
  test::TempFolder dir("record-keeps-up");
  const fs::path file = dir.path() / "take.mkv";
  // A paced source at 50 fps: twice the default live rate, 2 s in all.
  std::string error;
  std::unique_ptr<FrameSource> source =
      make_source("synth:ball?size=320x240&fps=50&frames=100", SourceOptions{.paced = true, .loop = false, .camera = {}}, error);
  ASSERT_NE(source, nullptr) << error;
  ASSERT_EQ(source->open(), "");
  InputRecorder recorder;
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
  expect_same_frames(frames, drain(playback, 200));
}

// Records a small take and returns its file; the sidecar has lines 2..6 for frames 0..4.
fs::path small_take(const test::TempFolder& dir, std::vector<Frame>& frames) {
  const fs::path file = dir.path() / "take.mkv";
  for (int k = 0; k < 5; ++k) frames.push_back(noise_frame(10 + k, 7'000'000'000 + k * 40'000'000, 48, 32, k));
  record(file, frames);
  return file;
}

void expect_clock_times(FileSource& source, std::size_t count) {
  const std::vector<Frame> played = drain(source, 100);
  ASSERT_EQ(played.size(), count);
  for (std::size_t k = 0; k < played.size(); ++k) EXPECT_EQ(played[k].index, static_cast<std::int64_t>(k));
}

TEST(RecordInput, MalformedSidecarIsReportedWithItsLineAndNotUsed) {
  test::TempFolder dir("record-malformed");
  std::vector<Frame> frames;
  const fs::path file = small_take(dir, frames);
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
  const fs::path file = small_take(dir, frames);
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
  std::vector<Frame> frames;
  const fs::path file = small_take(dir, frames);
  FileSource source(file.string(), SourceOptions{.paced = false, .loop = true, .camera = {}});
  ASSERT_EQ(source.open(), "");
  const std::vector<Frame> played = drain(source, 12);
  ASSERT_EQ(played.size(), 12u);
  // Frames 10..14 at 7 s + k * 40 ms; the second pass follows one frame after the first.
  EXPECT_EQ(played[4].index, 14);
  EXPECT_EQ(played[5].index, 15);
  EXPECT_EQ(played[5].capture_time_ns, played[4].capture_time_ns + 40'000'000);
  EXPECT_EQ(played[11].index, 21);
  EXPECT_EQ(played[11].capture_time_ns, frames[1].capture_time_ns + 2 * 5 * 40'000'000);
  EXPECT_EQ(differing_bytes(played[11], frames[1]), 0u);
}

TEST(RecordInput, AVideoWithoutSidecarKeepsClockTimes) {
  test::TempFolder dir("record-plain");
  std::vector<Frame> frames;
  const fs::path file = small_take(dir, frames);
  fs::remove(frame_times_path(file));
  FileSource source(file.string(), {});
  ASSERT_EQ(source.open(), "");
  EXPECT_EQ(source.describe().times, FrameTimes::clock);
  EXPECT_EQ(source.describe().warning, "");
  expect_clock_times(source, frames.size());
}

}  // namespace
}  // namespace cubism::capture
