// The camera parameters: see camera_params.hpp.
#include "live/camera_params.hpp"

namespace cubism::live {

CameraParamIds declare_camera_params(ParamSet& params) {
  CameraParamIds ids;
  ids.auto_exposure = params.add_boolean("camera.auto_exposure", true, "the camera sets its own exposure");
  ids.exposure = params.add_real("camera.exposure", 0.0, 1.0, 0.5, "", "manual exposure, of the camera's range");
  ids.gain = params.add_real("camera.gain", 0.0, 1.0, 0.5, "", "manual gain, of the camera's range (with manual exposure)");
  ids.auto_white_balance = params.add_boolean("camera.auto_white_balance", true, "the camera sets its own white balance");
  ids.white_balance = params.add_real("camera.white_balance", 2000.0, 10000.0, 4600.0, "K", "manual white balance");
  ids.auto_focus = params.add_boolean("camera.auto_focus", true, "the camera focuses itself");
  ids.focus = params.add_real("camera.focus", 0.0, 1.0, 0.0, "", "manual focus, of the camera's range");
  return ids;
}

capture::CameraControls read_camera_controls(const CameraParamIds& ids, const ParamSnapshot& s) {
  capture::CameraControls c;
  if (!ids.declared()) return c;
  c.auto_exposure = s.boolean(ids.auto_exposure);
  c.exposure = s[ids.exposure];
  c.gain = s[ids.gain];
  c.auto_white_balance = s.boolean(ids.auto_white_balance);
  c.white_balance = s[ids.white_balance];
  c.auto_focus = s.boolean(ids.auto_focus);
  c.focus = s[ids.focus];
  return c;
}

}  // namespace cubism::live
