// What a message echoes of what it was given, for live and the layers above
// it (render, controllers, app): the functions are capture's (capture/echo.hpp,
// the lowest layer, so that a capture message quotes as every other does).
#pragma once

#include "capture/echo.hpp"

namespace cubism::live {

using capture::escaped;
using capture::one_line;
using capture::quoted;
using capture::shortened;

}  // namespace cubism::live
