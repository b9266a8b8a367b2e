#include "live/all_params.hpp"

#include "live/camera_params.hpp"
#include "live/frame_analyser.hpp"
#include "live/mix.hpp"
#include "live/transport_params.hpp"

namespace cubism::live {

AllParams::AllParams() {
  for (const char* prefix : {"", "b."}) {
    params.set_prefix(prefix);
    for (const StyleEntry& entry : style_catalog()) {
      styles.push_back(entry.make(1));
      styles.back()->declare(params);
    }
  }
  params.set_prefix("");
  declare_analysis_params(params);
  declare_mix_params(params);
  declare_camera_params(params);
  declare_transport_params(params);
}

}  // namespace cubism::live
