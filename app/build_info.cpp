#include "app/build_info.hpp"

#include <utility>

#if !defined(CUBISM_WITH_LIBCAMERA) || !defined(CUBISM_WITH_V4L2) || !defined(CUBISM_WITH_JACK) || \
    !defined(CUBISM_WITH_HID) || !defined(CUBISM_WITH_OSC)
#error "CUBISM_WITH_* (0 or 1 each) come from CMakeLists.txt"
#endif

namespace cubism::app {

std::string version_text() {
  // The optional features (CMake's CUBISM_WITH_* options) by the names the
  // libraries go by; Ableton Link is always built in.
  const std::pair<const char*, bool> features[] = {
      {"libcamera", CUBISM_WITH_LIBCAMERA}, {"v4l2", CUBISM_WITH_V4L2}, {"jack", CUBISM_WITH_JACK},
      {"hid", CUBISM_WITH_HID},             {"osc", CUBISM_WITH_OSC},   {"link", true}};
  std::string with, without;
  for (const auto& [name, built_in] : features) {
    std::string& list = built_in ? with : without;
    if (!list.empty()) list += ' ';
    list += name;
  }
  std::string text = std::string("cubism ") + CUBISM_VERSION + "\nfeatures: " + with;
  if (!without.empty()) text += "\nwithout: " + without;
  return text;
}

}  // namespace cubism::app
