// Cubist shards: see shards.hpp.
#include "live/styles/shards.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "live/stable_random.hpp"

namespace cubism::live {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kEllipseVertices = 48;

// The distance from p to the line through a and b (same units as p).
double distance_to_line(glm::dvec2 p, glm::dvec2 a, glm::dvec2 b) {
  const glm::dvec2 d = b - a;
  const double length = glm::length(d);
  return length > 0.0 ? std::abs(d.x * (p.y - a.y) - d.y * (p.x - a.x)) / length : glm::length(p - a);
}

}  // namespace

ShardsStyle::ShardsStyle(std::uint64_t seed) : seed_(seed) {}

void ShardsStyle::declare(ParamSet& params) {
  zoom_ = params.add_real_with_variance("shards.zoom", 0.25, 4.0, 1.05, 1.0, 0.2, "x", "magnification of each shard's video about its centroid");
  time_offset_ = params.add_real_with_variance("shards.time_offset", -60.0, 10.0, 0.0, 30.0, 6.0, "frames",
                                               "where in time each shard's video comes from (past, or the look-ahead's future): "
                                               "about the shown frame, some shards ahead and some behind");
  zoom_by_distance_ = params.add_real("shards.zoom_by_distance", -4.0, 4.0, 0.0, "x/width",
                                      "zoom added per output width of a shard's distance to the focus line");
  time_by_distance_ = params.add_real("shards.time_by_distance", -60.0, 60.0, 0.0, "frames/width",
                                      "time offset added per output width of distance to the focus line");
  side_ = params.add_choice("shards.side", {"none", "left", "right"}, 0,
                             "the shards on this side of the focus line show the second stream");
  side_stream_ = params.add_choice("shards.side_stream", {"blurred", "input2"}, 0,
                                   "that stream: the video blurred, or the second input (--input2; blurred without one)");
  blur_ = params.add_real("shards.blur", 0.0, 24.0, 6.0, "px", "blur of the blurred stream, in input pixels");
  texture_ = params.add_choice("shards.texture", {"none", "paper", "border"}, 0, "second texture multiplied into each shard");
  texture_strength_ = params.add_real("shards.texture_strength", 0.0, 1.0, 0.7, "", "how strongly it multiplies in");
  outline_ = params.add_real("shards.outline", 0.0, 8.0, 1.5, "px", "dark outlines of the shards (0: none)");
  handle_line_ = params.add_integer("shards.handle_line", -1, 63, -1,
                                    "a line whose endpoint the handle moves (-1: none), for an XY pad or two knobs");
  handle_end_ = params.add_choice("shards.handle_end", {"a", "b"}, 0, "which endpoint of that line the handle moves");
  handle_x_ = params.add_real("shards.handle_x", 0.0, 1.0, 0.5, "x width", "where the handle puts the endpoint, across");
  handle_y_ = params.add_real("shards.handle_y", 0.0, 1.0, 0.5, "x height", "where the handle puts the endpoint, down");
  follow_flow_ = params.add_real("shards.follow_flow", 0.0, 1.0, 0.0, "",
                                 "lines move with the optical flow along them (strong edges count most) since their last keyframe");
  seed_param_ = params.add_seed("shards.seed", "each shard's random zoom and time offset (0: the run's --seed); a new "
                                "one redraws every shard at once", ReadAt::slice);
  zoom_spread_ = params.spec(zoom_).variance;
  time_offset_spread_ = params.spec(time_offset_).variance;
}

void ShardsStyle::time_controls(const ParamSet&, double output_aspect, std::vector<TimeControl>& out) const {
  const double diagonal = std::hypot(1.0, 1.0 / (output_aspect > 0.0 ? output_aspect : 1.0));  // output widths
  out.push_back({time_offset_, TimeControl::Reach::offset, 1.0});
  out.push_back({time_by_distance_, TimeControl::Reach::offset, diagonal});
}

