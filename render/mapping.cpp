// The output mapping's model and its file. See mapping.hpp.
#include "render/mapping.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

#include <toml++/toml.h>

#include "live/echo.hpp"

namespace cubism::render {

Homography square_to_quad(const std::array<MapPoint, 4>& q) {
  // Heckbert, "Fundamentals of Texture Mapping and Image Warping" (1989), 2.2.3.
  const double dx1 = q[1].x - q[2].x, dx2 = q[3].x - q[2].x, dx3 = q[0].x - q[1].x + q[2].x - q[3].x;
  const double dy1 = q[1].y - q[2].y, dy2 = q[3].y - q[2].y, dy3 = q[0].y - q[1].y + q[2].y - q[3].y;
  const double det = dx1 * dy2 - dx2 * dy1;
  const double g = det == 0.0 ? 0.0 : (dx3 * dy2 - dx2 * dy3) / det;
  const double h = det == 0.0 ? 0.0 : (dx1 * dy3 - dx3 * dy1) / det;
  Homography out;
  out.m = {q[1].x - q[0].x + g * q[1].x, q[3].x - q[0].x + h * q[3].x, q[0].x,
           q[1].y - q[0].y + g * q[1].y, q[3].y - q[0].y + h * q[3].y, q[0].y,
           g,                            h,                            1.0};
  return out;
}

Homography Homography::inverse() const {
  const auto& a = m;
  Homography out;
  out.m = {a[4] * a[8] - a[5] * a[7], a[2] * a[7] - a[1] * a[8], a[1] * a[5] - a[2] * a[4],
           a[5] * a[6] - a[3] * a[8], a[0] * a[8] - a[2] * a[6], a[2] * a[3] - a[0] * a[5],
           a[3] * a[7] - a[4] * a[6], a[1] * a[6] - a[0] * a[7], a[0] * a[4] - a[1] * a[3]};
  return out;
}

std::string check_corner_pin(const std::array<MapPoint, 4>& q) {
  // Clockwise on the screen (y down): every turn's cross product positive.
  double area = 0.0;
  for (int i = 0; i < 4; ++i) {
    const MapPoint a = q[static_cast<std::size_t>(i)], b = q[static_cast<std::size_t>((i + 1) % 4)],
                   c = q[static_cast<std::size_t>((i + 2) % 4)];
    const double cross = (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x);
    if (!(cross > 1e-9))
      return "the corners must make a convex quad, in the order top-left, top-right, bottom-right, bottom-left "
             "(clockwise on the screen)";
    area += a.x * b.y - b.x * a.y;
  }
  if (!(std::abs(area) / 2.0 > 1e-6)) return "the corners enclose no area";
  return {};
}

MapPoint MeshWarp::extended(int column, int row) const {
  auto mirror = [](MapPoint edge, MapPoint inside) { return MapPoint{2 * edge.x - inside.x, 2 * edge.y - inside.y}; };
  if (column < 0) return mirror(extended(0, row), extended(1, row));
  if (column >= columns) return mirror(extended(columns - 1, row), extended(columns - 2, row));
  if (row < 0) return mirror(extended(column, 0), extended(column, 1));
  if (row >= rows) return mirror(extended(column, rows - 1), extended(column, rows - 2));
  return point(column, row);
}

namespace {

// The cubic Bezier of Catmull-Rom's control points from p1 (t = 0) to p2 (t = 1).
MapPoint catmull_rom_bezier(MapPoint p0, MapPoint p1, MapPoint p2, MapPoint p3, double t) {
  const MapPoint b1{p1.x + (p2.x - p0.x) / 6, p1.y + (p2.y - p0.y) / 6};
  const MapPoint b2{p2.x - (p3.x - p1.x) / 6, p2.y - (p3.y - p1.y) / 6};
  const double u = 1 - t, w0 = u * u * u, w1 = 3 * u * u * t, w2 = 3 * u * t * t, w3 = t * t * t;
  return {w0 * p1.x + w1 * b1.x + w2 * b2.x + w3 * p2.x, w0 * p1.y + w1 * b1.y + w2 * b2.y + w3 * p2.y};
}

}  // namespace

MapPoint MeshWarp::at(MapPoint uv) const {
  const double s = std::clamp(uv.x, 0.0, 1.0) * (columns - 1), t = std::clamp(uv.y, 0.0, 1.0) * (rows - 1);
  const int i = std::min(static_cast<int>(s), columns - 2), j = std::min(static_cast<int>(t), rows - 2);
  const double fx = s - i, fy = t - j;
  if (interpolation == Interpolation::bezier) {
    // Along the rows (the four around the cell), then down the column of those.
    MapPoint across[4];
    for (int k = 0; k < 4; ++k)
      across[k] = catmull_rom_bezier(extended(i - 1, j - 1 + k), extended(i, j - 1 + k), extended(i + 1, j - 1 + k),
                                     extended(i + 2, j - 1 + k), fx);
    return catmull_rom_bezier(across[0], across[1], across[2], across[3], fy);
  }
  const MapPoint a = point(i, j), b = point(i + 1, j), c = point(i, j + 1), d = point(i + 1, j + 1);
  return {(1 - fy) * ((1 - fx) * a.x + fx * b.x) + fy * ((1 - fx) * c.x + fx * d.x),
          (1 - fy) * ((1 - fx) * a.y + fx * b.y) + fy * ((1 - fx) * c.y + fx * d.y)};
}

bool MeshWarp::identity() const {
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) {
      const MapPoint p = point(i, j);
      if (p.x != static_cast<double>(i) / (columns - 1) || p.y != static_cast<double>(j) / (rows - 1)) return false;
    }
  return true;
}

