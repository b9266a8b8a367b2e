// Mondrian: see mondrian.hpp.
#include "live/styles/mondrian.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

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


// The positions a split of [lo, hi) may take: out of the outer aspect/4 of
// the side, so children keep a share of it.
std::pair<std::int64_t, std::int64_t> allowed(std::int64_t lo, std::int64_t hi, double aspect) {
  const auto margin = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(aspect / 4.0 * (hi - lo))));
  const std::int64_t first = std::min(lo + margin, (lo + hi) / 2), last = std::max(hi - margin, (lo + hi + 1) / 2);
  return {first, last};
}

// aspect > 0: the longer side; 0: x and y in turn by depth. Only sides of
// two or more can be split; -1 when neither can.
int choose_axis(int width, int height, int depth, double aspect) {
  if (width < 2 && height < 2) return -1;
  if (width < 2) return 1;
  if (height < 2) return 0;
  if (aspect > 0.0) return height > width ? 1 : 0;
  return depth % 2;
}

// Where to cut `box` (one frame's rectangle over the window's frames) on
// `axis` so the part below holds `share` of its importance.
std::int64_t balanced(const VideoCube& cube, const CubeBox& box, int axis, const CubeBox& whole, double blend,
                      double aspect, double share) {
  const auto [first, last] = allowed(box_low(box, axis), box_high(box, axis), aspect);
  const double total = box_importance(cube, box, whole, blend);
  return balanced_cut(cube, box, axis, whole, blend, total * share, first, last);
}

// The analysis frames the importance is weighed over at n: the last
// kWindow, within the shot and the summed-area tables.
CubeBox window(const VideoCube& cube, std::int64_t n, std::int64_t shot_start, int width, int height) {
  std::int64_t first = std::max<std::int64_t>(n - MondrianStyle::kWindow + 1, shot_start);
  if (cube.sums_oldest() >= 0) first = std::max(first, cube.sums_oldest());
  return {0, width, 0, height, std::min(first, n), n};
}

void partition_node(const VideoCube& cube, const CubeBox& box, const CubeBox& whole, int count, int depth,
                    std::uint64_t path, const MondrianStyle::TreeSettings& s, std::uint64_t seed,
                    std::vector<CubeBox>& out) {
  const int axis = count > 1 ? choose_axis(box.x1 - box.x0, box.y1 - box.y0, depth, s.aspect) : -1;
  if (axis < 0) {
    out.push_back(box);
    return;
  }
  int low_count = count / 2;
  if (s.jitter > 0.0 && depth < 3) {
    const double share = 0.5 + s.jitter * 0.35 * (2.0 * hash01(seed, path, 1) - 1.0);
    low_count = std::clamp(static_cast<int>(std::lround(count * share)), 1, count - 1);
  }
  const std::int64_t at = balanced(cube, box, axis, whole, s.blend, s.aspect, static_cast<double>(low_count) / count);
  partition_node(cube, box_below(box, axis, at), whole, low_count, depth + 1, path * 2, s, seed, out);
  partition_node(cube, box_from(box, axis, at), whole, count - low_count, depth + 1, path * 2 + 1, s, seed, out);
}

}  // namespace

MondrianStyle::MondrianStyle(std::uint64_t seed) : seed_(seed) {}