StyleNeeds ShardsStyle::needs(const ParamSnapshot& params) const {
  const double offset = params[time_offset_], spread = params[time_offset_spread_];
  const double by_distance = std::abs(params[time_by_distance_]) * 1.25;  // a shard is at most a diagonal away
  StyleNeeds needs;
  needs.lookahead = static_cast<int>(std::ceil(std::max(0.0, offset + spread + by_distance)));
  needs.past = static_cast<int>(std::ceil(std::max(0.0, -(offset - spread - by_distance))));
  // The forward flow weighted by the gradient magnitude (no backward flow, no mask, no curvature).
  needs.analysis.flow_forward = needs.analysis.gradient = params.real(follow_flow_) > 0.0f;
  return needs;
}

void ShardsStyle::restart() {
  std::lock_guard lock(flow_mutex_);
  for (FlowGrid& grid : flow_) grid.frame = -1;
  std::fill(shots_.begin(), shots_.end(), -1);
}

void ShardsStyle::ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot&) {
  const FrameAnalysis& a = cube.analysis(n);
  {
    std::lock_guard lock(flow_mutex_);
    if (shots_.size() != static_cast<std::size_t>(cube.capacity())) shots_.assign(static_cast<std::size_t>(cube.capacity()), -1);
    shots_[static_cast<std::size_t>(n % cube.capacity())] = a.cut ? -n - 2 : n;
  }
  if (!a.computed.flow_forward || !a.computed.gradient || a.flow_forward.empty() || n == 0) return;
  FlowGrid grid;
  grid.frame = n;
  const FrameAnalysis& before = cube.holds(n - 1) ? cube.analysis(n - 1) : a;
  for (int cy = 0; cy < kFlowY; ++cy)
    for (int cx = 0; cx < kFlowX; ++cx) {
      // 4x4 samples a cell, each flow weighted by the gradient magnitude there (edges move, flat parts guess).
      glm::vec2 sum(0.0f);
      float weight = 0.0f;
      for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) {
          const float x = (cx + (sx + 0.5f) / 4.0f) / kFlowX * a.width - 0.5f;
          const float y = (cy + (sy + 0.5f) / 4.0f) / kFlowY * a.height - 0.5f;
          const float w = 1e-3f + (before.computed.gradient ? before.sample(before.magnitude, x, y) : 0.0f);
          sum += w * a.sample(a.flow_forward, x, y);
          weight += w;
        }
      grid.cells[static_cast<std::size_t>(cy * kFlowX + cx)] =
          sum / weight / glm::vec2(static_cast<float>(a.width), static_cast<float>(a.height));
    }
  std::lock_guard lock(flow_mutex_);
  if (flow_.size() != static_cast<std::size_t>(cube.capacity())) flow_.assign(static_cast<std::size_t>(cube.capacity()), FlowGrid{});
  flow_[static_cast<std::size_t>(n % cube.capacity())] = grid;
}

std::pair<std::int64_t, std::int64_t> ShardsStyle::shot_around(std::int64_t shown, std::int64_t from,
                                                                std::int64_t to) const {
  std::pair<std::int64_t, std::int64_t> shot{from, to};
  if (shots_.empty()) return shot;
  const auto size = static_cast<std::int64_t>(shots_.size());
  auto begins_shot = [&](std::int64_t n) { return shots_[static_cast<std::size_t>(n % size)] == -n - 2; };
  for (std::int64_t n = std::min(shown, to); n > from; --n)
    if (begins_shot(n)) {
      shot.first = n;
      break;
    }
  for (std::int64_t n = std::max(shown, from) + 1; n <= to; ++n)
    if (begins_shot(n)) {
      shot.second = n - 1;
      break;
    }
  return shot;
}

glm::vec2 ShardsStyle::flow_at(const FlowGrid& grid, glm::dvec2 p) const {
  const int cx = std::clamp(static_cast<int>(p.x * kFlowX), 0, kFlowX - 1);
  const int cy = std::clamp(static_cast<int>(p.y * kFlowY), 0, kFlowY - 1);
  return grid.cells[static_cast<std::size_t>(cy * kFlowX + cx)];
}

