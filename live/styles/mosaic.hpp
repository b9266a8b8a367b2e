// Hockney photo mosaic (Video Cubism section 3.4): a regular grid of tiles,
// each textured from its own region of the video, perturbed per tile by a
// stable random amount. No analysis, no solids to grow.
//
// The perturbations are drawn from the seed (--seed, and `mosaic.seed`
// read at slice: live/stable_random.hpp `reseeded`), so a new mosaic.seed
// (the `reseed` action) re-lays the whole picture at once.
#pragma once

#include "live/style.hpp"

namespace cubism::live {

class MosaicStyle final : public Style {
 public:
  explicit MosaicStyle(std::uint64_t seed) : seed_(seed) {}

  std::string_view name() const override { return "mosaic"; }
  std::string_view description() const override { return "Hockney photo mosaic"; }
  void declare(ParamSet& params) override;
  StyleNeeds needs(const ParamSnapshot& params) const override;
  // mosaic.time_offset: a tile reads t + offset (its spread about it aside).
  void time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const override;
  void ingest(const VideoCube&, std::int64_t, const ParamSnapshot&) override {}
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

 private:
  // A control given as a mean and the spread of its per-tile perturbation.
  struct Perturbed {
    ParamId mean = -1;
    ParamId spread = -1;
  };

  std::uint64_t seed_;
  ParamId grid_x_ = -1, grid_y_ = -1;
  Perturbed scale_, offset_x_, offset_y_, rotation_, zoom_, time_offset_;
  ParamId gap_fill_ = -1, texture_ = -1, texture_strength_ = -1, seed_param_ = -1;
};

}  // namespace cubism::live
