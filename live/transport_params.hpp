// The `transport.*` parameters: a clip's transport under `--transport`
// (capture/clip_transport.hpp), set like any parameter (panel, MIDI, OSC,
// presets, --set) and handed by the controls to the clip's transport each
// frame. Declared on every run, so bindings and logs name them alike; without
// --transport they do nothing. Never read by a style.
#pragma once

#include "capture/clip_transport.hpp"
#include "live/param_set.hpp"

namespace cubism::live {

struct TransportParamIds {
  ParamId playing = -1, speed = -1, loop_in = -1, loop_out = -1, scrub = -1;
  bool declared() const { return playing >= 0; }
};

TransportParamIds declare_transport_params(ParamSet& params);
// The request the parameters' values make (the counted commands left as they are in `into`).
void read_transport_params(const TransportParamIds& ids, const ParamSet& params, capture::TransportRequest& into);

}  // namespace cubism::live