LineKey ShardsStyle::line_at(std::size_t i, double t, const ParamSnapshot& params, const SliceContext& context) const {
  const double local = set_.local_time(t, context.input_fps, context.beats);
  LineKey k = set_.lines[i].at(local);
  if (static_cast<int>(i) == params.integer(handle_line_)) {  // a controller holds this endpoint
    const glm::dvec2 at(params[handle_x_], params[handle_y_]);
    glm::dvec2& end = params.integer(handle_end_) == 0 ? k.a : k.b;
    const glm::dvec2& other = params.integer(handle_end_) == 0 ? k.b : k.a;
    if (glm::length(at - other) > 1e-6) end = at;
  }
  const double follow = params[follow_flow_];
  if (follow <= 0.0 || set_.unit != ShardSet::Unit::frames) return k;
  // Since the last keyframe at or before t: the line moves by the mean
  // flow at points along it, frame by frame, as far back as frames are held
  // (a keyframe older than the cube's frames: the motion of those held).
  double since = set_.lines[i].keys.front().t;
  for (const LineKey& key : set_.lines[i].keys)
    if (key.t <= local) since = key.t;
  std::lock_guard lock(flow_mutex_);
  if (flow_.empty()) return k;
  glm::dvec2 moved(0.0);
  // The keyframe's time in cube frames (the set's own time may loop).
  const auto first = static_cast<std::int64_t>(std::floor(t - (local - since))) + 1;
  const auto last = static_cast<std::int64_t>(std::floor(t));
  for (std::int64_t f = std::max(first, last - static_cast<std::int64_t>(flow_.size()) + 1); f <= last; ++f) {
    const FlowGrid& grid = flow_[static_cast<std::size_t>(f % static_cast<std::int64_t>(flow_.size()))];
    if (grid.frame != f) continue;
    glm::dvec2 sum(0.0);
    int count = 0;
    for (int j = 0; j < 8; ++j) {
      const glm::dvec2 p = k.a + (k.b - k.a) * ((j + 0.5) / 8.0) + moved;
      if (p.x < 0.0 || p.x > 1.0 || p.y < 0.0 || p.y > 1.0) continue;
      sum += glm::dvec2(flow_at(grid, p));
      ++count;
    }
    if (count > 0) moved += sum / static_cast<double>(count);
  }
  k.a += follow * moved;
  k.b += follow * moved;
  return k;
}