void MondrianStyle::declare(ParamSet& params) {
  cell_count_ = params.add_integer("mondrian.cells", 1, 1024, 64, "cells the frame is cut into (few: Mondrian; many: the picture)",
                              ReadAt::ingest);
  blend_ = params.add_real("mondrian.importance_blend", 0.0, 1.0, 0.7, "",
                           "0: cells of equal size; 1: small cells where the colour varies", ReadAt::ingest);
  aspect_ = params.add_real("mondrian.aspect", 0.0, 1.0, 0.6, "",
                            "0: cuts anywhere; 1: cells as cubical as can be (no side, a life included, more than 4 / aspect "
                            "times another)",
                            ReadAt::ingest);
  time_scale_ = params.add_real("mondrian.time_scale", 0.1, 50.0, 2.0, "px/frame",
                                "how long a frame of a cell's life counts for the aspect, in analysis pixels", ReadAt::ingest);
  stability_ = params.add_real("mondrian.stability", 0.0, 1.0, 0.3, "",
                               "a cell lives while its share of the importance is off its target by no more than this",
                               ReadAt::ingest);
  jitter_ = params.add_real("mondrian.jitter", 0.0, 1.0, 0.0, "", "a fresh tree's upper cuts moved off the middle at random",
                            ReadAt::ingest);
  fade_ = params.add_real("mondrian.fade", 0.0, 12.0, 4.0, "frames", "crossfade of a cell into the cells it replaces");
  line_width_ = params.add_real("mondrian.line_width", 0.0, 24.0, 4.0, "px", "black lines between cells");
  saturation_ = params.add_real("mondrian.saturation", 0.0, 3.0, 1.4, "x", "colour saturation of the cells");
  palette_ = params.add_boolean("mondrian.palette", false, "snap colours to red, yellow, blue, white and black");
  colour_ = params.add_choice("mondrian.colour", {"mean", "follow"}, 1,
                              "mean: a cell's mean colour over its box; follow (default): the video's mean within it at the time");
  seed_param_ = params.add_seed("mondrian.seed", "the jitter's random cuts (0: the run's --seed); a new one crossfades to "
                                "a fresh tree",
                                ReadAt::ingest);
}

// A new cell is made at its first frame, ingested L frames before it shows,
// and fades in from half a fade before it: a fade longer than 2 (L - 1)
// would begin before it is made.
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
  s.cells = std::max(1, params.integer(cell_count_));
  s.blend = params[blend_];
  s.aspect = params[aspect_];
  s.time_scale = params[time_scale_];
  s.stability = params[stability_];
  s.jitter = params[jitter_];
  return s;
}

void MondrianStyle::partition(const VideoCube& cube, std::int64_t first, std::int64_t last, const TreeSettings& settings,
                              std::uint64_t seed, std::vector<CubeBox>& out) {
  const FrameAnalysis& a = cube.analysis(last);
  out.clear();
  const CubeBox whole{0, a.width, 0, a.height, first, last};
  partition_node(cube, whole, whole, std::max(1, settings.cells), 0, 1, settings, seed, out);
}

void MondrianStyle::clear_locked() {
  free_cells_.clear();
  for (int i = static_cast<int>(cells_.size()) - 1; i >= 0; --i) free_cells_.push_back(i);
  order_.clear();
  free_nodes_.clear();
  for (int i = static_cast<int>(nodes_.size()) - 1; i >= 0; --i) {
    nodes_[static_cast<std::size_t>(i)].used = false;
    free_nodes_.push_back(i);
  }
  root_ = -1;
  last_ = -1;
}

void MondrianStyle::restart() {
  std::lock_guard lock(mutex_);
  clear_locked();
}

namespace {

// A slot of `pool`: the last one `free` holds, else a new one at its end.
template <typename T>
int take_slot(std::vector<T>& pool, std::vector<int>& free) {
  if (free.empty()) {
    pool.emplace_back();
    return static_cast<int>(pool.size()) - 1;
  }
  const int slot = free.back();
  free.pop_back();
  return slot;
}

}  // namespace

int MondrianStyle::new_node(int x0, int x1, int y0, int y1, int parent, int depth) {
  const int index = take_slot(nodes_, free_nodes_);
  Node& node = nodes_[static_cast<std::size_t>(index)];
  node = Node{};
  node.used = true;
  node.x0 = x0, node.x1 = x1, node.y0 = y0, node.y1 = y1;
  node.parent = parent;
  node.depth = depth;
  return index;
}

