// Mondrian: see mondrian.hpp.
#include "live/styles/mondrian.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <glm/geometric.hpp>

#include "live/colour_remap.hpp"
#include "live/cube_split.hpp"
#include "live/stable_random.hpp"

namespace cubism::live {
namespace {

// Mondrian's own colours, for the palette mode.
constexpr std::array<glm::vec3, 5> kPalette = {glm::vec3(221, 1, 0), glm::vec3(250, 201, 1), glm::vec3(34, 80, 149),
                                               glm::vec3(242, 242, 240), glm::vec3(20, 20, 20)};

// Mondrian's choice, not the nearest in RGB (greys would all turn blue):
// a dull colour is white, or black when dark; a vivid one takes the
// nearest hue of red, yellow and blue.
glm::vec3 nearest_in_palette(glm::vec3 c) {
  const float high = std::max({c.r, c.g, c.b}), low = std::min({c.r, c.g, c.b});
  const float luma = 0.299f * c.r + 0.587f * c.g + 0.114f * c.b;
  if (high <= 0.0f || (high - low) / high < 0.3f) return luma < 50.0f ? kPalette[4] : kPalette[3];
  // Hue in degrees, 0 red, 60 yellow, 240 blue.
  float hue = 0.0f;
  const float span = high - low;
  if (high == c.r) hue = 60.0f * std::fmod((c.g - c.b) / span + 6.0f, 6.0f);
  else if (high == c.g) hue = 60.0f * ((c.b - c.r) / span + 2.0f);
  else hue = 60.0f * ((c.r - c.g) / span + 4.0f);
  auto apart = [&](float to) {
    const float d = std::abs(hue - to);
    return std::min(d, 360.0f - d);
  };
  const float red = apart(0.0f), yellow = apart(55.0f), blue = apart(225.0f);
  return red <= yellow && red <= blue ? kPalette[0] : yellow <= blue ? kPalette[1] : kPalette[2];
}

class TreeBuilder {
 public:
  TreeBuilder(const VideoCube& cube, const CubeBox& whole, const MondrianStyle::TreeSettings& settings,
              std::uint64_t seed, const MondrianBlock* previous, MondrianBlock& out)
      : cube_(cube), whole_(whole), settings_(settings), seed_(seed), previous_(previous), out_(out) {}

  int node(const CubeBox& box, int count, int depth, std::uint64_t path, int previous_index) {
    const int index = static_cast<int>(out_.nodes.size());
    out_.nodes.push_back({count, -1, 0, -1, -1});
    const std::array<std::int64_t, 3> length = {box.x1 - box.x0, box.y1 - box.y0, box.t1 - box.t0 + 1};
    const bool splittable = length[0] >= 2 || length[1] >= 2 || length[2] >= 2;
    if (count <= 1 || !splittable) {
      MondrianLeaf& leaf = out_.leaves.emplace_back();
      leaf.box = box;
      leaf.order = static_cast<std::uint32_t>(out_.leaves.size() - 1);
      leaf.colour = glm::vec3(cube_.colour_sum(box) / box.volume());
      return index;
    }
    // How the leaves divide: in halves, or (jitter, upper levels) off the
    // middle at random, the split then following the counts.
    int low_count = count / 2;
    if (settings_.jitter > 0.0 && depth < 3) {
      const double share = 0.5 + settings_.jitter * 0.35 * (2.0 * hash01(seed_, path, 1) - 1.0);
      low_count = std::clamp(static_cast<int>(std::lround(count * share)), 1, count - 1);
    }
    const double total = importance(box);
    const double share = static_cast<double>(low_count) / count;

    const MondrianBlock::Node* before =
        previous_ && previous_index >= 0 ? &previous_->nodes[static_cast<std::size_t>(previous_index)] : nullptr;
    int axis = -1;
    std::int64_t position = 0;
    const int wanted_axis = choose_axis(length, depth);
    if (before && before->axis == wanted_axis) {
      // The previous block's plane, if it still balances within the
      // tolerance (whatever the counts were then: a new mondrian.cells keeps
      // every plane that still divides the leaves fairly).
      const int a = before->axis;
      const std::int64_t s = a == 2 ? whole_.t0 + before->position : before->position;
      const auto [lo, hi] = allowed(box, a);
      if (length[static_cast<std::size_t>(a)] >= 2 && s >= lo && s <= hi && total > 0.0 &&
          std::abs(importance(box_below(box, a, s)) / total - share) <= settings_.stability) {
        axis = a;
        position = s;
      }
    }
    if (axis < 0) {
      axis = wanted_axis;
      position = balance(box, axis, total * share);
    }
    MondrianBlock::Node& n = out_.nodes[static_cast<std::size_t>(index)];
    n.axis = axis;
    n.position = static_cast<int>(axis == 2 ? position - whole_.t0 : position);
    const int low_before = before && before->axis >= 0 ? before->low : -1;
    const int high_before = before && before->axis >= 0 ? before->high : -1;
    const int low = node(box_below(box, axis, position), low_count, depth + 1, path * 2, low_before);
    const int high = node(box_from(box, axis, position), count - low_count, depth + 1, path * 2 + 1, high_before);
    out_.nodes[static_cast<std::size_t>(index)].low = low;
    out_.nodes[static_cast<std::size_t>(index)].high = high;
    return index;
  }