double EdgeBlend::ramp(double t, double power) {
  t = std::clamp(t, 0.0, 1.0);
  return t < 0.5 ? 0.5 * std::pow(2.0 * t, power) : 1.0 - 0.5 * std::pow(2.0 * (1.0 - t), power);
}

double EdgeBlend::factor(MapPoint uv) const {
  const double from_edge = side == BlendSide::left    ? uv.x
                           : side == BlendSide::right ? 1.0 - uv.x
                           : side == BlendSide::top   ? uv.y
                                                      : 1.0 - uv.y;
  if (from_edge >= width) return 1.0;
  return std::pow(ramp(from_edge / width, power), 1.0 / gamma);
}

namespace {

// Signed distance from p to the polygon's edge: negative inside (even-odd).
double signed_distance(MapPoint p, const std::vector<MapPoint>& v) {
  double d = (p.x - v[0].x) * (p.x - v[0].x) + (p.y - v[0].y) * (p.y - v[0].y);
  double sign = 1.0;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i, ++i) {
    const double ex = v[j].x - v[i].x, ey = v[j].y - v[i].y, wx = p.x - v[i].x, wy = p.y - v[i].y;
    const double along = std::clamp((wx * ex + wy * ey) / (ex * ex + ey * ey), 0.0, 1.0);
    const double bx = wx - ex * along, by = wy - ey * along;
    d = std::min(d, bx * bx + by * by);
    const bool c1 = p.y >= v[i].y, c2 = p.y < v[j].y, c3 = ex * wy > ey * wx;
    if ((c1 && c2 && c3) || (!c1 && !c2 && !c3)) sign = -sign;
  }
  return sign * std::sqrt(d);
}

}  // namespace

double Mask::factor(MapPoint px, int width, int height) const {
  std::vector<MapPoint> scaled(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) scaled[i] = {points[i].x * width, points[i].y * height};
  const double outside = signed_distance(px, scaled);  // positive outside
  const double feather_px = feather * height;
  const double shown_outside = feather_px > 0.0 ? std::clamp(0.5 + outside / feather_px, 0.0, 1.0)
                                                : (outside > 0.0 ? 1.0 : 0.0);
  return hide_inside ? shown_outside : 1.0 - shown_outside;
}

