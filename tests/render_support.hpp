// Renders through the app, as `cubism render` does, for the style tests:
// the options a golden test of the street clip starts from, one output
// frame, every output frame. A failed run fails the test.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "app/session.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism::test {

// The committed street recording at 320x240, `style` with `sets`, no presets.
inline app::SessionOptions street_options(const std::string& style, const std::vector<std::string>& sets, int frames) {
  app::SessionOptions o;
  o.input = (recordings_folder() / "street-640x480.mp4").string();
  o.style = style;
  o.sets = sets;
  o.width = 320;
  o.height = 240;
  o.frames = frames;
  o.presets_folder = "/nonexistent";
  return o;
}

// Output frame k of the render (empty if it has none); `result`, if given, gets the run's outcome.
inline capture::PixelBuffer rendered_frame(const app::SessionOptions& options, std::int64_t k,
                                           app::SessionResult* result = nullptr) {
  capture::PixelBuffer image;
  const app::SessionResult run = app::run_render(options, [&](app::FrameReport& r) {
    if (r.k == k) image = r.target->read_back();
  });
  EXPECT_EQ(run.exit_code, 0) << run.error;
  if (result) *result = run;
  return image;
}

// Every output frame of the render.
inline std::vector<capture::PixelBuffer> rendered_frames(const app::SessionOptions& options) {
  std::vector<capture::PixelBuffer> frames;
  const app::SessionResult run =
      app::run_render(options, [&](app::FrameReport& r) { frames.push_back(r.target->read_back()); });
  EXPECT_EQ(run.exit_code, 0) << run.error;
  return frames;
}

}  // namespace cubism::test
