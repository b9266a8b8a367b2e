// Every parameter a file may name, declared once outside a show: what a
// preset, a control log or an installation's scene is checked against
// before any engine runs.
#pragma once

#include <memory>
#include <vector>

#include "live/param_set.hpp"
#include "live/style.hpp"

namespace cubism::live {

// Both layers' styles (layer b's under "b."), the analysis, the mix and the
// camera, in that order. The styles are made only to declare their
// controls; they are kept with the set they declared into.
struct AllParams {
  AllParams();
  ParamSet params;
  std::vector<std::unique_ptr<Style>> styles;
};

}  // namespace cubism::live
