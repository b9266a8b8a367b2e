// Outputs for shows: the recorded output of a live run equals what was
// drawn, a recording cut off as by a crash still plays, and a recorder that
// cannot keep up drops and counts frames instead of waiting.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "render/output_recorder.hpp"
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

}  // namespace
}  // namespace cubism