double Mapping::blend_factor(MapPoint uv) const {
  double f = 1.0;
  for (const EdgeBlend& b : blends) f *= b.factor(uv);
  return f;
}

double Mapping::mask_factor(MapPoint px, int width, int height) const {
  double f = 1.0;
  for (const Mask& m : masks) f *= m.factor(px, width, height);
  return f;
}

bool Mapping::identity() const {
  const std::array<MapPoint, 4> rest{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
  for (std::size_t i = 0; i < 4; ++i)
    if (corners[i].x != rest[i].x || corners[i].y != rest[i].y) return false;
  return mesh.identity() && blends.empty() && masks.empty();
}

MappingGrid make_mapping_grid(const MeshWarp& mesh, int tessellation) {
  tessellation = std::max(1, tessellation);
  // Each side's cells cut so that the side has at most kMostGridQuads quads (a fine mesh needs few cuts).
  auto cuts = [&](int cells) { return std::clamp(kMostGridQuads / cells, 1, tessellation); };
  const int columns = (mesh.columns - 1) * cuts(mesh.columns - 1) + 1, rows = (mesh.rows - 1) * cuts(mesh.rows - 1) + 1;
  MappingGrid grid;
  grid.vertices.reserve(static_cast<std::size_t>(columns * rows * 4));
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) {
      const MapPoint uv{static_cast<double>(i) / (columns - 1), static_cast<double>(j) / (rows - 1)};
      const MapPoint warped = mesh.at(uv);
      grid.vertices.insert(grid.vertices.end(), {static_cast<float>(warped.x), static_cast<float>(warped.y),
                                                 static_cast<float>(uv.x), static_cast<float>(uv.y)});
    }
  grid.indices.reserve(static_cast<std::size_t>((columns - 1) * (rows - 1) * 6));
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < columns; ++i) {
      const auto a = static_cast<std::uint32_t>(j * columns + i), b = a + 1,
                 c = a + static_cast<std::uint32_t>(columns), d = c + 1;
      grid.indices.insert(grid.indices.end(), {a, b, d, a, d, c});
    }
  return grid;
}

// ---- the file ----

namespace {

class Reader {
 public:
  explicit Reader(std::string_view name) : name_(name) {}

  std::string at(const toml::source_region& where, std::string_view what) const {
    return std::string(name_) + ":" + std::to_string(where.begin.line) + ":" + std::to_string(where.begin.column) +
           ": " + live::escaped(what);
  }

  std::string known_keys(const toml::table& table, std::string_view table_name,
                         std::initializer_list<std::string_view> known) const {
    for (const auto& [key, value] : table) {
      if (std::find(known.begin(), known.end(), key.str()) != known.end()) continue;
      std::string list;
      for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      return at(key.source(), std::string(table_name) + ": unknown key \"" + live::shortened(key.str()) +
                                  "\" (known: " + list + ")");
    }
    return {};
  }

  std::string number(const toml::node& node, std::string_view what, double low, double high, double& out) const {
    if (!(node.is_integer() || node.is_floating_point())) return at(node.source(), std::string(what) + ": expected a number");
    const double value = *node.value<double>();
    if (!(value >= low && value <= high)) {
      std::ostringstream text;
      text << what << ": " << value << " is outside " << low << " .. " << high;
      return at(node.source(), text.str());
    }
    out = value;
    return {};
  }

  std::string number(const toml::table& table, std::string_view table_name, std::string_view key, double low,
                     double high, double& out) const {
    const toml::node* node = table.get(key);
    if (!node) return {};
    return number(*node, std::string(table_name) + "." + std::string(key), low, high, out);
  }

