// Futurist time slicing (Video Cubism section 2, the cube cut at a slant
// through time): each output pixel shows the cube at t + f(x, y), linear
// between frames, f a tilted plane, a travelling sine wave and a radial
// cone summed, or slit-scan (a scanline moving across leaves its trace:
// each column shows the moment it passed). Multi-exposure (Duchamp's Nude
// Descending a Staircase): K moments spaced apart, fading with age, or
// only their edges. No analysis, no solids: the cube itself is the look,
// drawn by one full-frame pass of its own (shaders/timeslice.frag).
#pragma once

#include "live/style.hpp"

namespace cubism::live {

// The slice through time at one output time: output pixel p (output space)
// shows the cube at time  base + offset(p),  linear between frames, where
// offset is a tilted plane, a travelling sine wave and a radial cone
// summed, or, for slit-scan, how long ago a moving scanline passed p.
// Echoes: K moments spaced `echo_spacing` frames further back, each
// weighted by echo_decay^i (normalised), or, with echo_edges, the first
// moment whole and the others adding only the edge strength of their frame.
struct TimeField {
  double base = 0.0;                 // cube time, input frames
  glm::vec2 tilt{0.0f};              // frames per output width (x) and height (y)
  float wave_amplitude = 0.0f;       // frames
  float wave_wavelength = 1.0f;      // output widths
  float wave_angle = 0.0f;           // radians, the direction the wave runs, counter-clockwise on screen
  float wave_phase = 0.0f;           // radians
  glm::vec2 radial_centre{0.5f, 0.5f};
  float radial_slope = 0.0f;         // frames per output width from the centre
  bool slit = false;                 // slit-scan instead of the sum above
  float slit_position = 0.0f;        // where the scanline is now, 0..1 across the output
  float slit_speed = 0.01f;          // output widths a frame the scanline moves (> 0)
  int echoes = 1;                    // 1..kMaxEchoes
  float echo_spacing = 4.0f;         // frames
  float echo_decay = 0.6f;           // weight of echo i: decay^i
  bool echo_edges = false;
  static constexpr int kMaxEchoes = 8;
};

class TimesliceStyle final : public Style {
 public:
  // Draws the field: its u_pass layout is pass_of()'s.
  static constexpr PassProgram kPass{"timeslice.frag", PassStage::background};

  explicit TimesliceStyle(std::uint64_t) {}

  std::string_view name() const override { return "timeslice"; }
  std::string_view description() const override { return "Futurist time slices"; }
  void declare(ParamSet& params) override;
  // The span f reaches, before and after t (the echoes reach further back).
  StyleNeeds needs(const ParamSnapshot& params) const override;
  // The tilts (frames at the far edge), the radial slope (frames per width
  // out to the corner furthest from the centre), the slit's speed (its
  // trace reaches 1/speed frames back). The wave's amplitude reaches both
  // ways and the echoes' spacing multiplies with their count: not narrowed.
  void time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const override;
  void ingest(const VideoCube&, std::int64_t, const ParamSnapshot&) override {}
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

  // The time field slice() draws at t (for tests and needs()).
  TimeField field(double t, const ParamSnapshot& params, double input_fps) const;
  // The pass that draws `field` (kPass, the field packed as timeslice.frag reads it).
  static FullFramePass pass_of(const TimeField& field);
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
