// What this binary is: its version and the optional features built into it
// (CUBISM_WITH_* at configure time), as `cubism --version` prints them.
#pragma once

#include <string>

namespace cubism::app {

// "cubism 0.1.0" and a line naming the features built in.
std::string version_text();

}  // namespace cubism::app