  // [[x, y], ...]: at least `fewest` points (exactly `fewest` when `exact`), each coordinate in low .. high.
  std::string points(const toml::node& node, std::string_view what, std::size_t fewest, bool exact,
                     std::size_t most, double low, double high, std::vector<MapPoint>& out) const {
    const toml::array* list = node.as_array();
    if (!list) return at(node.source(), std::string(what) + ": expected a list of [x, y] points");
    if (exact ? list->size() != fewest : (list->size() < fewest || list->size() > most))
      return at(node.source(), std::string(what) + ": " + std::to_string(list->size()) + " points, expected " +
                                   (exact ? std::to_string(fewest)
                                          : std::to_string(fewest) + " to " + std::to_string(most)));
    out.clear();
    for (const toml::node& item : *list) {
      const toml::array* pair = item.as_array();
      if (!pair || pair->size() != 2) return at(item.source(), std::string(what) + ": expected a point [x, y]");
      MapPoint p;
      if (std::string e = number(*pair->get(0), what, low, high, p.x); !e.empty()) return e;
      if (std::string e = number(*pair->get(1), what, low, high, p.y); !e.empty()) return e;
      out.push_back(p);
    }
    return {};
  }

  const toml::table* table(const toml::table& root, std::string_view key, std::string& error) const {
    const toml::node* node = root.get(key);
    if (!node) return nullptr;
    if (!node->is_table()) error = at(node->source(), std::string(key) + ": expected a table [" + std::string(key) + "]");
    return node->as_table();
  }

  // [[key]]: each a table.
  std::string tables(const toml::table& root, std::string_view key, std::vector<const toml::table*>& out) const {
    const toml::node* node = root.get(key);
    if (!node) return {};
    const toml::array* list = node->as_array();
    if (!list) return at(node->source(), std::string(key) + ": expected tables [[" + std::string(key) + "]]");
    for (const toml::node& item : *list) {
      if (!item.is_table()) return at(item.source(), std::string(key) + ": expected tables [[" + std::string(key) + "]]");
      out.push_back(item.as_table());
    }
    return {};
  }