void MondrianStyle::free_node(int node) {
  nodes_[static_cast<std::size_t>(node)].used = false;
  free_nodes_.push_back(node);
}

int MondrianStyle::begin_cell(int node, std::int64_t n, bool hard) {
  const int slot = take_slot(cells_, free_cells_);
  MondrianCell& cell = cells_[static_cast<std::size_t>(slot)];
  Node& at = nodes_[static_cast<std::size_t>(node)];
  cell.box = {at.x0, at.x1, at.y0, at.y1, n, MondrianCell::kOpen};
  cell.width = width_;
  cell.height = height_;
  cell.id = next_id_++;
  cell.hard_start = hard;
  cell.shot_end = MondrianCell::kOpen;
  cell.sum = glm::dvec3(0);
  if (cell.colours.size() != static_cast<std::size_t>(history_)) cell.colours.resize(static_cast<std::size_t>(history_));
  for (MondrianCell::Colours& c : cell.colours) c.frame = -1;
  at.cell = slot;
  order_.push_back(slot);  // ids rise: order_ stays in creation order
  return slot;
}

void MondrianStyle::end_cell(int node, std::int64_t n, bool hard) {
  Node& at = nodes_[static_cast<std::size_t>(node)];
  if (at.cell < 0) return;
  MondrianCell& cell = cells_[static_cast<std::size_t>(at.cell)];
  cell.box.t1 = n - 1;
  if (hard) cell.shot_end = n;
  at.cell = -1;
}

// Splits leaf `node` in two at its balance and begins their cells.
void MondrianStyle::split_node(const VideoCube& cube, int node, std::int64_t n, const CubeBox& whole,
                               const TreeSettings& tree) {
  const Node at = nodes_[static_cast<std::size_t>(node)];
  const int axis = choose_axis(at.x1 - at.x0, at.y1 - at.y0, at.depth, tree.aspect);
  if (axis < 0) return;
  const CubeBox box{at.x0, at.x1, at.y0, at.y1, whole.t0, whole.t1};
  const std::int64_t s = balanced(cube, box, axis, whole, tree.blend, tree.aspect, 0.5);
  const CubeBox low = box_below(box, axis, s), high = box_from(box, axis, s);
  end_cell(node, n, false);
  const int a = new_node(low.x0, low.x1, low.y0, low.y1, node, at.depth + 1);
  const int b = new_node(high.x0, high.x1, high.y0, high.y1, node, at.depth + 1);
  nodes_[static_cast<std::size_t>(node)].low = a;
  nodes_[static_cast<std::size_t>(node)].high = b;
  begin_cell(a, n, false);
  begin_cell(b, n, false);
}

void MondrianStyle::fresh_tree(const VideoCube& cube, std::int64_t n, const TreeSettings& tree, std::uint64_t seed,
                               bool hard) {
  // Every live cell ends; the nodes go. At a cut, every cell of the old
  // shot, fading out or not, is gone from n.
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (nodes_[i].used && nodes_[i].cell >= 0) end_cell(static_cast<int>(i), n, hard);
  if (hard)
    for (int slot : order_) cells_[static_cast<std::size_t>(slot)].shot_end = n;
  free_nodes_.clear();
  for (int i = static_cast<int>(nodes_.size()) - 1; i >= 0; --i) {
    nodes_[static_cast<std::size_t>(i)].used = false;
    free_nodes_.push_back(i);
  }
  // A fresh partition: partition()'s recursion, made into nodes and cells.
  const CubeBox whole = window(cube, n, shot_start_, width_, height_);
  auto grow = [&](auto& self, const CubeBox& box, int count, int depth, std::uint64_t path, int parent) -> int {
    const int node = new_node(box.x0, box.x1, box.y0, box.y1, parent, depth);
    const int axis = count > 1 ? choose_axis(box.x1 - box.x0, box.y1 - box.y0, depth, tree.aspect) : -1;
    if (axis < 0) {
      begin_cell(node, n, hard);
      return node;
    }
    int low_count = count / 2;
    if (tree.jitter > 0.0 && depth < 3) {
      const double share = 0.5 + tree.jitter * 0.35 * (2.0 * hash01(seed, path, 1) - 1.0);
      low_count = std::clamp(static_cast<int>(std::lround(count * share)), 1, count - 1);
    }
    const std::int64_t at =
        balanced(cube, box, axis, whole, tree.blend, tree.aspect, static_cast<double>(low_count) / count);
    const int low = self(self, box_below(box, axis, at), low_count, depth + 1, path * 2, node);
    const int high = self(self, box_from(box, axis, at), count - low_count, depth + 1, path * 2 + 1, node);
    nodes_[static_cast<std::size_t>(node)].low = low;
    nodes_[static_cast<std::size_t>(node)].high = high;
    return node;
  };
  root_ = grow(grow, whole, tree.cells, 0, 1, -1);
}