 private:
  double importance(const CubeBox& b) const { return box_importance(cube_, b, whole_, settings_.blend); }

  // aspect > 0: the longest side, time counted at time_scale; 0: x, y, t in
  // turn by depth. Only sides of two or more can be split.
  int choose_axis(const std::array<std::int64_t, 3>& length, int depth) const {
    if (settings_.aspect > 0.0) {
      int best = -1;
      double longest = 0.0;
      for (int a = 0; a < 3; ++a) {
        const double scaled = static_cast<double>(length[static_cast<std::size_t>(a)]) * (a == 2 ? settings_.time_scale : 1.0);
        if (length[static_cast<std::size_t>(a)] >= 2 && scaled > longest) longest = scaled, best = a;
      }
      return best;
    }
    for (int k = 0; k < 3; ++k) {
      const int a = (depth + k) % 3;
      if (length[static_cast<std::size_t>(a)] >= 2) return a;
    }
    return 0;
  }

  // The positions a split may take: inside the box, and out of the outer
  // aspect/4 of the side, so children keep a share of it.
  std::pair<std::int64_t, std::int64_t> allowed(const CubeBox& box, int axis) const {
    const std::int64_t lo = box_low(box, axis), hi = box_high(box, axis);
    const auto margin = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(settings_.aspect / 4.0 * (hi - lo))));
    const std::int64_t first = std::min(lo + margin, (lo + hi) / 2), last = std::max(hi - margin, (lo + hi + 1) / 2);
    return {first, last};
  }

  // The allowed position whose low part holds `target` of the importance.
  std::int64_t balance(const CubeBox& box, int axis, double target) const {
    const auto [first, last] = allowed(box, axis);
    return balanced_cut(cube_, box, axis, whole_, settings_.blend, target, first, last);
  }

  const VideoCube& cube_;
  CubeBox whole_;
  const MondrianStyle::TreeSettings& settings_;
  std::uint64_t seed_;
  const MondrianBlock* previous_;
  MondrianBlock& out_;
};

}  // namespace

MondrianStyle::MondrianStyle(std::uint64_t seed) : seed_(seed) {}

void MondrianStyle::declare(ParamSet& params) {
  cells_ = params.add_integer("mondrian.cells", 1, 1024, 64, "cells a block is cut into (few: Mondrian; many: the picture)",
                              ReadAt::ingest);
  blend_ = params.add_real("mondrian.importance_blend", 0.0, 1.0, 0.7, "",
                           "0: cells of equal size; 1: small cells where the colour varies", ReadAt::ingest);
  aspect_ = params.add_real("mondrian.aspect", 0.0, 1.0, 0.6, "",
                            "0: cuts anywhere; 1: cells as cubical as can be (no side more than 4 / aspect times another)",
                            ReadAt::ingest);
  time_scale_ = params.add_real("mondrian.time_scale", 0.1, 50.0, 2.0, "px/frame",
                                "how long a frame counts for the aspect, in analysis pixels", ReadAt::ingest);
  stability_ = params.add_real("mondrian.stability", 0.0, 0.25, 0.05, "",
                               "a block keeps each of the last block's cuts while its balance is off by no more than this",
                               ReadAt::ingest);
  jitter_ = params.add_real("mondrian.jitter", 0.0, 1.0, 0.0, "", "the upper cuts moved off the middle at random",
                            ReadAt::ingest);
  fade_ = params.add_real("mondrian.fade", 0.0, 12.0, 4.0, "frames", "crossfade of old and new cells (blocks are L - fade/2 long)");
  line_width_ = params.add_real("mondrian.line_width", 0.0, 24.0, 4.0, "px", "black lines between cells");
  saturation_ = params.add_real("mondrian.saturation", 0.0, 3.0, 1.4, "x", "colour saturation of the cells");
  palette_ = params.add_boolean("mondrian.palette", false, "snap colours to red, yellow, blue, white and black");
  seed_param_ = params.add_seed("mondrian.seed", "the jitter's random cuts (0: the run's --seed); a new one recuts the "
                                "next block afresh, keeping none of the last block's cuts", ReadAt::ingest);
}