 private:
  std::string_view name_;
};

std::string read_corner_pin(const Reader& r, const toml::table& table, Mapping& m) {
  if (std::string e = r.known_keys(table, "corner_pin", {"corners"}); !e.empty()) return e;
  const toml::node* corners = table.get("corners");
  if (!corners) return r.at(table.source(), "corner_pin: no corners = [[x, y], [x, y], [x, y], [x, y]]");
  std::vector<MapPoint> points;
  if (std::string e = r.points(*corners, "corner_pin.corners", 4, true, 4, -4.0, 5.0, points); !e.empty()) return e;
  std::copy(points.begin(), points.end(), m.corners.begin());
  if (std::string e = check_corner_pin(m.corners); !e.empty()) return r.at(corners->source(), "corner_pin.corners: " + e);
  return {};
}

std::string read_mesh(const Reader& r, const toml::table& table, Mapping& m) {
  if (std::string e = r.known_keys(table, "mesh", {"columns", "rows", "points", "interpolation"}); !e.empty()) return e;
  if (const toml::node* how = table.get("interpolation")) {
    const std::optional<std::string> name = how->value<std::string>();
    if (!how->is_string() || (*name != "bilinear" && *name != "bezier"))
      return r.at(how->source(), "mesh.interpolation: expected \"bilinear\" or \"bezier\"");
    m.mesh.interpolation = *name == "bezier" ? MeshWarp::Interpolation::bezier : MeshWarp::Interpolation::bilinear;
  }
  double columns = 2, rows = 2;
  if (std::string e = r.number(table, "mesh", "columns", 2, kMaxMeshSide, columns); !e.empty()) return e;
  if (std::string e = r.number(table, "mesh", "rows", 2, kMaxMeshSide, rows); !e.empty()) return e;
  for (const char* key : {"columns", "rows"})
    if (const toml::node* n = table.get(key); n && !n->is_integer())
      return r.at(n->source(), std::string("mesh.") + key + ": expected a whole number");
  m.mesh.columns = static_cast<int>(columns);
  m.mesh.rows = static_cast<int>(rows);
  const toml::node* points = table.get("points");
  if (!points) return r.at(table.source(), "mesh: no points = [[x, y], ...] (columns x rows, the top row first)");
  const auto count = static_cast<std::size_t>(m.mesh.columns * m.mesh.rows);
  return r.points(*points, "mesh.points (columns x rows)", count, true, count, -4.0, 5.0, m.mesh.points);
}

std::string read_blend(const Reader& r, const toml::table& table, Mapping& m) {
  if (std::string e = r.known_keys(table, "blend", {"side", "width", "gamma", "power"}); !e.empty()) return e;
  if (m.blends.size() == static_cast<std::size_t>(kMaxBlends))
    return r.at(table.source(), "blend: more than " + std::to_string(kMaxBlends) + " blends");
  EdgeBlend b;
  const toml::node* side = table.get("side");
  if (!side) return r.at(table.source(), "blend: no side = \"left\", \"right\", \"top\" or \"bottom\"");
  const std::optional<std::string> name = side->value<std::string>();
  if (!side->is_string() || (*name != "left" && *name != "right" && *name != "top" && *name != "bottom"))
    return r.at(side->source(), "blend.side: expected \"left\", \"right\", \"top\" or \"bottom\"");
  b.side = *name == "left" ? BlendSide::left : *name == "right" ? BlendSide::right : *name == "top" ? BlendSide::top
                                                                                                     : BlendSide::bottom;
  if (!table.get("width")) return r.at(table.source(), "blend: no width (0..0.5 of the picture)");
  if (std::string e = r.number(table, "blend", "width", 0.001, 0.5, b.width); !e.empty()) return e;
  if (std::string e = r.number(table, "blend", "gamma", 0.5, 4.0, b.gamma); !e.empty()) return e;
  if (std::string e = r.number(table, "blend", "power", 1.0, 8.0, b.power); !e.empty()) return e;
  m.blends.push_back(b);
  return {};
}

std::string read_mask(const Reader& r, const toml::table& table, Mapping& m, int& points_used) {
  if (std::string e = r.known_keys(table, "mask", {"points", "feather", "hide"}); !e.empty()) return e;
  if (m.masks.size() == static_cast<std::size_t>(kMaxMasks))
    return r.at(table.source(), "mask: more than " + std::to_string(kMaxMasks) + " masks");
  Mask mask;
  const toml::node* points = table.get("points");
  if (!points) return r.at(table.source(), "mask: no points = [[x, y], ...] (at least 3)");
  if (std::string e = r.points(*points, "mask.points", 3, false, static_cast<std::size_t>(kMaxMaskPoints - points_used),
                               -4.0, 5.0, mask.points);
      !e.empty())
    return e;
  points_used += static_cast<int>(mask.points.size());
  if (std::string e = r.number(table, "mask", "feather", 0.0, 0.5, mask.feather); !e.empty()) return e;
  if (const toml::node* hide = table.get("hide")) {
    const std::optional<std::string> what = hide->value<std::string>();
    if (!hide->is_string() || (*what != "inside" && *what != "outside"))
      return r.at(hide->source(), "mask.hide: expected \"inside\" or \"outside\"");
    mask.hide_inside = *what == "inside";
  }
  m.masks.push_back(std::move(mask));
  return {};
}

}  // namespace

