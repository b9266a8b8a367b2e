// The arrangement by successive cuts: see arrangement.hpp.
#include "live/arrangement.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace cubism::live {
namespace {

double cross(glm::dvec2 u, glm::dvec2 v) { return u.x * v.y - u.y * v.x; }

// Shoelace area and centroid of vertices [first, first + count).
void measure(const std::vector<glm::dvec2>& v, ArrangementPolygon& p) {
  double area2 = 0.0;
  glm::dvec2 c(0.0);
  const glm::dvec2 origin = v[p.first];  // about a vertex: less cancellation far from 0
  for (std::uint32_t i = 1; i + 1 < p.count; ++i) {
    const glm::dvec2 e1 = v[p.first + i] - origin, e2 = v[p.first + i + 1] - origin;
    const double w = cross(e1, e2);
    area2 += w;
    c += w * (e1 + e2);
  }
  p.area = area2 * 0.5;
  p.centroid = area2 != 0.0 ? origin + c / (3.0 * area2) : origin;
}

}  // namespace

void arrange(const std::vector<ArrangementLine>& lines, double width, double height, Arrangement& out,
             double min_area) {
  out.vertices.clear();
  out.polygons.clear();
  out.vertices.insert(out.vertices.end(), {{0.0, 0.0}, {width, 0.0}, {width, height}, {0.0, height}});
  out.polygons.push_back({0, 4, width * height, {width * 0.5, height * 0.5}, 0});
  const double smallest = min_area * width * height;
  const double scale = std::max(width, height);
  // Vertices closer to a line than this count as on it.
  const double on_line = 1e-12 * scale;

  thread_local std::vector<glm::dvec2> left, right;
  thread_local std::vector<double> side;
  const std::size_t used = std::min<std::size_t>(lines.size(), 64);
  for (std::size_t li = 0; li < used; ++li) {
    const glm::dvec2 a = lines[li].a, direction = lines[li].b - lines[li].a;
    const double length = glm::length(direction);
    if (!(length > 0.0) || !std::isfinite(length)) continue;
    const glm::dvec2 unit = direction / length;
    const std::size_t polygons_before = out.polygons.size();
    for (std::size_t pi = 0; pi < polygons_before; ++pi) {
      const ArrangementPolygon p = out.polygons[pi];
      side.resize(p.count);
      bool any_left = false, any_right = false;
      for (std::uint32_t i = 0; i < p.count; ++i) {
        const double s = cross(unit, out.vertices[p.first + i] - a);  // > 0: left of the line
        side[i] = std::abs(s) <= on_line ? 0.0 : s;
        any_left |= side[i] > 0.0;
        any_right |= side[i] < 0.0;
      }
      if (!any_left || !any_right) continue;  // not crossed
      left.clear();
      right.clear();
      for (std::uint32_t i = 0; i < p.count; ++i) {
        const std::uint32_t j = (i + 1) % p.count;
        const glm::dvec2 vi = out.vertices[p.first + i], vj = out.vertices[p.first + j];
        if (side[i] >= 0.0) left.push_back(vi);
        if (side[i] <= 0.0) right.push_back(vi);
        if ((side[i] > 0.0 && side[j] < 0.0) || (side[i] < 0.0 && side[j] > 0.0)) {
          const glm::dvec2 x = vi + (vj - vi) * (side[i] / (side[i] - side[j]));
          left.push_back(x);
          right.push_back(x);
        }
      }
      ArrangementPolygon l{0, static_cast<std::uint32_t>(left.size()), 0.0, {}, p.sides | (1ull << li)};
      ArrangementPolygon r{0, static_cast<std::uint32_t>(right.size()), 0.0, {}, p.sides};
      if (l.count < 3 || r.count < 3) continue;
      // Measure both pieces before committing to the cut.
      const auto base = static_cast<std::uint32_t>(out.vertices.size());
      out.vertices.insert(out.vertices.end(), left.begin(), left.end());
      out.vertices.insert(out.vertices.end(), right.begin(), right.end());
      l.first = base;
      r.first = base + l.count;
      measure(out.vertices, l);
      measure(out.vertices, r);
      if (l.area <= smallest || r.area <= smallest) {  // a sliver: leave the polygon whole
        out.vertices.resize(base);
        continue;
      }
      out.polygons[pi] = l;
      out.polygons.push_back(r);
    }
  }
  // A polygon's side bits name, for each line, where its centroid lies
  // (lines that did not cut it included), so a shard keeps its name while
  // the lines move.
  for (ArrangementPolygon& p : out.polygons) {
    p.sides = 0;
    for (std::size_t li = 0; li < used; ++li) {
      const glm::dvec2 d = lines[li].b - lines[li].a;
      if (cross(d, p.centroid - lines[li].a) > 0.0) p.sides |= 1ull << li;
    }
  }
}

}  // namespace cubism::live
