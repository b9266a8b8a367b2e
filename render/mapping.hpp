// Output mapping, the model (no GL): how the finished picture is laid onto
// a projector's raster. The picture's point (u, v) (0..1, y down) goes
// through the mesh warp (a grid of points, bilinear between them) into the
// corner pin's unit square, then through the corner pin (the homography of
// the unit square onto four points) into the output (0..1, y down). Edge
// blends dim the picture towards its sides (in the picture's u, v, so the
// ramp follows the content a projector pair overlaps on); masks black out
// polygons of the output (in output space, to cut around objects). Read
// from a mapping TOML (docs/formats.md, "Mapping"); render/mapping_pass.hpp
// draws it. A mapping at rest (no file) is the identity.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace cubism::render {

struct MapPoint {
  double x = 0.0, y = 0.0;
};

// A projective map of the plane, row-major 3x3: (x, y) -> (X / W, Y / W)
// with (X, Y, W) = m * (x, y, 1).
struct Homography {
  std::array<double, 9> m{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> apply_homogeneous(MapPoint p) const {
    return {m[0] * p.x + m[1] * p.y + m[2], m[3] * p.x + m[4] * p.y + m[5], m[6] * p.x + m[7] * p.y + m[8]};
  }
  MapPoint apply(MapPoint p) const {
    const auto h = apply_homogeneous(p);
    return {h[0] / h[2], h[1] / h[2]};
  }
  Homography inverse() const;  // (its adjugate: the same map up to scale)
};

// The homography taking the unit square's corners (0,0), (1,0), (1,1),
// (0,1) to `corners` in that order (Heckbert's closed form). The quad must
// be convex (check_corner_pin): then W > 0 over the whole square.
Homography square_to_quad(const std::array<MapPoint, 4>& corners);

// "" or why four corners (top-left, top-right, bottom-right, bottom-left,
// y down) make no corner pin: a quad folded, twisted or turned over, or of no area.
std::string check_corner_pin(const std::array<MapPoint, 4>& corners);

// A grid of columns x rows points (row-major, the top row first): point
// (i, j) is where the picture's (i / (columns-1), j / (rows-1)) goes in the
// corner pin's unit square. Between them, bilinear (the default), or
// `bezier`: bicubic Bezier patches whose control points are Catmull-Rom's
// (a cell's edge from P1 to P2, its neighbours P0 and P3, has the control
// points P1, P1 + (P2 - P0) / 6, P2 - (P3 - P1) / 6, P2), so the surface
// passes through every grid point, smooth across the cells (C1); beyond
// the grid's edge, a point is extended linearly (P(-1) = 2 P(0) - P(1)),
// so a straight edge stays straight and an even grid is the identity.
struct MeshWarp {
  enum class Interpolation { bilinear, bezier };
  int columns = 2, rows = 2;
  std::vector<MapPoint> points{{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  Interpolation interpolation = Interpolation::bilinear;
  MapPoint point(int column, int row) const { return points[static_cast<std::size_t>(row * columns + column)]; }
  // Point (column, row), where either may be one beyond the grid: extended linearly.
  MapPoint extended(int column, int row) const;
  MapPoint at(MapPoint uv) const;  // bilinear or bezier, as `interpolation` says
  bool identity() const;
};

enum class BlendSide { left, right, top, bottom };

// A soft edge: over `width` of the picture (0..0.5 of its width or height)
// from `side`, the light falls from 1 to 0 along Bourke's curve of `power`
// (1: a straight ramp; the curves of a side and its mirror add to 1), and
// the value drawn is that light to 1/gamma (the projector's gamma), so two
// overlapping projectors add to the light of one.
struct EdgeBlend {
  BlendSide side = BlendSide::left;
  double width = 0.1;
  double gamma = 2.2;
  double power = 2.0;
  // The light (before gamma) at t, 0 at the edge, 1 at `width` in.
  static double ramp(double t, double power);
  double factor(MapPoint uv) const;  // the value's multiplier at picture point uv
};

// A polygon of the output (0..1, y down) blacked out (`hide_inside`) or the
// only part shown (!hide_inside), its edge feathered over `feather` (of the
// output's height, centred on the edge; 0: a hard edge).
struct Mask {
  std::vector<MapPoint> points;
  double feather = 0.0;
  bool hide_inside = true;
  // The multiplier at output pixel point `px` (pixels, y down) of a
  // width x height output: 0 hidden, 1 shown.
  double factor(MapPoint px, int width, int height) const;
};

// Limits the GPU pass holds (uniform arrays): refused beyond them when read.
inline constexpr int kMaxBlends = 4, kMaxMasks = 8, kMaxMaskPoints = 64, kMaxMeshSide = 64;

struct Mapping {
  std::array<MapPoint, 4> corners{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
  MeshWarp mesh;
  std::vector<EdgeBlend> blends;
  std::vector<Mask> masks;

  Homography homography() const { return square_to_quad(corners); }
  // Picture point uv to the output (0..1, y down): the mesh, then the corner pin.
  MapPoint to_output(MapPoint uv) const { return homography().apply(mesh.at(uv)); }
  double blend_factor(MapPoint uv) const;  // the product of every blend's
  double mask_factor(MapPoint px, int width, int height) const;  // the product of every mask's
  bool identity() const;
};

// The pass's grid (render/mapping_pass.hpp): each mesh cell cut into
// tessellation x tessellation quads (fewer where a side would have more
// than kMostGridQuads: a 16x9 mesh is cut 4 x 8, the triangles' setup being
// most of a fine mesh's cost on llvmpipe, mapping_bench), each vertex (x, y) the mesh's point in
// the corner pin's square, then (u, v) its picture point; two triangles a
// quad. No GL: made on any thread (the file's watcher), uploaded on the GL thread.
inline constexpr int kMostGridQuads = 64;
struct MappingGrid {
  std::vector<float> vertices;        // x, y, u, v per vertex, row-major, the top row first
  std::vector<std::uint32_t> indices;
};
MappingGrid make_mapping_grid(const MeshWarp& mesh, int tessellation);

// Reads a mapping TOML (`[corner_pin]`, `[mesh]`, `[[blend]]`, `[[mask]]`).
// "" and `out` set, or one line "FILE:LINE:COLUMN: what is wrong" (`out`
// untouched: the caller keeps its last good mapping). `name` is what the
// messages call the file.
std::string parse_mapping(std::string_view text, std::string_view name, Mapping& out);
std::string read_mapping(const std::filesystem::path& file, Mapping& out);
// The mapping as a mapping TOML that parse_mapping reads back as it is
// (toml++'s writer: a fresh file, so comments in one it replaces are lost).
// Tables at rest (no corner pin, an even bilinear mesh) are left out.
std::string mapping_toml(const Mapping& mapping);
// Writes mapping_toml to `file` (through a temporary beside it, renamed
// over it, so a reader never sees half a file): "" or one line.
std::string write_mapping(const std::filesystem::path& file, const Mapping& mapping);

}  // namespace cubism::render
