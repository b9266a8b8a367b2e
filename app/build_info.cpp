#include "app/build_info.hpp"

namespace cubism::app {

std::string version_text() { return std::string("cubism ") + CUBISM_VERSION; }

}  // namespace cubism::app
