// An output of another aspect than its input's (`--fit`, an installation's
// `[output] fit`): the rectangle each fit gives, and what render writes
// through it, read back from the files: letterbox's bars black and exactly
// as wide as the aspects say, its middle the picture at the input's own
// aspect pixel for pixel; crop filling the output with the middle of the
// picture that covers it; stretch filling it with the whole picture.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "app/session.hpp"
#include "render/fit.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using render::Fit;
using render::fit_rect;

void expect_rect(const render::Letterbox& r, int x, int y, int w, int h, const char* what) {
  EXPECT_EQ(r.x, x) << what;
  EXPECT_EQ(r.y, y) << what;
  EXPECT_EQ(r.width, w) << what;
  EXPECT_EQ(r.height, h) << what;
}

TEST(Fit, EachFitPlacesThePictureInTheArea) {
  // 4:3 in 8:3: bars left and right, or twice as large and its top and bottom cut.
  expect_rect(fit_rect(640, 240, 320, 240, Fit::letterbox), 160, 0, 320, 240, "letterbox 4:3 in 8:3");
  expect_rect(fit_rect(640, 240, 320, 240, Fit::crop), 0, -120, 640, 480, "crop 4:3 in 8:3");
  expect_rect(fit_rect(640, 240, 320, 240, Fit::stretch), 0, 0, 640, 240, "stretch");
  // 4:1 in a square: bars above and below (the input bank's letterboxed inputs).
  expect_rect(fit_rect(80, 80, 160, 40, Fit::letterbox), 0, 30, 80, 20, "letterbox 4:1 in 1:1");
  // 16:9 in 4:3, cropped: the side that fits is the area's own, the other rounded, centred by floor.
  expect_rect(fit_rect(320, 240, 1280, 720, Fit::crop), -54, 0, 427, 240, "crop 16:9 in 4:3");
  expect_rect(fit_rect(320, 240, 1280, 720, Fit::letterbox), 0, 30, 320, 180, "letterbox 16:9 in 4:3");
  // An odd pixel over goes to the right-hand bar.
  expect_rect(fit_rect(641, 240, 320, 240, Fit::letterbox), 160, 0, 320, 240, "odd width");
  // The same aspect: the area itself, whatever the fit.
  for (Fit fit : {Fit::letterbox, Fit::crop, Fit::stretch})
    expect_rect(fit_rect(640, 480, 320, 240, fit), 0, 0, 640, 480, "same aspect");
  EXPECT_EQ(render::fit_named("crop"), Fit::crop);
  EXPECT_FALSE(render::fit_named("zoom"));
}

// The mosaic drawing its input as it is (tests/time_model_test.cpp).
const std::vector<std::string> kIdentity = {
    "mosaic.grid_x=1",       "mosaic.grid_y=1",       "mosaic.scale=1",         "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0",  "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none"};

// Frame 1 of a render of synth:ball (320x240) at `width` x `height` (0: the
// input's), through `fit`, as written to a PNG folder.
capture::PixelBuffer rendered(int width, int height, const std::string& fit) {
  test::TempFolder folder("fit");
  app::SessionOptions o;
  o.input = "synth:ball?frames=4";
  o.style = "mosaic";
  o.sets = kIdentity;
  o.width = width;
  o.height = height;
  o.fit = fit;
  o.frames = 2;
  o.presets_folder = "/nonexistent";
  o.out = (folder.path() / "frames").string() + "/";
  const app::SessionResult result = app::run_render(o);
  EXPECT_EQ(result.exit_code, 0) << result.error;
  return test::read_png(folder.path() / "frames" / "frame_00001.png");
}

long column_sum(const capture::PixelBuffer& image, int x) {
  long sum = 0;
  for (int y = 0; y < image.height; ++y)
    for (int c = 0; c < 3; ++c) sum += image.pixel(x, y)[c];
  return sum;
}

