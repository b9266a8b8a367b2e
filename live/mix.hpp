// The shared controls of the final picture (docs/architecture.md, "Names"): the
// crossfader between layer a and layer b and how they blend (`mix.*`), and
// the post controls on what comes out (`post.*`). Read by the frame loop on
// the main thread when it composes a frame (render/compositor.hpp).
#pragma once

#include "live/param_set.hpp"

namespace cubism::live {

enum class Blend { normal, add, multiply, screen, difference };

struct MixParamIds {
  ParamId crossfade = -1, blend = -1, switch_time = -1, master = -1;
  ParamId brightness = -1, contrast = -1, saturation = -1, freeze_release = -1;
};

struct MixSettings {
  float crossfade = 0.0f;  // 0: layer a, 1: layer b (blended in by `blend`)
  Blend blend = Blend::normal;
  double switch_time = 1.0;  // seconds a style switch on a layer crossfades
  float master = 1.0f;       // 0: black
  float brightness = 0.0f, contrast = 1.0f, saturation = 1.0f;
  double freeze_release = 0.0;  // seconds a freeze's release crossfades back to live time
  // True when the post controls leave the picture as it is.
  bool post_is_identity() const { return master == 1.0f && brightness == 0.0f && contrast == 1.0f && saturation == 1.0f; }
};

MixParamIds declare_mix_params(ParamSet& params);
MixSettings read_mix(const MixParamIds& ids, const ParamSnapshot& snapshot);

}  // namespace cubism::live