int MondrianStyle::leaf_count() const {
  int count = 0;
  for (const Node& node : nodes_) count += node.used && node.low < 0;
  return count;
}

void MondrianStyle::evolve(const VideoCube& cube, std::int64_t n, const TreeSettings& tree, double fade) {
  const CubeBox whole = window(cube, n, shot_start_, width_, height_);
  const double target = 1.0 / tree.cells, h = tree.stability;
  const int leaves = leaf_count();
  const std::int64_t min_life = std::max<std::int64_t>(2, static_cast<std::int64_t>(std::ceil(fade)) + 1);
  auto young = [&](int node) {
    const int cell = nodes_[static_cast<std::size_t>(node)].cell;
    return cell >= 0 && n - cells_[static_cast<std::size_t>(cell)].box.t0 < min_life;
  };
  for (Node& node : nodes_) {
    node.touched = false;
    if (node.used && node.low < 0)
      node.share = box_importance(cube, {node.x0, node.x1, node.y0, node.y1, whole.t0, whole.t1}, whole, tree.blend);
  }
  // The changes wanted, most urgent first. A leaf's share r (1: its
  // target) is kept within about a factor of two around 1, centred in
  // proportion: a leaf over sqrt(2) (1 + h) splits, two leaves under
  // sqrt(2) (1 - h) together merge (so neither undoes the other); siblings
  // off balance by more than h move their cut. Towards the cell count, a
  // leaf over its target may split and two under it may merge; these come
  // first while the count is off by more than a tenth, after the others
  // while it is near. Renewals come last.
  const double split_at = std::sqrt(2.0) * (1.0 + h), merge_at = std::sqrt(2.0) * (1.0 - h);
  const bool far_under = leaves * 10 < tree.cells * 9, far_over = leaves * 10 > tree.cells * 11;
  const double towards = far_under || far_over ? 3.0 : 1.0;
  changes_.clear();
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const Node& node = nodes_[i];
    if (!node.used) continue;
    const int index = static_cast<int>(i);
    if (node.low < 0) {
      if (young(index)) continue;
      const double r = node.share / target;
      const bool splittable = choose_axis(node.x1 - node.x0, node.y1 - node.y0, node.depth, tree.aspect) >= 0;
      if (splittable && r > split_at && !far_over) changes_.push_back({index, 0, 2.0 + std::min(0.99, r - split_at)});
      else if (splittable && leaves < tree.cells && r > std::max(1.0, merge_at))
        changes_.push_back({index, 0, towards + std::min(0.99, r - 1.0)});
      else if (tree.aspect > 0.0) {
        // The longest life the aspect allows: 4 / aspect times the shorter side, in frames.
        const double side = std::min(node.x1 - node.x0, node.y1 - node.y0);
        const double longest = std::max(2.0 * static_cast<double>(min_life), 4.0 / tree.aspect * side / tree.time_scale);
        const double life = static_cast<double>(n - cells_[static_cast<std::size_t>(node.cell)].box.t0 + 1);
        if (life > longest) changes_.push_back({index, 3, std::min(0.99, life / longest - 1.0)});
      }
      continue;
    }
    const Node& low = nodes_[static_cast<std::size_t>(node.low)];
    const Node& high = nodes_[static_cast<std::size_t>(node.high)];
    if (low.low >= 0 || high.low >= 0 || young(node.low) || young(node.high)) continue;
    const double rl = low.share / target, rh = high.share / target, sum = rl + rh;
    if (sum < merge_at && !far_under) changes_.push_back({index, 1, 2.0 + std::min(0.99, merge_at - sum)});
    else if (leaves > tree.cells && sum < 1.0) changes_.push_back({index, 1, towards + std::min(0.99, 1.0 - sum)});
    else if (sum > 0.0 && std::abs(rl - rh) / sum > h)
      changes_.push_back({index, 2, 2.0 + std::min(0.99, std::abs(rl - rh) / sum - h)});
  }
  std::sort(changes_.begin(), changes_.end(), [](const Change& x, const Change& y) {
    return x.urgency != y.urgency ? x.urgency > y.urgency : x.node < y.node;
  });
  // A budget of cells ending and beginning this frame: about a sixteenth.
  int budget = std::max(4, leaves / 16);
  const int cost[] = {3, 3, 4, 2};  // split: one ends, two begin; merge; rebalance; renewal
  int count = leaves;
  for (const Change& change : changes_) {
    if (cost[change.kind] > budget) continue;
    // Each node changes once a frame, with its parent and children.
    const Node& node = nodes_[static_cast<std::size_t>(change.node)];
    const int related[] = {change.node, node.parent, node.low, node.high};
    bool free = true;
    for (int r : related) free = free && (r < 0 || !nodes_[static_cast<std::size_t>(r)].touched);
    if (!free) continue;
    // A count-driven change only while the count is still off.
    const bool counting = change.urgency < 2.0 || change.urgency >= 3.0;
    if (counting && change.kind != 3 &&
        ((change.kind == 0 && count >= tree.cells) || (change.kind == 1 && count <= tree.cells)))
      continue;
    for (int r : related)
      if (r >= 0) nodes_[static_cast<std::size_t>(r)].touched = true;
    budget -= cost[change.kind];
    const int parent = change.node;
    switch (change.kind) {
      case 0:
        split_node(cube, parent, n, whole, tree);
        ++count;
        break;
      case 1:
      case 2: {
        const int a = nodes_[static_cast<std::size_t>(parent)].low, b = nodes_[static_cast<std::size_t>(parent)].high;
        end_cell(a, n, false);
        end_cell(b, n, false);
        free_node(a);
        free_node(b);
        nodes_[static_cast<std::size_t>(parent)].low = nodes_[static_cast<std::size_t>(parent)].high = -1;
        if (change.kind == 1) {
          begin_cell(parent, n, false);
          --count;
        } else {
          split_node(cube, parent, n, whole, tree);
        }
        break;
      }
      default:
        end_cell(parent, n, false);
        begin_cell(parent, n, false);
    }
    if (budget <= 0) break;
  }
}