// A block's cells are built half a fade and a frame ahead of the output
// time (ingest: blocks are L - fade/2 long): a fade longer than 2 (L - 1)
// would fade into cells not built yet.
void MondrianStyle::time_controls(const ParamSet&, double, std::vector<TimeControl>& out) const {
  out.push_back({fade_, TimeControl::Reach::ahead, 0.5, 1.0});
}

StyleNeeds MondrianStyle::needs(const ParamSnapshot& params) const {
  StyleNeeds needs;
  needs.lookahead = static_cast<int>(std::ceil(params.real(fade_) / 2.0)) + 1;
  needs.analysis.importance = true;
  needs.analysis.colour_sums = true;
  return needs;
}

MondrianStyle::TreeSettings MondrianStyle::settings(const ParamSnapshot& params) const {
  TreeSettings s;
  s.cells = params.integer(cells_);
  s.blend = params[blend_];
  s.aspect = params[aspect_];
  s.time_scale = params[time_scale_];
  s.stability = params[stability_];
  s.jitter = params[jitter_];
  return s;
}

void MondrianStyle::restart() {
  std::lock_guard lock(mutex_);
  count_ = 0;
  next_start_ = -1;
}

void MondrianStyle::build(const VideoCube& cube, std::int64_t start, std::int64_t end, const TreeSettings& settings,
                          std::uint64_t seed, const MondrianBlock* previous, MondrianBlock& out) {
  const FrameAnalysis& a = cube.analysis(end);
  out.start = start;
  out.end = end;
  out.width = a.width;
  out.height = a.height;
  out.leaves.clear();
  out.nodes.clear();
  const CubeBox whole{0, a.width, 0, a.height, start, end};
  TreeBuilder(cube, whole, settings, seed, previous, out).node(whole, std::max(1, settings.cells), 0, 1, previous ? 0 : -1);
  std::sort(out.leaves.begin(), out.leaves.end(), [](const MondrianLeaf& x, const MondrianLeaf& y) {
    return x.box.t0 != y.box.t0 ? x.box.t0 < y.box.t0 : x.order < y.order;  // no buffer, unlike stable_sort
  });
}

void MondrianStyle::build_block(const VideoCube& cube, std::int64_t end, const TreeSettings& tree, std::uint64_t seed) {
  // A new seed recuts: the block keeps none of the last block's planes.
  const MondrianBlock* previous =
      count_ > 0 && seed == built_seed_ ? &blocks_[(first_ + count_ - 1) % blocks_.size()] : nullptr;
  build(cube, next_start_, end, tree, seed, previous, building_);
  built_seed_ = seed;
  next_start_ = end + 1;
  std::lock_guard lock(mutex_);
  if (count_ == blocks_.size()) {  // the oldest goes
    first_ = (first_ + 1) % blocks_.size();
    --count_;
  }
  std::swap(blocks_[(first_ + count_) % blocks_.size()], building_);  // vectors keep circulating, no allocation
  ++count_;
}

void MondrianStyle::ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) {
  if (next_start_ < 0 || n < next_start_) {  // a start or a catch-up
    std::lock_guard lock(mutex_);
    lookahead_ = cube.lookahead();
    capacity_ = cube.capacity();
    blocks_.resize(static_cast<std::size_t>(capacity_) + 2);  // blocks are at least a frame long
    count_ = 0;
    first_ = 0;
    next_start_ = n;
    stream_first_ = n;
  }
  cube_ = &cube;
  last_settings_ = settings(params);
  last_seed_ = reseeded(seed_, params.integer(seed_param_));
  // Blocks leave half the fade of the look-ahead, so a block's cells exist
  // when the output time comes within half a fade of its first frame.
  const int length = std::max(1, lookahead_ - static_cast<int>(std::ceil(params.real(fade_) / 2.0)));
  if (n - next_start_ + 1 >= length) build_block(cube, n, last_settings_, last_seed_);
}

