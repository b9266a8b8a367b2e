// The arrangement of lines in a rectangle: the convex polygons the lines
// cut it into (Video Cubism section 3.2.2's shards), with each polygon's
// area and centroid.
//
// Built by cutting: the rectangle is one polygon, and each line in turn
// splits every polygon it crosses in two. A cut is made only when both
// pieces keep an area above `min_area` of the rectangle's; otherwise the
// polygon stays whole. So many lines through one point, parallel or
// coincident lines, and lines through a vertex give no zero-area or
// duplicated polygon, and never a gap: the polygons always tile the
// rectangle exactly. Doubles throughout; a line is a point and a direction.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec2.hpp>

namespace cubism::live {

struct ArrangementLine {
  glm::dvec2 a{0.0}, b{1.0, 0.0};  // two points on it (a != b)
};

struct ArrangementPolygon {
  std::uint32_t first = 0, count = 0;  // into Arrangement::vertices, counter-clockwise (x right, y up)
  double area = 0.0;
  glm::dvec2 centroid{0.0};
  std::uint64_t sides = 0;  // bit i: the centroid lies left of line i (lines 0..63): a stable name for the shard
};

struct Arrangement {
  std::vector<glm::dvec2> vertices;
  std::vector<ArrangementPolygon> polygons;
};

// Cuts the rectangle [0, width] x [0, height] (y up) by `lines` into `out`
// (its vectors reused). Lines past the 64th are ignored.
void arrange(const std::vector<ArrangementLine>& lines, double width, double height, Arrangement& out,
             double min_area = 1e-9);

}  // namespace cubism::live
