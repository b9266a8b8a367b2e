// Snap to edge: see edge_snap.hpp.
#include "live/edge_snap.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace cubism::live {
namespace {

constexpr int kSamples = 64;

// Luma at pixel coordinates (x, y), bilinear; the caller keeps (x, y) inside.
double luma(const capture::PixelBuffer& frame, double x, double y) {
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, frame.width - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, frame.height - 1);
  const int x1 = std::min(x0 + 1, frame.width - 1), y1 = std::min(y0 + 1, frame.height - 1);
  const double fx = std::clamp(x - x0, 0.0, 1.0), fy = std::clamp(y - y0, 0.0, 1.0);
  auto grey = [&](int px, int py) {
    const std::uint8_t* p = frame.pixel(px, py);
    return 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
  };
  return (1 - fy) * ((1 - fx) * grey(x0, y0) + fx * grey(x1, y0)) + fy * ((1 - fx) * grey(x0, y1) + fx * grey(x1, y1));
}

}  // namespace

double contrast_across(const capture::PixelBuffer& frame, glm::dvec2 a, glm::dvec2 b) {
  if (frame.width < 3 || frame.height < 3) return 0.0;
  const glm::dvec2 size(frame.width, frame.height);
  const glm::dvec2 pa = a * size, pb = b * size;  // pixels
  const glm::dvec2 d = pb - pa;
  const double length = glm::length(d);
  if (length < 1.0) return 0.0;
  const glm::dvec2 normal(-d.y / length, d.x / length);
  double sum = 0.0;
  int count = 0;
  for (int i = 0; i < kSamples; ++i) {
    const glm::dvec2 p = pa + d * ((i + 0.5) / kSamples) - 0.5;  // pixel centres at integers
    const glm::dvec2 before = p - normal, after = p + normal;
    auto inside = [&](glm::dvec2 q) { return q.x >= 0.0 && q.y >= 0.0 && q.x <= frame.width - 1 && q.y <= frame.height - 1; };
    if (!inside(before) || !inside(after)) continue;
    sum += std::abs(luma(frame, after.x, after.y) - luma(frame, before.x, before.y));
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

LineKey snap_to_edge(const capture::PixelBuffer& frame, const LineKey& line, double reach) {
  const glm::dvec2 size(frame.width, frame.height);
  const glm::dvec2 d = (line.b - line.a) * size;
  const double length = glm::length(d);
  if (length < 1.0 || frame.width < 3) return line;
  const glm::dvec2 normal = glm::dvec2(-d.y / length, d.x / length) / size;  // one pixel, in output units
  const double most = std::max(1.0, reach * frame.width);  // pixels
  LineKey best = line;
  double best_contrast = contrast_across(frame, line.a, line.b);
  auto search = [&](glm::dvec2 a0, glm::dvec2 b0, double span, double step) {
    for (double sa = -span; sa <= span + 1e-9; sa += step)
      for (double sb = -span; sb <= span + 1e-9; sb += step) {
        const glm::dvec2 a = a0 + normal * sa, b = b0 + normal * sb;
        const double c = contrast_across(frame, a, b);
        if (c > best_contrast + 1e-9) {
          best_contrast = c;
          best.a = a;
          best.b = b;
        }
      }
  };
  search(line.a, line.b, most, 2.0);
  search(best.a, best.b, 2.0, 0.5);
  return best;
}

}  // namespace cubism::live
