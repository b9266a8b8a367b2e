// The timeslice style: the GPU's time field against the CPU's formula, the
// tilted plane column by column on synth:index, one echo is the input, what
// it needs of the cube, golden images.
#include <gtest/gtest.h>

#include <cmath>

#include "capture/synthetic_source.hpp"
#include "live/param_set.hpp"
#include "live/styles/timeslice.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

// Frames 0..count-1 of a synthetic URI.
std::vector<capture::PixelBuffer> synthetic_frames(const std::string& uri, int count) {
  std::string error;
  auto source = capture::make_source(uri, {}, error);
  EXPECT_TRUE(source) << error;
  EXPECT_EQ(source->open(), "");
  std::vector<capture::PixelBuffer> frames;
  for (int i = 0; i < count; ++i) frames.push_back(*source->next(std::chrono::seconds(5)).frame.pixels);
  return frames;
}

app::SessionOptions timeslice_options(const std::string& input, const std::vector<std::string>& sets, int frames) {
  app::SessionOptions o = test::street_options("timeslice", sets, frames);
  o.input = input;
  o.width = o.height = 0;  // the input's size: one output pixel per input pixel
  return o;
}

// What output pixel (x, y) shows when the cube is sampled at time `s`:
// linear between the frames either side, clamped to [oldest, newest].
double expected_channel(const std::vector<capture::PixelBuffer>& frames, int x, int y, int c, double s,
                        std::int64_t oldest, std::int64_t newest) {
  s = std::clamp(s, static_cast<double>(oldest), static_cast<double>(newest));
  const auto f = static_cast<std::int64_t>(std::floor(s));
  const double w = s - static_cast<double>(f);
  const std::int64_t g = std::min(f + 1, newest);
  return (1.0 - w) * frames[static_cast<std::size_t>(f)].pixel(x, y)[c] + w * frames[static_cast<std::size_t>(g)].pixel(x, y)[c];
}

// Mean absolute difference, 0..255, of a rendered frame and the field's formula.
double difference_from_formula(const capture::PixelBuffer& shown, const live::TimeField& field,
                               const std::vector<capture::PixelBuffer>& frames, std::int64_t oldest, std::int64_t newest) {
  double sum = 0.0;
  const double aspect = static_cast<double>(shown.width) / shown.height;
  for (int y = 0; y < shown.height; ++y)
    for (int x = 0; x < shown.width; ++x) {
      const glm::vec2 p((x + 0.5f) / shown.width, (y + 0.5f) / shown.height);
      const double s = field.base + live::TimesliceStyle::offset_at(field, p, aspect);
      for (int c = 0; c < 3; ++c) sum += std::abs(shown.pixel(x, y)[c] - expected_channel(frames, x, y, c, s, oldest, newest));
    }
  return sum / (3.0 * shown.width * shown.height);
}

TEST(Timeslice, ATiltedPlaneShowsAtColumnXTheFrameTPlusSlopeTimesX) {
  const std::string input = "synth:index?frames=40";
  const auto frames = synthetic_frames(input, 40);
  for (double slope : {-16.0, 8.0}) {
    const std::string set = "timeslice.tilt_x=" + std::to_string(slope);
    const capture::PixelBuffer shown = test::rendered_frame(timeslice_options(input, {set}, 21), 20);
    ASSERT_EQ(shown.width, 320);
    // Column by column: the frame at 20 + slope * x / width, linear between frames.
    double worst = 0.0;
    for (int x = 0; x < shown.width; ++x) {
      const double s = 20.0 + slope * (x + 0.5) / shown.width;
      double column = 0.0;
      for (int y = 0; y < shown.height; ++y)
        for (int c = 0; c < 3; ++c) column += std::abs(shown.pixel(x, y)[c] - expected_channel(frames, x, y, c, s, 0, 30));
      worst = std::max(worst, column / (3.0 * shown.height));
    }
    EXPECT_LT(worst, 1.5) << "slope " << slope << ": the worst column's mean difference, 0..255";
  }
}

TEST(Timeslice, OneEchoAndNoSlantIsTheInput) {
  const std::string input = "synth:index?frames=30";
  const auto frames = synthetic_frames(input, 30);
  for (const std::vector<std::string>& sets : {std::vector<std::string>{"timeslice.tilt_x=0"},
                                               {"timeslice.tilt_x=0", "timeslice.echoes=4", "timeslice.echo_decay=0"}}) {
    const capture::PixelBuffer shown = test::rendered_frame(timeslice_options(input, sets, 13), 12);
    EXPECT_GT(test::psnr(shown, frames[12]), 50.0) << sets.back();
  }
}

