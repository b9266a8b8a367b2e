// The photo-mosaic style: its layout and perturbations (CPU), and what it
// renders (headless GL): golden images, identity, time offset, gaps, textures.
#include <gtest/gtest.h>

#include <cmath>

#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "live/styles/mosaic.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

const std::vector<std::string> kIdentity = {
    "mosaic.grid_x=1",       "mosaic.grid_y=1",      "mosaic.scale=1",      "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none"};

std::string clip() { return (test::recordings_folder() / "testsrc-320x240.mp4").string(); }

// Output frame `k` of a render with `sets`.
capture::PixelBuffer render_frame(const std::string& input, const std::vector<std::string>& sets, std::int64_t k,
                                  int past = 60) {
  app::SessionOptions options;
  options.input = input;
  options.sets = sets;
  options.frames = k + 1;
  options.past = past;
  options.seed = 7;
  capture::PixelBuffer image;
  const app::SessionResult result = app::run_render(options, [&](app::FrameReport& report) {
    if (report.k == k) image = report.target->read_back();
  });
  EXPECT_EQ(result.exit_code, 0) << result.error;
  return image;
}

capture::PixelBuffer input_frame(const std::string& uri, std::int64_t k) {
  std::string error;
  auto source = capture::make_source(uri, {}, error);
  EXPECT_TRUE(source) << error;
  EXPECT_EQ(source->open(), "");
  for (std::int64_t i = 0;; ++i) {
    capture::NextResult next = source->next(std::chrono::seconds(5));
    EXPECT_EQ(next.status, capture::NextStatus::frame);
    if (i == k) return *next.frame.pixels;
  }
}

struct CpuMosaic {
  live::ParamSet params;
  live::MosaicStyle style;
  explicit CpuMosaic(std::uint64_t seed) : style(seed) { style.declare(params); }
  live::SliceBatch slice(double t) {
    live::ParamSnapshot snapshot;
    params.snapshot(snapshot);
    live::SliceBatch batch;
    style.slice(t, snapshot, {}, batch);
    return batch;
  }
};

TEST(MosaicLayout, OneSpritePerTileOnTheGridWhenNothingVaries) {
  CpuMosaic mosaic(1);
  for (const char* s : {"mosaic.grid_x=4", "mosaic.grid_y=3", "mosaic.scale=1", "mosaic.scale.var=0",
                        "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0",
                        "mosaic.zoom.var=0", "mosaic.time_offset.var=0"})
    ASSERT_EQ(mosaic.params.set_text(s), "");
  const live::SliceBatch batch = mosaic.slice(5.0);
  ASSERT_EQ(batch.sprites.size(), 12u);
  for (int row = 0; row < 3; ++row)
    for (int column = 0; column < 4; ++column) {
      const live::Sprite& s = batch.sprites[static_cast<std::size_t>(row * 4 + column)];
      EXPECT_FLOAT_EQ(s.centre.x, (column + 0.5f) / 4);
      EXPECT_FLOAT_EQ(s.centre.y, (row + 0.5f) / 3);
      EXPECT_FLOAT_EQ(s.size.x, 0.25f);
      EXPECT_FLOAT_EQ(s.texture.size.y, 1.0f / 3);
      EXPECT_EQ(s.angle, 0.0f);
      EXPECT_EQ(s.source_time, 5.0);
      EXPECT_EQ(s.material, live::Material::video);
    }
}

TEST(MosaicLayout, PerTilePerturbationsAreStableOverTimeAndDifferBySeed) {
  CpuMosaic a(11), b(11), other(12);
  const live::SliceBatch early = a.slice(3.0), late = a.slice(40.25), again = b.slice(3.0), c = other.slice(3.0);
  ASSERT_EQ(early.sprites.size(), late.sprites.size());
  bool any_differs_by_seed = false;
  for (std::size_t i = 0; i < early.sprites.size(); ++i) {
    EXPECT_EQ(early.sprites[i].centre, late.sprites[i].centre);
    EXPECT_EQ(early.sprites[i].size, late.sprites[i].size);
    EXPECT_EQ(early.sprites[i].angle, late.sprites[i].angle);
    EXPECT_DOUBLE_EQ(late.sprites[i].source_time - early.sprites[i].source_time, 37.25);
    EXPECT_EQ(early.sprites[i].centre, again.sprites[i].centre);  // same seed, same mosaic
    any_differs_by_seed |= early.sprites[i].centre != c.sprites[i].centre;
  }
  EXPECT_TRUE(any_differs_by_seed);
}

TEST(MosaicLayout, PerturbationsStayWithinMeanPlusMinusSpread) {
  CpuMosaic mosaic(3);
  for (const char* s : {"mosaic.grid_x=16", "mosaic.grid_y=12", "mosaic.rotation=10", "mosaic.rotation.var=20",
                        "mosaic.zoom=2", "mosaic.zoom.var=0.5", "mosaic.time_offset=-8", "mosaic.time_offset.var=4"})
    ASSERT_EQ(mosaic.params.set_text(s), "");
  const live::SliceBatch batch = mosaic.slice(100.0);
  double min_angle = 1e9, max_angle = -1e9;
  for (const live::Sprite& s : batch.sprites) {
    const double degrees = s.angle * 180.0 / M_PI;
    min_angle = std::min(min_angle, degrees);
    max_angle = std::max(max_angle, degrees);
    EXPECT_GE(degrees, -10.0 - 1e-4);
    EXPECT_LE(degrees, 30.0 + 1e-4);
    const double zoom = s.size.x / s.texture.size.x;
    EXPECT_GE(zoom, 1.5 - 1e-4);
    EXPECT_LE(zoom, 2.5 + 1e-4);
    EXPECT_GE(s.source_time, 88.0 - 1e-4);
    EXPECT_LE(s.source_time, 96.0 + 1e-4);
  }
  EXPECT_LT(min_angle, 0.0);  // the spread is used, not just the mean
  EXPECT_GT(max_angle, 20.0);
  live::ParamSnapshot snapshot;
  mosaic.params.snapshot(snapshot);
  EXPECT_EQ(mosaic.style.needs(snapshot).past, 12);
  EXPECT_EQ(mosaic.style.needs(snapshot).lookahead, 0);
}