void MondrianStyle::record_colours(const VideoCube& cube, std::int64_t n) {
  const bool sums = cube.sums_hold(n);
  const glm::dvec3 mean(cube.analysis(n).mean_colour);
  for (int slot : order_) {
    MondrianCell& cell = cells_[static_cast<std::size_t>(slot)];
    if (cell.box.t1 != MondrianCell::kOpen) continue;
    const CubeBox box{cell.box.x0, cell.box.x1, cell.box.y0, cell.box.y1, n, n};
    const double area = box.volume();
    const glm::dvec3 sum = sums ? cube.colour_sum(box) : mean * area;
    cell.sum += sum;
    MondrianCell::Colours& at = cell.colours[static_cast<std::size_t>(n % history_)];
    at.frame = n;
    at.now = glm::vec3(sum / area);
    at.mean = glm::vec3(cell.sum / (area * static_cast<double>(n - cell.box.t0 + 1)));
  }
}

// A cell ended long enough ago that no slice reaches it (the output time
// is never older than the cube's oldest frame) gives up its slot.
void MondrianStyle::release_old_cells(std::int64_t n, double fade) {
  const std::int64_t reach = history_ + static_cast<std::int64_t>(std::ceil(fade)) + 2;
  std::size_t kept = 0;
  for (int slot : order_) {
    const MondrianCell& cell = cells_[static_cast<std::size_t>(slot)];
    if (cell.box.t1 != MondrianCell::kOpen && cell.box.t1 + reach < n) free_cells_.push_back(slot);
    else order_[kept++] = slot;
  }
  order_.resize(kept);
}

