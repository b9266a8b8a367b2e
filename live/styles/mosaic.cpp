// MosaicStyle: tile layout and per-tile perturbations.
#include "live/styles/mosaic.hpp"

#include <cmath>

#include <glm/trigonometric.hpp>

#include "live/stable_random.hpp"

namespace cubism::live {

namespace {

// Uniform in [-1, 1], a pure function of (seed, tile, quantity), so a tile's
// perturbation stays put from frame to frame and across runs.
float stable_uniform(std::uint64_t seed, std::uint64_t tile, std::uint64_t quantity) {
  std::uint64_t z = seed ^ (tile * 0x9E3779B97F4A7C15ull) ^ (quantity * 0xC2B2AE3D27D4EB4Full);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<float>(static_cast<double>(z >> 11) * (2.0 / 9007199254740992.0) - 1.0);
}

enum Quantity : std::uint64_t { kScale, kOffsetX, kOffsetY, kRotation, kZoom, kTimeOffset };

}  // namespace

void MosaicStyle::declare(ParamSet& params) {
  grid_x_ = params.add_integer("mosaic.grid_x", 1, 64, 8, "number of tile columns");
  grid_y_ = params.add_integer("mosaic.grid_y", 1, 64, 6, "number of tile rows");
  scale_.mean = params.add_real_with_variance("mosaic.scale", 0.1, 3.0, 1.08, 1.0, 0.06, "x cell",
                                         "tile size relative to its grid cell (below 1 leaves gaps)");
  offset_x_.mean = params.add_real_with_variance("mosaic.offset_x", -1.0, 1.0, 0.0, 1.0, 0.05, "x cell",
                                            "horizontal shift of each tile, in cell widths");
  offset_y_.mean = params.add_real_with_variance("mosaic.offset_y", -1.0, 1.0, 0.0, 1.0, 0.05, "x cell",
                                            "vertical shift of each tile, in cell heights");
  rotation_.mean = params.add_real_with_variance("mosaic.rotation", -180.0, 180.0, 0.0, 180.0, 3.0, "deg",
                                            "turn of each tile, counter-clockwise");
  zoom_.mean = params.add_real_with_variance("mosaic.zoom", 0.25, 4.0, 1.0, 2.0, 0.06, "x",
                                        "magnification of each tile's source region (1: as under the tile)");
  time_offset_.mean = params.add_real_with_variance("mosaic.time_offset", -120.0, 60.0, 0.0, 60.0, 2.0, "frames",
                                               "where in time each tile's texture comes from, relative to now");
  for (Perturbed* control : {&scale_, &offset_x_, &offset_y_, &rotation_, &zoom_, &time_offset_})
    control->spread = params.spec(control->mean).variance;
  gap_fill_ = params.add_choice("mosaic.gap_fill", {"black", "video"}, 0,
                                "what shows between tiles: black, or the original video");
  texture_ = params.add_choice("mosaic.texture", {"none", "border", "paper"}, 1,
                               "second texture multiplied into each tile: a photo border or paper grain");
  texture_strength_ = params.add_real("mosaic.texture_strength", 0.0, 1.0, 1.0, "",
                                      "how strongly the second texture multiplies in");
  seed_param_ = params.add_seed("mosaic.seed", "the tiles' random perturbations (0: the run's --seed); a new one "
                                "re-lays every tile at once", ReadAt::slice);
}

StyleNeeds MosaicStyle::needs(const ParamSnapshot& params) const {
  const double offset = params[time_offset_.mean];
  const double spread = params[time_offset_.spread];
  StyleNeeds needs;
  needs.lookahead = static_cast<int>(std::ceil(std::max(0.0, offset + spread)));
  needs.past = static_cast<int>(std::ceil(std::max(0.0, -(offset - spread))));
  return needs;
}

void MosaicStyle::time_controls(const ParamSet&, double, std::vector<TimeControl>& out) const {
  out.push_back({time_offset_.mean, TimeControl::Reach::offset, 1.0});
}

void MosaicStyle::slice(double t, const ParamSnapshot& params, const SliceContext&, SliceBatch& batch) const {
  const int columns = params.integer(grid_x_);
  const int rows = params.integer(grid_y_);
  const std::uint64_t seed = reseeded(seed_, params.integer(seed_param_));
  auto perturbed = [&](const Perturbed& control, std::uint64_t tile, Quantity quantity) {
    return params.real(control.mean) + params.real(control.spread) * stable_uniform(seed, tile, quantity);
  };

  batch.background = {0.0f, 0.0f, 0.0f, 1.0f};
  batch.background_video = params.integer(gap_fill_) == 1;
  batch.background_time = t;

  const Pattern overlay = params.integer(texture_) == 1   ? Pattern::photo_border
                          : params.integer(texture_) == 2 ? Pattern::paper
                                                          : Pattern::none;
  const glm::vec2 cell(1.0f / static_cast<float>(columns), 1.0f / static_cast<float>(rows));
  for (int row = 0; row < rows; ++row) {
    for (int column = 0; column < columns; ++column) {
      const auto tile = static_cast<std::uint64_t>(row) * 64u + static_cast<std::uint64_t>(column);
      const glm::vec2 cell_centre((static_cast<float>(column) + 0.5f) * cell.x,
                                  (static_cast<float>(row) + 0.5f) * cell.y);
      const float scale = std::max(0.01f, perturbed(scale_, tile, kScale));
      const float zoom = std::max(0.05f, perturbed(zoom_, tile, kZoom));
      const glm::vec2 tile_size = cell * scale;

      Sprite& sprite = batch.sprites.emplace_back();
      sprite.material = Material::video;
      sprite.centre = cell_centre + glm::vec2(perturbed(offset_x_, tile, kOffsetX),
                                              perturbed(offset_y_, tile, kOffsetY)) * cell;
      sprite.size = tile_size;
      sprite.angle = glm::radians(perturbed(rotation_, tile, kRotation));
      sprite.colour = glm::vec4(1.0f);
      // The tile photographs its own cell: content comes from under the cell,
      // at the tile's size divided by the zoom, and turns with the tile.
      sprite.texture.centre = cell_centre;
      sprite.texture.size = tile_size / zoom;
      sprite.texture.angle = 0.0f;
      sprite.source_time = t + static_cast<double>(perturbed(time_offset_, tile, kTimeOffset));
      sprite.overlay = overlay;
      sprite.overlay_strength = params.real(texture_strength_);
    }
  }
}

}  // namespace cubism::live
