// The cube's time base is the source's: a frame the source skipped (or the
// capture queue dropped) is stood in for by the frame before it, pixels and
// analysis without motion, and every later frame keeps its source index; a
// numbering that goes back or jumps more than 5 s of frames starts it again. The
// stand-in's summed-area layer, made from the layers held, equals the layer
// of the same values pushed (brute force against the fast path).
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/style.hpp"
#include "live/summed_area_ring.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

// A synthetic source whose frames carry the indices given (the gaps are frames it skipped).
class SkippingSource final : public capture::FrameSource {
 public:
  explicit SkippingSource(std::vector<std::int64_t> indices)
      : inner_(test::open_source("synth:index?size=64x48", false)), indices_(std::move(indices)) {}
  std::string open() override { return {}; }
  capture::NextResult next(std::chrono::milliseconds timeout) override {
    if (next_ >= indices_.size()) return {capture::NextStatus::end, {}, {}};
    capture::NextResult result = inner_->next(timeout);
    const std::int64_t index = indices_[next_++];
    // The pixels show the index the frame carries.
    auto pixels = std::make_shared<capture::PixelBuffer>();
    pixels->resize(result.frame.width, result.frame.height);
    capture::draw_index_pattern(index, *pixels);
    result.frame.pixels = pixels;
    result.frame.index = index;
    return result;
  }
  void close() override {}
  capture::SourceInfo describe() const override { return inner_->describe(); }

 private:
  std::unique_ptr<capture::FrameSource> inner_;
  std::vector<std::int64_t> indices_;
  std::size_t next_ = 0;
};

// A style that reads everything the analysis gives and remembers what it was given.
class RecordingStyle final : public live::Style {
 public:
  std::string_view name() const override { return "recording"; }
  std::string_view description() const override { return "remembers what it ingested"; }
  void declare(live::ParamSet&) override {}
  live::StyleNeeds needs(const live::ParamSnapshot&) const override {
    live::StyleNeeds needs;
    needs.analysis.flow_forward = needs.analysis.flow_backward = needs.analysis.flow_valid = true;
    needs.analysis.gradient = needs.analysis.importance = needs.analysis.lowpass = true;
    return needs;
  }
  void ingest(const live::VideoCube& cube, std::int64_t n, const live::ParamSnapshot&) override {
    ingested.push_back(n);
    const live::CubeSlot& slot = cube.slot(n);
    stood_in.push_back(slot.stands_in);
    shows.push_back(slot.frame.index);
    float motion = 0.0f;
    for (const glm::vec2& v : slot.analysis.flow_forward) motion = std::max(motion, std::abs(v.x) + std::abs(v.y));
    max_motion.push_back(motion);
  }
  void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}
  std::vector<std::int64_t> ingested, shows;
  std::vector<bool> stood_in;
  std::vector<float> max_motion;
};

struct SkippingRun {
  live::ParamSet params;
  RecordingStyle style;
  std::unique_ptr<live::Engine> engine;
  explicit SkippingRun(std::vector<std::int64_t> indices, int past = 8, int lookahead = 2) {
    live::declare_analysis_params(params);
    live::EngineOptions options;
    options.lookahead = lookahead;
    options.past = past;
    engine = std::make_unique<live::Engine>(std::make_unique<SkippingSource>(std::move(indices)),
                                            std::vector<live::Style*>{&style}, 0, params, options);
    engine->step_until(1 << 20);
  }
};

