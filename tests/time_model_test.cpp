// The time model end to end, read back from rendered pixels (synth:index
// through the identity mosaic): live latency is exactly the look-ahead, and
// render output frame k shows t = k * f_in / F up to the last input frame.
#include <gtest/gtest.h>

#include "live/stage_times.hpp"

#include <vector>

#include "app/session.hpp"
#include "render/render_target.hpp"
#include "source_time.hpp"
#include "test_support.hpp"

namespace cubism::app {
namespace {

const std::vector<std::string> kIdentity = {
    "mosaic.grid_x=1",       "mosaic.grid_y=1",      "mosaic.scale=1",      "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none"};

struct Shown {
  std::int64_t k;
  double t;            // what the engine sliced
  std::int64_t newest;
  capture::IndexReading reading;  // what the pixels say
};

std::vector<Shown> collect(SessionResult (*run)(const SessionOptions&, const FrameCallback&, const ControlsCallback&),
                           SessionOptions options) {
  std::vector<Shown> shown;
  const SessionResult result = run(options, [&](FrameReport& report) {
    shown.push_back({report.k, report.t, report.newest, test::read_index(report.target->read_back())});
  }, {});
  EXPECT_EQ(result.exit_code, 0) << result.error;
  return shown;
}

class LiveLatency : public ::testing::TestWithParam<int> {};

TEST_P(LiveLatency, EveryPresentedFrameShowsATimeWithinTheLookaheadWindow) {
  const int lookahead = GetParam();
  SessionOptions options;
  options.input = "synth:index?fps=50";
  options.sets = kIdentity;
  options.lookahead = lookahead;
  options.past = 5;
  options.window = false;
  options.frames = 60;
  std::vector<test::ShownFrame> shown;
  const SessionResult result = run_live(options, [&](FrameReport& report) { shown.push_back(test::shown_frame(report)); }, {});
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(shown.size(), 60u);
  test::expect_source_time(shown, lookahead, result.stats);
}

INSTANTIATE_TEST_SUITE_P(LookAheads, LiveLatency, ::testing::Values(0, 3, 10));

TEST(RenderTiming, AtTheInputRateOutputFrameKShowsInputFrameKThroughTheLast) {
  SessionOptions options;
  options.input = "synth:index?frames=30";
  options.sets = kIdentity;
  options.lookahead = 4;
  const std::vector<Shown> shown = collect(run_render, options);
  ASSERT_EQ(shown.size(), 30u);
  for (const Shown& s : shown) {
    ASSERT_TRUE(s.reading.ok);
    EXPECT_EQ(s.reading.rounded, s.k);
    EXPECT_NEAR(s.reading.time, static_cast<double>(s.k), 0.02);
    // Never more ingested than floor(t) + L.
    EXPECT_LE(s.newest, std::min<std::int64_t>(s.k + 4, 29));
    EXPECT_EQ(s.newest, std::min<std::int64_t>(s.k + 4, 29));
  }
  EXPECT_EQ(shown.back().reading.rounded, 29);
}

TEST(RenderTiming, AtTwiceTheRateOddFramesLieBetweenTheirNeighbours) {
  SessionOptions options;
  options.input = "synth:index?frames=12";
  options.sets = kIdentity;
  options.fps = 50.0;
  std::vector<capture::PixelBuffer> images;
  std::vector<capture::IndexReading> readings;
  const SessionResult result = run_render(options, [&](FrameReport& report) {
    images.push_back(report.target->read_back());
    readings.push_back(test::read_index(images.back()));
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(images.size(), 23u);  // t = 0, 0.5, ..., 11
  for (std::size_t k = 0; k < images.size(); ++k) EXPECT_NEAR(readings[k].time, 0.5 * k, 0.02) << k;
  for (std::size_t k = 1; k + 1 < images.size(); k += 2) {
    // Not a repeat: every pixel lies between its neighbours, and some differ from both.
    std::size_t strictly_between = 0;
    for (std::size_t i = 0; i < images[k].rgb.size(); ++i) {
      const int a = images[k - 1].rgb[i], b = images[k + 1].rgb[i], m = images[k].rgb[i];
      ASSERT_GE(m, std::min(a, b) - 1) << "frame " << k << " byte " << i;
      ASSERT_LE(m, std::max(a, b) + 1) << "frame " << k << " byte " << i;
      if (std::abs(m - a) > 8 && std::abs(m - b) > 8) ++strictly_between;
    }
    EXPECT_GT(strictly_between, images[k].rgb.size() / 50) << "frame " << k << " repeats a neighbour";
  }
}

TEST(RenderTiming, EndToEndStatsCountFramesInAndOut) {
  test::TempFolder folder("stats");
  SessionOptions options;
  options.input = "synth:ball?frames=20";
  options.stats_file = (folder.path() / "stats.json").string();
  const SessionResult result = run_render(options);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(result.stats.frames_in, 20);
  EXPECT_EQ(result.stats.frames_out, 20);
  EXPECT_EQ(result.stats.dropped, 0);
  EXPECT_GT(result.stats.render_fps, 0.0);
  // Every stage, analysis parts included (flow, gradient, importance, sat, lowpass).
  ASSERT_EQ(result.stats.stages.size(), static_cast<std::size_t>(live::Stage::count));
  EXPECT_EQ(result.stats.stages[static_cast<std::size_t>(live::Stage::flow)].name, "flow");
  EXPECT_TRUE(std::filesystem::exists(options.stats_file));
}

}  // namespace
}  // namespace cubism::app
