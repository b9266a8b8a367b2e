// The `camera.*` parameters: a camera's picture controls (exposure, gain,
// white balance, focus), set like any parameter (panel, MIDI, OSC,
// presets) and handed by the engine's capture thread to the source.
#pragma once

#include "capture/frame_source.hpp"
#include "live/param_set.hpp"

namespace cubism::live {

struct CameraParamIds {
  ParamId auto_exposure = -1, exposure = -1, gain = -1, auto_white_balance = -1, white_balance = -1, auto_focus = -1,
          focus = -1;
  bool declared() const { return auto_exposure >= 0; }
};

CameraParamIds declare_camera_params(ParamSet& params);
capture::CameraControls read_camera_controls(const CameraParamIds& ids, const ParamSnapshot& snapshot);

}  // namespace cubism::live
