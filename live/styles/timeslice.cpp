// Futurist time slicing: see timeslice.hpp.
#include "live/styles/timeslice.hpp"

#include <algorithm>
#include <cmath>

namespace cubism::live {
namespace {

constexpr double kPi = 3.14159265358979323846;

double fract(double x) { return x - std::floor(x); }

}  // namespace

void TimesliceStyle::declare(ParamSet& params) {
  mode_ = params.add_choice("timeslice.mode", {"cut", "slit"}, 0,
                            "cut: a plane, a wave and a cone through time, summed; slit: a moving scanline's trace");
  tilt_x_ = params.add_real("timeslice.tilt_x", -60.0, 60.0, -20.0, "frames/width", "time added across the frame, left to right");
  tilt_y_ = params.add_real("timeslice.tilt_y", -60.0, 60.0, 0.0, "frames/height", "time added down the frame");
  amplitude_ = params.add_real("timeslice.amplitude", 0.0, 30.0, 0.0, "frames", "the wave's reach in time either way");
  wavelength_ = params.add_real("timeslice.wavelength", 0.05, 4.0, 0.5, "widths", "the wave's length across the frame",
                                ReadAt::slice, Curve::exponential);
  angle_ = params.add_real("timeslice.angle", -180.0, 180.0, 0.0, "deg", "the direction the wave runs");
  speed_ = params.add_real("timeslice.speed", -4.0, 4.0, 0.5, "waves/s", "how fast the wave travels");
  centre_x_ = params.add_real("timeslice.centre_x", 0.0, 1.0, 0.5, "x width", "the radial cut's centre, across");
  centre_y_ = params.add_real("timeslice.centre_y", 0.0, 1.0, 0.5, "x height", "the radial cut's centre, down");
  slope_ = params.add_real("timeslice.slope", -60.0, 60.0, 0.0, "frames/width", "time added per width from that centre");
  slit_speed_ = params.add_real("timeslice.slit_speed", 0.005, 0.5, 0.02, "widths/frame",
                                "slit: how fast the scanline crosses (its trace reaches 1/speed frames back)",
                                ReadAt::slice, Curve::exponential);
  echoes_ = params.add_integer("timeslice.echoes", 1, TimeField::kMaxEchoes, 1,
                               "multi-exposure: moments shown at once (1: just the slice)");
  echo_spacing_ = params.add_real("timeslice.echo_spacing", 1.0, 30.0, 4.0, "frames", "between one moment and the next older");
  echo_decay_ = params.add_real("timeslice.echo_decay", 0.0, 1.0, 0.6, "", "each older moment's weight, times the one before");
  echo_edges_ = params.add_boolean("timeslice.echo_edges", false, "the older moments add only their edges (chronophotography)");
}

TimeField TimesliceStyle::field(double t, const ParamSnapshot& params, double input_fps) const {
  TimeField f;
  f.base = t;
  f.slit = params.integer(mode_) == 1;
  f.tilt = {params.real(tilt_x_), params.real(tilt_y_)};
  f.wave_amplitude = params.real(amplitude_);
  f.wave_wavelength = params.real(wavelength_);
  f.wave_angle = static_cast<float>(params[angle_] * kPi / 180.0);
  // The phase from the cube time, so a render and a live run agree.
  const double seconds = t / (input_fps > 0 ? input_fps : 25.0);
  f.wave_phase = static_cast<float>(2.0 * kPi * fract(params[speed_] * seconds));
  f.radial_centre = {params.real(centre_x_), params.real(centre_y_)};
  f.radial_slope = params.real(slope_);
  f.slit_speed = params.real(slit_speed_);
  f.slit_position = static_cast<float>(fract(t * params[slit_speed_]));
  f.echoes = std::clamp(params.integer(echoes_), 1, TimeField::kMaxEchoes);
  f.echo_spacing = params.real(echo_spacing_);
  f.echo_decay = params.real(echo_decay_);
  f.echo_edges = params.boolean(echo_edges_);
  return f;
}

double TimesliceStyle::offset_at(const TimeField& f, glm::vec2 p, double aspect) {
  if (f.slit) return -fract(static_cast<double>(f.slit_position) - p.x) / f.slit_speed;
  // Isotropic, in output widths from the centre (y down).
  const double qx = p.x - 0.5, qy = (p.y - 0.5) / aspect;
  double offset = f.tilt.x * p.x + f.tilt.y * p.y;
  const double along = qx * std::cos(f.wave_angle) - qy * std::sin(f.wave_angle);
  offset += f.wave_amplitude * std::sin(2.0 * kPi * along / f.wave_wavelength - f.wave_phase);
  const double cx = f.radial_centre.x - 0.5, cy = (f.radial_centre.y - 0.5) / aspect;
  offset += f.radial_slope * std::hypot(qx - cx, qy - cy);
  return offset;
}

StyleNeeds TimesliceStyle::needs(const ParamSnapshot& params) const {
  double low = 0.0, high = 0.0;
  if (params.integer(mode_) == 1) {
    low = -1.0 / params[slit_speed_];
  } else {
    const double tx = params[tilt_x_], ty = params[tilt_y_];
    low = std::min(0.0, tx) + std::min(0.0, ty);
    high = std::max(0.0, tx) + std::max(0.0, ty);
    low -= params[amplitude_];
    high += params[amplitude_];
    // A centre inside the frame is at most a diagonal (of a 1:2 frame, the tallest assumed) from any point.
    const double reach = params[slope_] * 1.5;
    low += std::min(0.0, reach);
    high += std::max(0.0, reach);
  }
  low -= (std::clamp(params.integer(echoes_), 1, TimeField::kMaxEchoes) - 1) * params[echo_spacing_];
  StyleNeeds needs;
  needs.lookahead = static_cast<int>(std::ceil(high - 1e-9));
  needs.past = static_cast<int>(std::ceil(-low - 1e-9));
  return needs;
}

void TimesliceStyle::time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const {
  const double aspect = output_aspect > 0.0 ? output_aspect : 1.0;
  // offset_at's distance, in output widths, from the centre to the furthest corner.
  const double cx = params.value(centre_x_) - 0.5, cy = (params.value(centre_y_) - 0.5) / aspect;
  double furthest = 0.0;
  for (const double x : {-0.5, 0.5})
    for (const double y : {-0.5 / aspect, 0.5 / aspect}) furthest = std::max(furthest, std::hypot(x - cx, y - cy));
  out.push_back({tilt_x_, TimeControl::Reach::offset, 1.0});
  out.push_back({tilt_y_, TimeControl::Reach::offset, 1.0});
  if (furthest > 0.0) out.push_back({slope_, TimeControl::Reach::offset, furthest});
  out.push_back({slit_speed_, TimeControl::Reach::inverse_back, 1.0});
}

FullFramePass TimesliceStyle::pass_of(const TimeField& f) {
  FullFramePass pass;
  pass.program = &kPass;
  pass.time = f.base;
  pass.values[0] = {f.wave_amplitude, std::max(1e-3f, f.wave_wavelength), f.wave_angle, f.wave_phase};
  pass.values[1] = {f.tilt.x, f.tilt.y, f.slit_position, std::max(1e-3f, f.slit_speed)};
  pass.values[2] = {f.radial_centre.x, f.radial_centre.y, f.radial_slope, f.slit ? 1.0f : 0.0f};
  pass.values[3] = {f.echo_spacing, f.echo_decay, f.echo_edges ? 1.0f : 0.0f,
                    static_cast<float>(std::clamp(f.echoes, 1, TimeField::kMaxEchoes))};
  return pass;
}

void TimesliceStyle::slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const {
  batch.passes.push_back(pass_of(field(t, params, context.input_fps)));
}

}  // namespace cubism::live
