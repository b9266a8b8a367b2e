// How a picture of one aspect fills an area of another (`--fit`, an
// installation's `[output] fit`): whole, centred, with black bars beside or
// above and below it (letterbox); filling the area, centred, what overflows
// cut (crop); or stretched to the area. Plain arithmetic, no GL: the
// installation's config reader checks the name with it.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <string_view>

namespace cubism::render {

enum class Fit { letterbox, crop, stretch };

inline constexpr std::string_view kFitNames = "letterbox, crop or stretch";

// "letterbox", "crop", "stretch": the fit, or nothing.
inline std::optional<Fit> fit_named(std::string_view name) {
  if (name == "letterbox") return Fit::letterbox;
  if (name == "crop") return Fit::crop;
  if (name == "stretch") return Fit::stretch;
  return std::nullopt;
}

// Where a picture of width x height goes in an area of area_width x
// area_height, fitted: GL pixels from the area's bottom-left, the scaled
// size rounded to whole pixels (at least 1; the side that fits is the
// area's own), centred (an odd pixel left over goes to the bar on the
// right, and to the one above). Crop's rectangle reaches outside the area.
// The one computation of it: the window's letterbox, render's, live's and
// an installation's pictures (RenderTarget::copy_centred_to places them),
// the input bank's letterboxed inputs.
struct Letterbox {
  int x = 0, y = 0, width = 0, height = 0;
};

inline Letterbox fit_rect(int area_width, int area_height, int width, int height, Fit fit) {
  if (fit == Fit::stretch || width <= 0 || height <= 0 || area_width <= 0 || area_height <= 0)
    return {0, 0, area_width, area_height};
  const double across = static_cast<double>(area_width) / width, down = static_cast<double>(area_height) / height;
  const bool fits_across = fit == Fit::crop ? across >= down : across <= down;
  const double scale = fits_across ? across : down;
  const int w = fits_across ? area_width : std::max(1, static_cast<int>(std::lround(width * scale)));
  const int h = fits_across ? std::max(1, static_cast<int>(std::lround(height * scale))) : area_height;
  // Floor halves: a crop's negative offset rounds as a bar's does.
  auto centred = [](int area, int side) { return static_cast<int>(std::floor((area - side) / 2.0)); };
  return {centred(area_width, w), centred(area_height, h), w, h};
}

inline Letterbox letterbox(int window_width, int window_height, int width, int height) {
  return fit_rect(window_width, window_height, width, height, Fit::letterbox);
}

}  // namespace cubism::render
