// The mix and post controls: see mix.hpp.
#include "live/mix.hpp"

namespace cubism::live {

MixParamIds declare_mix_params(ParamSet& params) {
  MixParamIds ids;
  ids.crossfade = params.add_real("mix.crossfade", 0.0, 1.0, 0.0, "", "the crossfader: 0 shows layer a, 1 layer b (--style-b)");
  ids.blend = params.add_choice("mix.blend", {"normal", "add", "multiply", "screen", "difference"}, 0,
                                "how layer b comes in over layer a as the crossfader moves");
  ids.switch_time = params.add_real("mix.switch_time", 0.0, 10.0, 1.0, "s",
                                    "a style switch on a layer crossfades over this long (0: a cut)");
  ids.master = params.add_real("mix.master", 0.0, 1.0, 1.0, "", "the master fader: 0 is black");
  ids.brightness = params.add_real("post.brightness", -1.0, 1.0, 0.0, "", "added to every channel");
  ids.contrast = params.add_real("post.contrast", 0.0, 3.0, 1.0, "x", "about mid grey");
  ids.saturation = params.add_real("post.saturation", 0.0, 3.0, 1.0, "x", "0: grey, 1: as it is");
  ids.freeze_release = params.add_real("post.freeze_release", 0.0, 10.0, 0.0, "s",
                                       "releasing a freeze crossfades from the held picture back to live time over this long");
  return ids;
}

MixSettings read_mix(const MixParamIds& ids, const ParamSnapshot& s) {
  MixSettings m;
  if (ids.crossfade < 0) return m;
  m.crossfade = s.real(ids.crossfade);
  m.blend = static_cast<Blend>(s.integer(ids.blend));
  m.switch_time = s[ids.switch_time];
  m.master = s.real(ids.master);
  m.brightness = s.real(ids.brightness);
  m.contrast = s.real(ids.contrast);
  m.saturation = s.real(ids.saturation);
  m.freeze_release = s[ids.freeze_release];
  return m;
}

}  // namespace cubism::live
