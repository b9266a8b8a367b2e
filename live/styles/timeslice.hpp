// Futurist time slicing (Video Cubism section 2, the cube cut at a slant
// through time): each output pixel shows the cube at t + f(x, y), linear
// between frames, f a tilted plane, a travelling sine wave and a radial
// cone summed, or slit-scan (a scanline moving across leaves its trace:
// each column shows the moment it passed). Multi-exposure (Duchamp's Nude
// Descending a Staircase): K moments spaced apart, fading with age, or
// only their edges. No analysis, no solids: the cube itself is the look,
// drawn by one full-frame shader (shaders/timeslice.frag).
#pragma once

#include "live/style.hpp"

namespace cubism::live {

class TimesliceStyle final : public Style {
 public:
  explicit TimesliceStyle(std::uint64_t) {}

  std::string_view name() const override { return "timeslice"; }
  std::string_view description() const override { return "Futurist time slices"; }
  void declare(ParamSet& params) override;
  // The span f reaches, before and after t (the echoes reach further back).
  StyleNeeds needs(const ParamSnapshot& params) const override;
  void ingest(const VideoCube&, std::int64_t, const ParamSnapshot&) override {}
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

  // The time field slice() hands the renderer at t (for tests and needs()).
  TimeField field(double t, const ParamSnapshot& params, double input_fps) const;
  // f at output point p of that field, in frames (the shader's formula, on the CPU).
  static double offset_at(const TimeField& field, glm::vec2 p, double aspect);

 private:
  ParamId mode_ = -1;
  ParamId tilt_x_ = -1, tilt_y_ = -1;
  ParamId amplitude_ = -1, wavelength_ = -1, angle_ = -1, speed_ = -1;
  ParamId centre_x_ = -1, centre_y_ = -1, slope_ = -1;
  ParamId slit_speed_ = -1;
  ParamId echoes_ = -1, echo_spacing_ = -1, echo_decay_ = -1, echo_edges_ = -1;
};

}  // namespace cubism::live