void MondrianStyle::end_of_stream(std::int64_t last) {
  if (cube_ && next_start_ >= 0 && next_start_ <= last) build_block(*cube_, last, last_settings_, last_seed_);
}

std::vector<MondrianBlock> MondrianStyle::blocks() const {
  std::lock_guard lock(mutex_);
  std::vector<MondrianBlock> out;
  for (std::size_t i = 0; i < count_; ++i) out.push_back(blocks_[(first_ + i) % blocks_.size()]);
  return out;
}

void MondrianStyle::slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const {
  const float fade = params.real(fade_), half = fade / 2.0f;
  const float line = params.real(line_width_), saturation = params.real(saturation_);
  const bool palette = params.boolean(palette_);
  const float w = static_cast<float>(std::max(1, context.output_width)), h = static_cast<float>(std::max(1, context.output_height));
  const glm::vec4 black(20.0f / 255.0f, 20.0f / 255.0f, 20.0f / 255.0f, 1.0f);
  batch.background = black;

  std::lock_guard lock(mutex_);
  // A rectangle in output pixels as a flat sprite.
  auto rectangle = [&](float x0, float y0, float x1, float y1, glm::vec4 colour) {
    if (x1 <= x0 || y1 <= y0) return;
    Sprite& s = batch.sprites.emplace_back();
    s.material = Material::flat;
    s.centre = {(x0 + x1) * 0.5f / w, (y0 + y1) * 0.5f / h};
    s.size = {(x1 - x0) / w, (y1 - y0) / h};
    s.colour = colour;
  };
  std::size_t drawn = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    const MondrianBlock& block = blocks_[(first_ + i) % blocks_.size()];
    if (t >= static_cast<double>(block.end) + 1.0 + half || t < static_cast<double>(block.start) - half) continue;
    for (const MondrianLeaf& leaf : block.leaves) {
      const double t0 = static_cast<double>(leaf.box.t0), t1 = static_cast<double>(leaf.box.t1) + 1.0;
      // Fading in over [t0 - half, t0 + half], over what it replaces; covered
      // by its successor by t1 + half. The stream's first cells are there at once.
      if (t >= t1 + half || (fade <= 0.0f ? t < t0 : t < t0 - half)) continue;
      const float alpha = leaf.box.t0 == stream_first_ || fade <= 0.0f
                              ? 1.0f
                              : static_cast<float>(std::clamp((t - (t0 - half)) / fade, 0.0, 1.0));
      if (alpha <= 0.0f) continue;
      glm::vec3 colour = saturate(leaf.colour, saturation);
      if (palette) colour = nearest_in_palette(colour);
      // Whole output pixels, so neighbours share edges exactly; the cell is
      // its inset and a frame of half a line, a partition of its rectangle.
      const float aw = static_cast<float>(block.width), ah = static_cast<float>(block.height);
      const float x0 = std::round(leaf.box.x0 / aw * w), x1 = std::round(leaf.box.x1 / aw * w);
      const float y0 = std::round(leaf.box.y0 / ah * h), y1 = std::round(leaf.box.y1 / ah * h);
      const float m = std::min({line * 0.5f, (x1 - x0) * 0.5f, (y1 - y0) * 0.5f});
      const glm::vec4 frame(black.r, black.g, black.b, alpha);
      rectangle(x0 + m, y0 + m, x1 - m, y1 - m, glm::vec4(colour / 255.0f, alpha));
      if (m > 0.0f) {
        rectangle(x0, y0, x1, y0 + m, frame);
        rectangle(x0, y1 - m, x1, y1, frame);
        rectangle(x0, y0 + m, x0 + m, y1 - m, frame);
        rectangle(x1 - m, y0 + m, x1, y1 - m, frame);
      }
      ++drawn;
    }
  }
  drawn_ = drawn;
}

}  // namespace cubism::live