TEST(TimeBase, AFrameTheSourceSkippedIsStoodInForByTheFrameBeforeAndLaterFramesKeepTheirIndex) {
  SkippingRun run({0, 1, 2, 5, 6, 9});
  const std::vector<std::int64_t> expected{0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  EXPECT_EQ(run.style.ingested, expected);
  // Cube frame n shows source frame n; a stand-in shows the frame before the gap.
  EXPECT_EQ(run.style.shows, (std::vector<std::int64_t>{0, 1, 2, 2, 2, 5, 6, 6, 6, 9}));
  EXPECT_EQ(run.style.stood_in, (std::vector<bool>{false, false, false, true, true, false, false, true, true, false}));
  EXPECT_EQ(run.engine->frames_stood_in(), 4);
  EXPECT_EQ(run.engine->time_base_restarts(), 0);
  EXPECT_EQ(run.engine->last_frame(), 9);
  // No motion into a stand-in.
  for (std::size_t n = 0; n < expected.size(); ++n)
    if (run.style.stood_in[n]) {
      EXPECT_EQ(run.style.max_motion[n], 0.0f) << "frame " << n;
    }
  // Its fields are the frame before's.
  const live::VideoCube& cube = run.engine->cube();
  EXPECT_EQ(cube.slot(7).analysis.variance, cube.slot(6).analysis.variance);
  EXPECT_EQ(cube.slot(7).analysis.orientation, cube.slot(6).analysis.orientation);
  EXPECT_EQ(cube.slot(8).analysis.lowpass, cube.slot(6).analysis.lowpass);
  EXPECT_TRUE(cube.stands_in(8));
  EXPECT_FALSE(cube.stands_in(9));
  // A stand-in's summed-area layer holds the frame before's values again.
  const live::CubeBox frame6{0, cube.slot(6).analysis.width, 0, cube.slot(6).analysis.height, 6, 6};
  live::CubeBox frame8 = frame6;
  frame8.t0 = frame8.t1 = 8;
  EXPECT_EQ(cube.variance_sum(frame8), cube.variance_sum(frame6));
  EXPECT_EQ(cube.colour_sum(frame8), cube.colour_sum(frame6));
  EXPECT_GT(cube.variance_sum(frame6), 0u);
}

TEST(TimeBase, TheFirstFrameTakenIsFrameZero) {
  SkippingRun run({3, 4, 6});
  EXPECT_EQ(run.style.ingested, (std::vector<std::int64_t>{0, 1, 2, 3}));
  EXPECT_EQ(run.style.shows, (std::vector<std::int64_t>{3, 4, 4, 6}));
  EXPECT_EQ(run.engine->frames_stood_in(), 1);
}

TEST(TimeBase, ANumberingThatGoesBackOrJumpsPastTheCubeStartsTheTimeBaseAgain) {
  // At 25 fps, a gap of 5 s (125 frames, more than the cube's 11) is stood in for, one of 126 is not.
  SkippingRun back({0, 1, 2, 0, 1});
  EXPECT_EQ(back.style.ingested, (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(back.engine->time_base_restarts(), 1);
  EXPECT_EQ(back.engine->frames_stood_in(), 0);
  SkippingRun within({0, 126});
  EXPECT_EQ(within.engine->frames_stood_in(), 125);
  EXPECT_EQ(within.engine->time_base_restarts(), 0);
  SkippingRun beyond({0, 127, 128});
  EXPECT_EQ(beyond.style.ingested, (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_EQ(beyond.engine->time_base_restarts(), 1);
  EXPECT_EQ(beyond.engine->frames_stood_in(), 0);
}

// Brute force: a repeated layer equals pushing the same values again, for
// the first layer, later ones, and a ring that wraps (two layers only too).
template <typename Cell>
void expect_repeat_equals_push(int frames) {
  constexpr int kWidth = 7, kHeight = 5, kChannels = 4;
  std::mt19937 random(frames);
  std::uniform_int_distribution<std::uint32_t> value(0, 70000);
  live::BasicSummedAreaRing<Cell> repeated(kWidth, kHeight, kChannels, frames);
  live::BasicSummedAreaRing<Cell> pushed(kWidth, kHeight, kChannels, frames);
  std::vector<std::uint32_t> values(kWidth * kHeight * kChannels);
  for (std::int64_t n = 0; n < 12; ++n) {
    const bool repeat = n % 3 != 0;  // frames 1, 2, 4, 5, ... repeat the one before
    if (!repeat) {
      for (std::uint32_t& v : values) v = value(random);
      repeated.push(n, values);
    } else {
      repeated.repeat(n);
    }
    pushed.push(n, values);
    for (int c = 0; c < kChannels; ++c)
      for (std::int64_t t0 = pushed.oldest(); t0 <= n; ++t0)
        for (std::int64_t t1 = t0; t1 <= n; ++t1)
          ASSERT_EQ(repeated.box_sum(c, 1, 6, 0, 4, t0, t1), pushed.box_sum(c, 1, 6, 0, 4, t0, t1))
              << "frame " << n << " channel " << c << " t " << t0 << ".." << t1 << " ring of " << frames;
  }
}

TEST(TimeBase, ARepeatedSummedAreaLayerEqualsPushingTheSameValues) {
  for (int frames : {1, 2, 3, 8}) {
    expect_repeat_equals_push<std::uint64_t>(frames);
    expect_repeat_equals_push<std::uint32_t>(frames);
  }
}

}  // namespace
}  // namespace cubism