void MondrianStyle::ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) {
  const TreeSettings tree = settings(params);
  const std::uint64_t seed = reseeded(seed_, params.integer(seed_param_));
  const double fade = params.real(fade_);
  const FrameAnalysis& a = cube.analysis(n);
  std::lock_guard lock(mutex_);
  if (last_ < 0 || n != last_ + 1 || a.width != width_ || a.height != height_) {
    // A start, a catch-up or a new analysis size: a fresh tree, whole at once.
    clear_locked();
    lookahead_ = cube.lookahead();
    history_ = cube.capacity() + 4;
    width_ = a.width;
    height_ = a.height;
    const std::size_t room = static_cast<std::size_t>(4 * tree.cells + 64);
    if (cells_.capacity() < room) {
      cells_.reserve(room);
      order_.reserve(room);
      free_cells_.reserve(room);
      nodes_.reserve(2 * room);
      free_nodes_.reserve(2 * room);
      changes_.reserve(2 * room);
    }
    shot_start_ = n;
    built_seed_ = seed;
    fresh_tree(cube, n, tree, seed, true);
  } else if (a.cut) {
    shot_start_ = n;
    built_seed_ = seed;
    fresh_tree(cube, n, tree, seed, true);
  } else if (seed != built_seed_) {
    built_seed_ = seed;
    fresh_tree(cube, n, tree, seed, false);
  } else {
    evolve(cube, n, tree, fade);
  }
  record_colours(cube, n);
  release_old_cells(n, 12.0);
  last_ = n;
}

std::vector<MondrianCell> MondrianStyle::cells() const {
  std::lock_guard lock(mutex_);
  std::vector<MondrianCell> out;
  for (int slot : order_) out.push_back(cells_[static_cast<std::size_t>(slot)]);
  return out;
}

namespace {

// The colours kept for frame f, or the nearest kept within the cell's life.
const MondrianCell::Colours* kept_colours(const MondrianCell& cell, std::int64_t f) {
  const std::int64_t last = cell.box.t1 == MondrianCell::kOpen ? f : cell.box.t1;
  f = std::clamp(f, cell.box.t0, std::max(cell.box.t0, last));
  const auto size = static_cast<std::int64_t>(cell.colours.size());
  for (std::int64_t k = f; k >= cell.box.t0 && k > f - size; --k) {
    const MondrianCell::Colours& c = cell.colours[static_cast<std::size_t>(k % size)];
    if (c.frame == k) return &c;
  }
  for (std::int64_t k = f + 1; k < f + size; ++k) {
    const MondrianCell::Colours& c = cell.colours[static_cast<std::size_t>(k % size)];
    if (c.frame == k) return &c;
  }
  return nullptr;
}

// The mean of the rectangle's colours over frames centre - k .. centre + k
// within the cell's life and through `last`; false when none is kept.
bool window_mean(const MondrianCell& cell, std::int64_t centre, int k, std::int64_t last, glm::vec3& out) {
  const std::int64_t end = std::min(last, cell.box.t1);
  const auto size = static_cast<std::int64_t>(cell.colours.size());
  glm::vec3 sum(0);
  int count = 0;
  for (std::int64_t f = std::max(cell.box.t0, centre - k); f <= std::min(end, centre + k); ++f) {
    const MondrianCell::Colours& c = cell.colours[static_cast<std::size_t>(f % size)];
    if (c.frame != f) continue;
    sum += c.now;
    ++count;
  }
  if (count == 0) {
    const MondrianCell::Colours* nearest = kept_colours(cell, std::clamp(centre, cell.box.t0, std::max(cell.box.t0, end)));
    if (!nearest) return false;
    out = nearest->now;
    return true;
  }
  out = sum / static_cast<float>(count);
  return true;
}

}  // namespace

