// The transport parameters: see transport_params.hpp.
#include "live/transport_params.hpp"

namespace cubism::live {

TransportParamIds declare_transport_params(ParamSet& params) {
  TransportParamIds ids;
  ids.playing = params.add_boolean("transport.playing", true, "--transport: the clip plays (off: it holds its frame)");
  ids.speed = params.add_real("transport.speed", -2.0, 2.0, 1.0, "x",
                              "--transport: clip frames a cube frame; negative plays in reverse, 0 holds");
  ids.loop_in = params.add_real("transport.loop_in", 0.0, 1.0, 0.0, "",
                                "--transport: the loop's first frame, of the clip");
  ids.loop_out = params.add_real("transport.loop_out", 0.0, 1.0, 1.0, "",
                                 "--transport: the loop's last frame, of the clip");
  ids.scrub = params.add_real("transport.scrub", 0.0, 1.0, 0.0, "",
                              "--transport: a change moves the play position here, of the clip");
  return ids;
}

void read_transport_params(const TransportParamIds& ids, const ParamSet& params, capture::TransportRequest& into) {
  if (!ids.declared()) return;
  into.playing = params.value(ids.playing) != 0.0;
  into.speed = params.value(ids.speed);
  into.loop_in = params.value(ids.loop_in);
  into.loop_out = params.value(ids.loop_out);
}

}  // namespace cubism::live
