// Cutting boxes of the cube by importance: see cube_split.hpp.
#include "live/cube_split.hpp"

#include <algorithm>
#include <cmath>

namespace cubism::live {

std::int64_t box_low(const CubeBox& box, int axis) { return axis == 0 ? box.x0 : axis == 1 ? box.y0 : box.t0; }
std::int64_t box_high(const CubeBox& box, int axis) { return axis == 0 ? box.x1 : axis == 1 ? box.y1 : box.t1 + 1; }

CubeBox box_below(CubeBox box, int axis, std::int64_t s) {
  if (axis == 2) box.t1 = s - 1;
  else (axis == 0 ? box.x1 : box.y1) = static_cast<int>(s);
  return box;
}

CubeBox box_from(CubeBox box, int axis, std::int64_t s) {
  if (axis == 2) box.t0 = s;
  else (axis == 0 ? box.x0 : box.y0) = static_cast<int>(s);
  return box;
}

double box_importance(const VideoCube& cube, const CubeBox& box, const CubeBox& whole, double blend) {
  if (box.x1 <= box.x0 || box.y1 <= box.y0 || box.t1 < box.t0) return 0.0;
  return std::max(0.0, cube.importance(box, whole, blend));
}

std::int64_t balanced_cut(const VideoCube& cube, const CubeBox& box, int axis, const CubeBox& whole, double blend,
                          double target, std::int64_t first, std::int64_t last) {
  auto below = [&](std::int64_t s) { return box_importance(cube, box_below(box, axis, s), whole, blend); };
  std::int64_t a = first, b = last;  // the smallest s with below(s) >= target, or last
  while (a < b) {
    const std::int64_t mid = (a + b) / 2;
    if (below(mid) < target) a = mid + 1;
    else b = mid;
  }
  if (a > first && std::abs(below(a - 1) - target) <= std::abs(below(a) - target)) --a;
  return std::clamp(a, first, last);
}

}  // namespace cubism::live
