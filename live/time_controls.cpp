// The time controls' reach: see time_controls.hpp.
#include "live/time_controls.hpp"

#include <algorithm>
#include <cmath>

namespace cubism::live {

double past_for_range(const TimeControl& control, const ParamSet& params) {
  const ParamSpec& spec = params.spec(control.id);
  const double k = control.frames_per_unit;
  if (!(std::isfinite(k) && k > 0.0)) return 0.0;
  switch (control.reach) {
    case TimeControl::Reach::offset:
      return std::max(0.0, -std::min(spec.min * k, spec.max * k));
    case TimeControl::Reach::inverse_back:
      return spec.min > 0.0 ? k / spec.min : 0.0;
    case TimeControl::Reach::window:
      return std::max(0.0, spec.max * k + control.beyond);
    case TimeControl::Reach::ahead:
      return 0.0;
  }
  return 0.0;
}

void usable_range(const TimeControl& control, const ParamSet& params, int past, int lookahead, double& lo, double& hi) {
  const ParamSpec& spec = params.spec(control.id);
  lo = spec.min;
  hi = spec.max;
  const double k = control.frames_per_unit;
  if (!(std::isfinite(k) && k > 0.0)) return;
  const double back = std::max(0, past), ahead = std::max(0, lookahead);
  switch (control.reach) {
    case TimeControl::Reach::offset:
      lo = std::clamp(-back / k, spec.min, spec.max);
      hi = std::clamp(ahead / k, spec.min, spec.max);
      break;
    case TimeControl::Reach::inverse_back:
      // No past at all: only the fastest end shows anything of the trace's reach.
      lo = back > 0.0 ? std::clamp(k / back, spec.min, spec.max) : spec.max;
      break;
    case TimeControl::Reach::window:  // the nearer of the two ends of the cube bounds it
      hi = std::clamp((std::min(back, ahead) - control.beyond) / k, spec.min, spec.max);
      break;
    case TimeControl::Reach::ahead:
      hi = std::clamp((ahead - control.beyond) / k, spec.min, spec.max);
      break;
  }
}

void fit_usable_ranges(const std::vector<TimeControl>& controls, ParamSet& params, int past, int lookahead) {
  for (const TimeControl& control : controls) {
    double lo = 0.0, hi = 0.0;
    usable_range(control, params, past, lookahead, lo, hi);
    params.set_usable_range(control.id, lo, hi);
  }
}

PastChoice choose_past(int asked, int needed, const std::string& needed_by, int lookahead, long long memory_frames,
                       const std::string& memory_limit) {
  PastChoice choice;
  choice.past = asked;
  const long long most = std::max(0LL, memory_frames - 1 - std::max(0, lookahead));  // the past the limit leaves room for
  if (needed <= asked) {
    choice.line = "past: " + std::to_string(asked) + " frames (--past; " +
                  (needed > 0 ? needed_by + " needs " + std::to_string(needed) : std::string("the styles need no more")) +
                  ")";
    return choice;
  }
  if (needed <= most) {
    choice.past = needed;
    choice.line = "past: " + std::to_string(needed) + " frames, grown from --past " + std::to_string(asked) +
                  " for " + needed_by + " (" + memory_limit + " holds " + std::to_string(memory_frames) + " frames)";
    return choice;
  }
  choice.past = static_cast<int>(std::max<long long>(asked, most));
  choice.cut = true;
  choice.line = "past: " + std::to_string(choice.past) + " frames, not the " + std::to_string(needed) + " " + needed_by +
                " needs: " + memory_limit + " holds " + std::to_string(memory_frames) +
                " frames of past + 1 + look-ahead (its travel stops at what the cube holds; raise --cube-memory for more)";
  return choice;
}

}  // namespace cubism::live