std::string parse_mapping(std::string_view text, std::string_view name, Mapping& out) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    std::string_view what = e.description();
    if (!what.empty() && what.front() == '[')
      if (const std::size_t close = what.find("] "); close != std::string_view::npos) what.remove_prefix(close + 2);
    return Reader(name).at(e.source(), live::shortened(what));
  }
  const Reader r(name);
  if (std::string e = r.known_keys(root, "the mapping", {"corner_pin", "mesh", "blend", "mask"}); !e.empty()) return e;
  Mapping m;
  std::string error;
  if (const toml::table* t = r.table(root, "corner_pin", error); t) error = read_corner_pin(r, *t, m);
  if (!error.empty()) return error;
  if (const toml::table* t = r.table(root, "mesh", error); t) error = read_mesh(r, *t, m);
  if (!error.empty()) return error;
  std::vector<const toml::table*> list;
  if (std::string e = r.tables(root, "blend", list); !e.empty()) return e;
  for (const toml::table* t : list)
    if (std::string e = read_blend(r, *t, m); !e.empty()) return e;
  list.clear();
  if (std::string e = r.tables(root, "mask", list); !e.empty()) return e;
  int points_used = 0;
  for (const toml::table* t : list)
    if (std::string e = read_mask(r, *t, m, points_used); !e.empty()) return e;
  out = std::move(m);
  return {};
}

std::string read_mapping(const std::filesystem::path& file, Mapping& out) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return file.string() + ": cannot read the mapping (no such file, or no permission)";
  std::ostringstream text;
  text << in.rdbuf();
  return parse_mapping(text.str(), file.string(), out);
}

namespace {

toml::array point_list(const std::vector<MapPoint>& points) {
  toml::array list;
  for (const MapPoint& p : points) list.push_back(toml::array{p.x, p.y});
  return list;
}

}  // namespace

std::string mapping_toml(const Mapping& m) {
  toml::table root;
  const Mapping rest;
  bool pinned = false;
  for (std::size_t i = 0; i < 4; ++i) pinned = pinned || m.corners[i].x != rest.corners[i].x || m.corners[i].y != rest.corners[i].y;
  if (pinned)
    root.insert("corner_pin", toml::table{{"corners", point_list({m.corners.begin(), m.corners.end()})}});
  if (!m.mesh.identity() || m.mesh.columns != 2 || m.mesh.rows != 2 ||
      m.mesh.interpolation != MeshWarp::Interpolation::bilinear) {
    toml::table mesh{{"columns", m.mesh.columns}, {"rows", m.mesh.rows}};
    if (m.mesh.interpolation == MeshWarp::Interpolation::bezier) mesh.insert("interpolation", "bezier");
    mesh.insert("points", point_list(m.mesh.points));
    root.insert("mesh", std::move(mesh));
  }
  constexpr const char* kSides[] = {"left", "right", "top", "bottom"};
  if (!m.blends.empty()) {
    toml::array blends;
    for (const EdgeBlend& b : m.blends)
      blends.push_back(toml::table{{"side", kSides[static_cast<int>(b.side)]}, {"width", b.width}, {"gamma", b.gamma},
                                   {"power", b.power}});
    root.insert("blend", std::move(blends));
  }
  if (!m.masks.empty()) {
    toml::array masks;
    for (const Mask& mask : m.masks)
      masks.push_back(toml::table{{"points", point_list(mask.points)}, {"feather", mask.feather},
                                  {"hide", mask.hide_inside ? "inside" : "outside"}});
    root.insert("mask", std::move(masks));
  }
  std::ostringstream text;
  text << "# An output mapping (docs/formats.md, \"Output mapping\"), saved by the mapping editor.\n" << root << "\n";
  return text.str();
}

std::string write_mapping(const std::filesystem::path& file, const Mapping& mapping) {
  std::filesystem::path temporary = file;
  temporary += ".saving";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << mapping_toml(mapping);
    out.close();
    if (!out) return file.string() + ": cannot write the mapping (no such folder, or no permission)";
  }
  std::error_code error;
  std::filesystem::rename(temporary, file, error);
  if (error) {
    const std::string why = error.message();
    std::filesystem::remove(temporary, error);
    return file.string() + ": cannot write the mapping (" + why + ")";
  }
  return {};
}

}  // namespace cubism::render
