// The controls whose value moves the time a style reads, and what the cube
// must hold for every part of their travel to show a different moment
// (docs/architecture.md, "Time": the usable range, the past's growth).
#pragma once

#include <string>
#include <vector>

#include "live/param_set.hpp"

namespace cubism::live {

// One control that offsets time, taken alone (every other control at rest).
struct TimeControl {
  enum class Reach {
    // A value v reaches v * frames_per_unit frames from t: ahead when
    // positive, back when negative (a tilt, a time offset).
    offset,
    // A value v > 0 reaches frames_per_unit / v frames back (a slit's trace).
    inverse_back,
    // A value v >= 0 reaches v * frames_per_unit + beyond frames ahead and as
    // far back: a window around t (voronoi's slab of seeds).
    window,
    // A value v >= 0 reaches v * frames_per_unit + beyond frames ahead and
    // none back: what ends there must be known by then (the impressionist's
    // taper to a stroke's end, mondrian's fade into the next block).
    ahead,
  };
  ParamId id = -1;
  Reach reach = Reach::offset;
  double frames_per_unit = 1.0;
  // window and ahead: frames reached beyond v * frames_per_unit (a stroke's
  // end is known a frame after its last sample). offset and inverse_back: none.
  double beyond = 0.0;
};

// The frames before t the whole of `control`'s declared range reaches (0: none).
double past_for_range(const TimeControl& control, const ParamSet& params);

// The part of `control`'s declared range that stays within `past` frames
// back and `lookahead` frames ahead of t: [lo, hi], never empty (a range
// entirely beyond the cube keeps the end nearest to it).
void usable_range(const TimeControl& control, const ParamSet& params, int past, int lookahead, double& lo, double& hi);

// Sets every control's usable range (ParamSet::set_usable_range) for a cube of `past` and `lookahead`.
void fit_usable_ranges(const std::vector<TimeControl>& controls, ParamSet& params, int past, int lookahead);

// The past a cube is given: at least `asked` (--past), grown to what
// `needed` (the styles' ranges) asks, within `memory_frames` slots of the
// cube (past + 1 + lookahead; the memory limit). `line` says what was chosen and why.
struct PastChoice {
  int past = 0;
  std::string line;
  bool cut = false;  // the limit left less than `needed`: a warning, not news
};
PastChoice choose_past(int asked, int needed, const std::string& needed_by, int lookahead, long long memory_frames,
                       const std::string& memory_limit);

}  // namespace cubism::live
