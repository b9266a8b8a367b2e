// The automatic gain that brings a level or a band onto 0..1: a peak
// follower with an instant attack and a slow exponential release. The
// reference is max(x, reference * exp(-dt / release)), never below the
// floor; the output is x / reference (so at most 1). A loud passage sets
// the scale at once; after it the scale relaxes with the release's time
// constant (default 4 s: -8.7 dB in 4 s), so a quieter song fills the
// range again within seconds. The floor (default 0.002, -54 dBFS) is the
// quietest reference there is: hiss and silence stay near 0 instead of
// being amplified into noise.
#pragma once

#include <algorithm>
#include <cmath>

namespace cubism::audio {

class AutoGain {
 public:
  // `step_s`: the time between two values (a block: 512 / rate).
  AutoGain(float release_s, float floor, float step_s)
      : decay_(release_s > 0.0f ? std::exp(-step_s / release_s) : 0.0f), floor_(floor), reference_(floor) {}
  float apply(float x) {
    reference_ = std::max({x, floor_, reference_ * decay_});
    return std::clamp(x / reference_, 0.0f, 1.0f);
  }
  float reference() const { return reference_; }
  void reset() { reference_ = floor_; }

 private:
  float decay_, floor_, reference_;
};

}  // namespace cubism::audio