// The wave, the cone, slit-scan and the echoes on the GPU equal the CPU's formula.
TEST(Timeslice, TheShaderFollowsTheStylesFormulaForEveryShape) {
  const std::string input = "synth:pan?frames=60";
  const auto frames = synthetic_frames(input, 60);
  const std::vector<std::vector<std::string>> cases = {
      {"timeslice.tilt_x=0", "timeslice.amplitude=6", "timeslice.wavelength=0.4", "timeslice.angle=30"},
      {"timeslice.tilt_x=0", "timeslice.slope=-20", "timeslice.centre_x=0.3", "timeslice.centre_y=0.6"},
      {"timeslice.mode=slit", "timeslice.slit_speed=0.05"},
      {"timeslice.tilt_x=-10", "timeslice.tilt_y=5"},
  };
  for (const auto& sets : cases) {
    live::ParamSet params;
    live::TimesliceStyle style(1);
    style.declare(params);
    for (const std::string& set : sets) ASSERT_EQ(params.set_text(set), "");
    live::ParamSnapshot snapshot;
    params.snapshot(snapshot);
    const capture::PixelBuffer shown = test::rendered_frame(timeslice_options(input, sets, 41), 40);
    const live::TimeField field = style.field(40.0, snapshot, 25.0);
    // The ring at output frame 40: frames 0..50 (look-ahead 10, past 60).
    EXPECT_LT(difference_from_formula(shown, field, frames, 0, 50), 1.5) << sets.front() << " " << sets.back();
  }
}

TEST(Timeslice, DeclaresThePastAndLookaheadItsFieldReaches) {
  live::ParamSet params;
  live::TimesliceStyle style(1);
  style.declare(params);
  auto needs = [&](const std::vector<std::string>& sets) {
    for (const std::string& set : sets) EXPECT_EQ(params.set_text(set), "");
    live::ParamSnapshot snapshot;
    params.snapshot(snapshot);
    return style.needs(snapshot);
  };
  live::StyleNeeds n = needs({"timeslice.tilt_x=-20"});
  EXPECT_EQ(n.past, 20);
  EXPECT_EQ(n.lookahead, 0);
  n = needs({"timeslice.tilt_x=8", "timeslice.tilt_y=-4"});
  EXPECT_EQ(n.past, 4);
  EXPECT_EQ(n.lookahead, 8);
  n = needs({"timeslice.tilt_x=0", "timeslice.tilt_y=0", "timeslice.echoes=3", "timeslice.echo_spacing=5"});
  EXPECT_EQ(n.past, 10);
  n = needs({"timeslice.mode=slit", "timeslice.slit_speed=0.05", "timeslice.echoes=1"});
  EXPECT_EQ(n.past, 20);
  EXPECT_FALSE(n.analysis.any()) << "no analysis: the cube itself is the look";
}

// The look, from the committed street recording. Tolerance: PSNR >= 40 dB
// (one rasteriser's rounding against another's); the same run twice is identical.
TEST(TimesliceGolden, StreetLooksAsItDid) {
  for (const auto& [name, sets] :
       {std::pair{std::string("timeslice_street"), std::vector<std::string>{"timeslice.amplitude=4", "timeslice.echoes=3"}},
        std::pair{std::string("timeslice_street_edges"),
                  std::vector<std::string>{"timeslice.tilt_x=0", "timeslice.echoes=6", "timeslice.echo_spacing=5",
                                           "timeslice.echo_decay=0.8", "timeslice.echo_edges=true"}}}) {
    const app::SessionOptions options = test::street_options("timeslice", sets, 41);
    const capture::PixelBuffer image = test::rendered_frame(options, 40);
    EXPECT_EQ(test::rendered_frame(options, 40).rgb, image.rgb);
    const std::filesystem::path reference = test::golden_folder() / (name + ".png");
    if (test::updating_golden()) test::write_png(reference, image);
    const double db = test::psnr(image, test::read_png(reference));
    EXPECT_GE(db, 40.0) << "differs from " << reference << " (PSNR " << db << " dB)";
  }
}

}  // namespace
}  // namespace cubism