void MondrianStyle::slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const {
  const float fade = params.real(fade_), half = fade / 2.0f;
  const float line = params.real(line_width_), saturation = params.real(saturation_);
  const bool palette = params.boolean(palette_), follow = params.integer(colour_) == 1;
  const float w = static_cast<float>(std::max(1, context.output_width)), h = static_cast<float>(std::max(1, context.output_height));
  const glm::vec4 black(20.0f / 255.0f, 20.0f / 255.0f, 20.0f / 255.0f, 1.0f);
  batch.background = black;

  std::lock_guard lock(mutex_);
  const int reach = context.lookahead >= 0 ? context.lookahead : lookahead_;
  const auto whole_frame = static_cast<std::int64_t>(std::floor(t));
  const double within = t - static_cast<double>(whole_frame);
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
  for (int slot : order_) {
    const MondrianCell& cell = cells_[static_cast<std::size_t>(slot)];
    const double t0 = static_cast<double>(cell.box.t0);
    const bool at_once = cell.hard_start || fade <= 0.0f;
    // Fading in over [t0 - half, t0 + half], over what it replaces; covered
    // by its successors by t1 + 1 + half. A shot's first cells are there at
    // once, a shot's last gone at once.
    if (t < (at_once ? t0 : t0 - half)) continue;
    if (cell.box.t1 != MondrianCell::kOpen) {
      const double end = static_cast<double>(cell.box.t1) + 1.0 + (fade <= 0.0f ? 0.0 : half);
      if (t >= std::min(end, static_cast<double>(cell.shot_end))) continue;
    }
    const float alpha = at_once ? 1.0f : static_cast<float>(std::clamp((t - (t0 - half)) / fade, 0.0, 1.0));
    if (alpha <= 0.0f) continue;
    glm::vec3 colour(0);
    if (follow) {
      // Low-pass in time too: the rectangle's mean over the frames within
      // L - 1 of floor(t) and of floor(t) + 1 (the last L frames after t at
      // most), linearly between them.
      const int k = std::max(0, std::min(kFollowReach, reach - 1));
      const std::int64_t last = whole_frame + std::max(0, reach);
      glm::vec3 a, b;
      if (!window_mean(cell, whole_frame, k, last, a) || !window_mean(cell, whole_frame + 1, k, last, b)) continue;
      colour = a + (b - a) * static_cast<float>(within);
    } else {
      const MondrianCell::Colours* a = kept_colours(cell, whole_frame + std::max(0, reach));
      if (!a) continue;
      colour = a->mean;
    }
    colour = saturate(colour, saturation);
    if (palette) colour = nearest_in_palette(colour);
    // Whole output pixels, so neighbours share edges exactly; the cell is
    // its inset and a frame of half a line, a partition of its rectangle.
    const float aw = static_cast<float>(cell.width), ah = static_cast<float>(cell.height);
    const float x0 = std::round(cell.box.x0 / aw * w), x1 = std::round(cell.box.x1 / aw * w);
    const float y0 = std::round(cell.box.y0 / ah * h), y1 = std::round(cell.box.y1 / ah * h);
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
  drawn_ = drawn;
}

}  // namespace cubism::live
