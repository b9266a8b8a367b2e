// Cutting boxes of the cube by importance: what the styles that divide the
// cube share (the Voronoi strata, the Mondrian kd-tree). Axis 0 is x, 1 is
// y (analysis pixels), 2 is t (frames).
#pragma once

#include <cstdint>

#include "live/video_cube.hpp"

namespace cubism::live {

// The box's first position along `axis`, and one past its last.
std::int64_t box_low(const CubeBox& box, int axis);
std::int64_t box_high(const CubeBox& box, int axis);
// The part of the box before position s along `axis`, and the part from it.
CubeBox box_below(CubeBox box, int axis, std::int64_t s);
CubeBox box_from(CubeBox box, int axis, std::int64_t s);
// The blended importance of `box` within `whole` (VideoCube::importance),
// never negative; 0 for an empty box.
double box_importance(const VideoCube& cube, const CubeBox& box, const CubeBox& whole, double blend);
// The cut in [first, last] along `axis` whose part below holds `target`
// of the importance, as near as a whole step allows (a binary search on
// the summed-area table).
std::int64_t balanced_cut(const VideoCube& cube, const CubeBox& box, int axis, const CubeBox& whole, double blend,
                          double target, std::int64_t first, std::int64_t last);

}  // namespace cubism::live