TEST(MosaicRender, IdentitySettingsReproduceTheInput) {
  for (std::int64_t k : {0, 7, 20}) {
    const capture::PixelBuffer shown = render_frame(clip(), kIdentity, k);
    const capture::PixelBuffer source = input_frame(clip(), k);
    EXPECT_GT(test::psnr(shown, source), 35.0) << "frame " << k;
  }
}

TEST(MosaicRender, ATimeOffsetOfMinusFiveShowsInputFrameKMinusFive) {
  std::vector<std::string> sets = kIdentity;
  sets.push_back("mosaic.time_offset=-5");
  app::SessionOptions options;
  options.input = "synth:index?frames=20";
  options.sets = sets;
  options.past = 8;
  std::int64_t checked = 0;
  const app::SessionResult result = app::run_render(options, [&](app::FrameReport& report) {
    const capture::IndexReading reading = test::read_index(report.target->read_back());
    ASSERT_TRUE(reading.ok);
    EXPECT_EQ(reading.rounded, std::max<std::int64_t>(0, report.k - 5)) << "output frame " << report.k;
    ++checked;
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(checked, 20);
}

TEST(MosaicRender, GapsAreBlackOrTheOriginalVideo) {
  std::vector<std::string> sets = kIdentity;
  sets.insert(sets.end(), {"mosaic.grid_x=4", "mosaic.grid_y=4", "mosaic.scale=0.5"});
  const capture::PixelBuffer black = render_frame(clip(), sets, 5);
  sets.push_back("mosaic.gap_fill=video");
  const capture::PixelBuffer video = render_frame(clip(), sets, 5);
  const capture::PixelBuffer source = input_frame(clip(), 5);
  // (2, 2) lies in the gap at the corner of the first cell; the tile centres are covered either way.
  const std::uint8_t* gap_black = black.pixel(2, 2);
  EXPECT_EQ(gap_black[0] + gap_black[1] + gap_black[2], 0);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(video.pixel(2, 2)[c], source.pixel(2, 2)[c], 3);
  // At zoom 1 each tile shows what lies under it, so tiles and video gaps together are the input.
  EXPECT_GT(test::psnr(video, source), 35.0);
}

TEST(MosaicRender, TheBorderTextureDarkensTileEdgesOnly) {
  std::vector<std::string> sets = kIdentity;
  sets.insert(sets.end(), {"mosaic.grid_x=2", "mosaic.grid_y=2"});
  const capture::PixelBuffer plain = render_frame(clip(), sets, 3);
  sets.push_back("mosaic.texture=border");
  const capture::PixelBuffer bordered = render_frame(clip(), sets, 3);
  auto luma = [](const capture::PixelBuffer& image, int x, int y) {
    const std::uint8_t* p = image.pixel(x, y);
    return p[0] + p[1] + p[2];
  };
  EXPECT_LT(luma(bordered, 160, 60), luma(plain, 160, 60) * 0.6);  // on the edge between two tiles
  EXPECT_NEAR(luma(bordered, 80, 60), luma(plain, 80, 60), 6);     // a tile's middle
}

// Golden images: headless llvmpipe renders of the committed clip with fixed
// parameters and seed. Tolerance: PSNR >= 40 dB against the reference (the
// same Mesa renders bit-identically; the margin absorbs driver rounding).
// Refresh with `make golden`.
struct GoldenCase {
  const char* name;
  std::vector<std::string> sets;
};

class MosaicGolden : public ::testing::TestWithParam<GoldenCase> {};

TEST_P(MosaicGolden, MatchesTheReference) {
  const GoldenCase& golden = GetParam();
  const capture::PixelBuffer image = render_frame(clip(), golden.sets, 24);
  const std::filesystem::path reference = test::golden_folder() / (std::string("mosaic_") + golden.name + ".png");
  if (test::updating_golden()) {
    test::write_png(reference, image);
    GTEST_FAIL() << "wrote " << reference << "; rerun without CUBISM_UPDATE_GOLDEN to compare";
  }
  ASSERT_TRUE(std::filesystem::exists(reference)) << reference << " is missing: run `make golden`";
  const double db = test::psnr(image, test::read_png(reference));
  EXPECT_GE(db, 40.0) << golden.name << " differs from " << reference << " (PSNR " << db << " dB)";
}

INSTANTIATE_TEST_SUITE_P(
    Looks, MosaicGolden,
    ::testing::Values(GoldenCase{"defaults", {}},
                      GoldenCase{"hockney",
                                 {"mosaic.grid_x=10", "mosaic.grid_y=8", "mosaic.scale=1.15", "mosaic.scale.var=0.15",
                                  "mosaic.rotation.var=12", "mosaic.offset_x.var=0.15", "mosaic.offset_y.var=0.15",
                                  "mosaic.zoom=1.2", "mosaic.zoom.var=0.2", "mosaic.time_offset.var=12",
                                  "mosaic.texture=paper"}},
                      GoldenCase{"gaps_video",
                                 {"mosaic.grid_x=6", "mosaic.grid_y=4", "mosaic.scale=0.8", "mosaic.gap_fill=video",
                                  "mosaic.rotation=20", "mosaic.time_offset=-10", "mosaic.texture=border"}}),
    [](const ::testing::TestParamInfo<GoldenCase>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace cubism