void ShardsStyle::slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const {
  const double aspect = context.output_height > 0 ? static_cast<double>(context.output_width) / context.output_height : 1.0;
  const double local = set_.local_time(t, context.input_fps, context.beats);
  // Lines in isotropic y-up units: u = x * aspect, v = 1 - y.
  auto to_arrangement = [&](glm::dvec2 p) { return glm::dvec2(p.x * aspect, 1.0 - p.y); };
  auto to_output = [&](glm::dvec2 q) { return glm::vec2(static_cast<float>(q.x / aspect), static_cast<float>(1.0 - q.y)); };
  lines_.clear();
  for (std::size_t i = 0; i < set_.lines.size(); ++i) {
    const LineKey k = line_at(i, t, params, context);
    lines_.push_back({to_arrangement(k.a), to_arrangement(k.b)});
  }
  arrange(lines_, aspect, 1.0, arrangement_);

  const double zoom = params[zoom_], zoom_spread = params[zoom_spread_];
  const double offset = params[time_offset_], offset_spread = params[time_offset_spread_];
  const double zoom_by_distance = params[zoom_by_distance_], time_by_distance = params[time_by_distance_];
  const int side = params.integer(side_);
  const bool side_input2 = params.integer(side_stream_) == 1 && context.second_input;
  const float blur = params.real(blur_);
  const int texture = params.integer(texture_);
  const float outline = params.real(outline_);
  const bool has_focus = set_.focus < static_cast<int>(lines_.size());
  const ArrangementLine focus = has_focus ? lines_[static_cast<std::size_t>(set_.focus)] : ArrangementLine{};
  // The shown frame's shot, within what the ring holds (and what a render
  // would have ingested: live may be a frame further): the shards' times stay in it.
  double oldest = static_cast<double>(context.oldest);
  double newest = static_cast<double>(context.newest);
  if (context.newest >= context.oldest && context.newest >= 0) {
    const auto shown = static_cast<std::int64_t>(std::floor(std::max(t, 0.0)));
    std::int64_t last = context.newest;
    if (context.lookahead >= 0) last = std::max(context.oldest, std::min(last, shown + context.lookahead));
    std::lock_guard lock(flow_mutex_);
    const auto [first, end] = shot_around(shown, std::max<std::int64_t>(context.oldest, 0), last);
    oldest = static_cast<double>(first);
    newest = static_cast<double>(end);
  }
  const std::uint64_t seed = reseeded(seed_, params.integer(seed_param_));

  // One shard: `count` vertices (arrangement units, counter-clockwise) from `first`.
  auto shard = [&](const glm::dvec2* vertices, std::size_t count, glm::dvec2 centroid, std::uint64_t name) {
    const double distance = has_focus ? distance_to_line(centroid, focus.a, focus.b) / aspect : 0.0;  // output widths
    const double z = std::max(0.05, zoom + zoom_spread * (2.0 * hash01(seed, name, 1) - 1.0) + zoom_by_distance * distance);
    // Whole frames: one frame's texture, not a mix of two (crisper, and half the reads).
    const double shift = std::round(offset + offset_spread * (2.0 * hash01(seed, name, 2) - 1.0) + time_by_distance * distance);
    Polygon& polygon = batch.polygons.emplace_back();
    polygon.first_vertex = static_cast<std::uint32_t>(batch.polygon_vertices.size());
    polygon.vertex_count = static_cast<std::uint32_t>(count);
    for (std::size_t i = 0; i < count; ++i) batch.polygon_vertices.push_back(to_output(vertices[i]));
    polygon.material = Material::video;
    polygon.anchor = to_output(centroid);
    polygon.texture.centre = polygon.anchor;
    polygon.texture.size = glm::vec2(static_cast<float>(1.0 / z));
    polygon.source_time = std::clamp(t + shift, oldest, std::max(oldest, newest));
    if (side != 0 && has_focus) {
      const glm::dvec2 d = focus.b - focus.a;
      const bool left = d.x * (centroid.y - focus.a.y) - d.y * (centroid.x - focus.a.x) > 0.0;
      if (left == (side == 1)) {
        if (side_input2) polygon.video_source = 1;
        else polygon.blur = blur;
      }
    }
    if (texture != 0) {
      polygon.overlay = texture == 1 ? Pattern::paper : Pattern::photo_border;
      polygon.overlay_strength = params.real(texture_strength_);
    }
    if (outline > 0.0f) {
      const glm::vec2 output_size(static_cast<float>(context.output_width), static_cast<float>(context.output_height));
      for (std::size_t i = 0; i < count; ++i) {
        const glm::vec2 a = to_output(vertices[i]), b = to_output(vertices[(i + 1) % count]);
        const glm::vec2 d = (b - a) * output_size;
        const float length = glm::length(d);
        if (length < 0.5f) continue;
        Sprite& edge = batch.sprites.emplace_back();
        edge.material = Material::flat;
        edge.colour = {0.06f, 0.06f, 0.06f, 1.0f};
        edge.centre = (a + b) * 0.5f;
        edge.angle = -std::atan2(d.y, d.x);  // counter-clockwise on screen; y runs down
        // A turned sprite is sized along itself, in pixels: length by width.
        edge.size = glm::vec2((length + outline) / output_size.x, outline / output_size.y);
      }
    }
  };

  for (const ArrangementPolygon& p : arrangement_.polygons)
    shard(arrangement_.vertices.data() + p.first, p.count, p.centroid, p.sides);
  // Ellipses on top, each one shard.
  thread_local std::vector<glm::dvec2> ring;
  for (std::size_t e = 0; e < set_.ellipses.size(); ++e) {
    const EllipseKey k = set_.ellipses[e].at(local);
    ring.clear();
    const double c = std::cos(k.angle * kPi / 180.0), s = std::sin(k.angle * kPi / 180.0);
    for (int i = 0; i < kEllipseVertices; ++i) {
      const double a = 2.0 * kPi * i / kEllipseVertices;
      // In arrangement units (isotropic, y up): counter-clockwise.
      const glm::dvec2 local_point(k.axes.x * aspect * std::cos(a), k.axes.y * std::sin(a));
      ring.push_back(to_arrangement(k.centre) + glm::dvec2(c * local_point.x - s * local_point.y, s * local_point.x + c * local_point.y));
    }
    shard(ring.data(), ring.size(), to_arrangement(k.centre), (1ull << 63) | e);
  }
}

}  // namespace cubism::live