long row_sum(const capture::PixelBuffer& image, int y) {
  long sum = 0;
  for (int x = 0; x < image.width; ++x)
    for (int c = 0; c < 3; ++c) sum += image.pixel(x, y)[c];
  return sum;
}

// Pixels of `image` in (x0, y0, w, h) that differ from `reference` at (rx0, ry0) on.
int differing(const capture::PixelBuffer& image, int x0, int y0, const capture::PixelBuffer& reference, int rx0, int ry0,
              int w, int h) {
  int count = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c)
        if (image.pixel(x0 + x, y0 + y)[c] != reference.pixel(rx0 + x, ry0 + y)[c]) {
          ++count;
          break;
        }
  return count;
}

TEST(Fit, RenderLetterboxesCropsOrStretchesToTheSizeAsked) {
  const capture::PixelBuffer native = rendered(0, 0, "letterbox");  // 320x240, nothing fitted
  ASSERT_EQ(native.width, 320);
  ASSERT_EQ(native.height, 240);
  for (int x : {0, 160, 319}) ASSERT_GT(column_sum(native, x), 0) << "the ball's scene is lit everywhere: " << x;

  // Letterbox (the default): black bars of 160 columns, the picture between them as drawn at its own aspect.
  const capture::PixelBuffer letterbox = rendered(640, 240, "letterbox");
  ASSERT_EQ(letterbox.width, 640);
  ASSERT_EQ(letterbox.height, 240);
  for (int x = 0; x < 640; ++x) {
    if (x < 160 || x >= 480) {
      EXPECT_EQ(column_sum(letterbox, x), 0) << "bar column " << x;
    }
  }
  EXPECT_GT(column_sum(letterbox, 160), 0);
  EXPECT_GT(column_sum(letterbox, 479), 0);
  EXPECT_EQ(differing(letterbox, 160, 0, native, 0, 0, 320, 240), 0);
  // Portrait: the bars above and below, 120 rows each.
  const capture::PixelBuffer portrait = rendered(320, 480, "letterbox");
  for (int y = 0; y < 480; ++y) {
    if (y < 120 || y >= 360) {
      EXPECT_EQ(row_sum(portrait, y), 0) << "bar row " << y;
    }
  }
  EXPECT_EQ(differing(portrait, 0, 120, native, 0, 0, 320, 240), 0);

  // Crop: the 640x480 picture that covers the output, its middle 240 rows; no bars.
  const capture::PixelBuffer cover = rendered(640, 480, "crop");  // the same aspect: nothing cropped
  const capture::PixelBuffer crop = rendered(640, 240, "crop");
  ASSERT_EQ(crop.width, 640);
  ASSERT_EQ(crop.height, 240);
  for (int x : {0, 100, 320, 639}) EXPECT_GT(column_sum(crop, x), 0) << x;
  EXPECT_EQ(differing(crop, 0, 0, cover, 0, 120, 640, 240), 0);
  EXPECT_GT(differing(crop, 0, 0, cover, 0, 0, 640, 240), 640 * 240 / 2) << "the top was cut, not the bottom";

  // Stretch: every column lit, the whole picture across it (twice as wide as it is high).
  const capture::PixelBuffer stretch = rendered(640, 240, "stretch");
  for (int x : {0, 80, 159, 480, 639}) EXPECT_GT(column_sum(stretch, x), 0) << x;
  double difference = 0.0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 640; ++x)
      for (int c = 0; c < 3; ++c) difference += std::abs(stretch.pixel(x, y)[c] - native.pixel(x / 2, y)[c]);
  EXPECT_LT(difference / (640.0 * 240 * 3), 8.0) << "pixel (x, y) shows the input's (x / 2, y)";
}

TEST(Fit, AnUnknownFitIsRefused) {
  app::SessionOptions o;
  o.input = "synth:ball?frames=2";
  o.fit = "zoom";
  o.out = "/tmp/never/";
  const app::SessionResult result = app::run_render(o);
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_EQ(result.error, "--fit zoom: expected letterbox, crop or stretch");
}

}  // namespace
}  // namespace cubism
