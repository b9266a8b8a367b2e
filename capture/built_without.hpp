// The one line an optional feature left out at configure time (CMake's
// CUBISM_WITH_* options) answers with, wherever it is asked for: a refused
// input, output or option says it instead of failing in its library.
#pragma once

#include <string>
#include <string_view>

namespace cubism::capture {

// "this cubism was built without libcamera (CUBISM_WITH_LIBCAMERA=OFF)".
inline std::string built_without(std::string_view library, std::string_view option) {
  return "this cubism was built without " + std::string(library) + " (" + std::string(option) + "=OFF)";
}

}  // namespace cubism::capture
