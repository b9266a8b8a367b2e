// Cubist diamonds: see voronoi.hpp.
#include "live/styles/voronoi.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/common.hpp>

#include "live/colour_remap.hpp"
#include "live/cube_split.hpp"
#include "live/quality.hpp"
#include "live/stable_random.hpp"

namespace cubism::live {

// --- SeedIndex ---------------------------------------------------------------

SeedIndex::SeedIndex(int capacity) { reset(capacity); }

void SeedIndex::reset(int capacity) {
  bins_.assign(static_cast<std::size_t>(std::max(1, capacity)), Bin{});
  newest_ = -1;
}

bool SeedIndex::holds(std::int64_t n) const { return n >= 0 && n <= newest_ && bin(n).frame == n; }

void SeedIndex::assign(std::int64_t n, const std::vector<VoronoiSeed>& seeds, std::int64_t shot) {
  Bin& b = bin(n);
  b.frame = n;
  b.shot = shot;
  // Counting sort by grid cell: the bin's vector keeps its capacity.
  b.cell_start.fill(0);
  for (const VoronoiSeed& s : seeds)
    ++b.cell_start[static_cast<std::size_t>(cell_of(s.position.y) * kGrid + cell_of(s.position.x)) + 1];
  for (std::size_t c = 1; c < b.cell_start.size(); ++c) b.cell_start[c] += b.cell_start[c - 1];
  b.seeds.resize(seeds.size());
  std::array<std::uint32_t, kGrid * kGrid> next{};
  std::copy(b.cell_start.begin(), b.cell_start.end() - 1, next.begin());
  for (const VoronoiSeed& s : seeds)
    b.seeds[next[static_cast<std::size_t>(cell_of(s.position.y) * kGrid + cell_of(s.position.x))]++] = s;
  newest_ = std::max(newest_, n);
}

// --- VoronoiStyle ------------------------------------------------------------

namespace {

// A box's share of the detail for a detail power p: volume share x (its
// mean importance density)^p, the integral of density^p for a box of even
// density (p = 1: its importance).
double detail(const VideoCube& cube, const CubeBox& box, const CubeBox& whole, double blend, double power) {
  const double importance = box_importance(cube, box, whole, blend);
  const double volume = whole.volume() > 0 ? box.volume() / whole.volume() : 0.0;
  if (volume <= 0.0 || importance <= 0.0) return 0.0;
  return volume * std::pow(importance / volume, power);
}

void split(const VideoCube& cube, const CubeBox& box, int count, const CubeBox& whole, double blend,
           std::vector<CubeBox>& out) {
  const int w = box.x1 - box.x0, h = box.y1 - box.y0;
  if (count <= 1 || (w <= 1 && h <= 1)) {
    for (int i = 0; i < std::max(1, count); ++i) out.push_back(box);
    return;
  }
  const int low_count = count / 2, high_count = count - low_count;
  const int axis = h <= 1 || (w > 1 && w >= h) ? 0 : 1;  // the longer side
  const std::int64_t first = box_low(box, axis) + 1, last = box_high(box, axis) - 1;
  std::int64_t s = first;
  if (const double power = VoronoiStyle::detail_power(blend); power == 1.0) {
    const double target = box_importance(cube, box, whole, blend) * low_count / count;
    s = balanced_cut(cube, box, axis, whole, blend, target, first, last);
  } else {
    // The cut that gives each part as much detail per seed: the smallest s
    // where the part below holds at least its seeds' share.
    auto excess = [&](std::int64_t c) {
      return detail(cube, box_below(box, axis, c), whole, blend, power) * high_count -
             detail(cube, box_from(box, axis, c), whole, blend, power) * low_count;
    };
    std::int64_t a = first, b = last;
    while (a < b) {
      const std::int64_t mid = (a + b) / 2;
      if (excess(mid) < 0.0) a = mid + 1;
      else b = mid;
    }
    if (a > first && std::abs(excess(a - 1)) <= std::abs(excess(a))) --a;
    s = std::clamp(a, first, last);
  }
  split(cube, box_below(box, axis, s), low_count, whole, blend, out);
  split(cube, box_from(box, axis, s), high_count, whole, blend, out);
}

// Where in [lo, hi) the share u of a box's importance along an axis is
// reached: a whole pixel plus the fraction into it.
double inverse_cdf(const VideoCube& cube, const CubeBox& box, bool along_x, const CubeBox& whole, double blend, double u) {
  const int axis = along_x ? 0 : 1;
  const std::int64_t lo = box_low(box, axis), hi = box_high(box, axis);
  const double total = box_importance(cube, box, whole, blend);
  if (total <= 0.0) return static_cast<double>(lo) + u * static_cast<double>(hi - lo);
  const double target = u * total;
  auto below = [&](std::int64_t s) { return box_importance(cube, box_below(box, axis, s), whole, blend); };
  std::int64_t a = lo + 1, b = hi;  // smallest s with below(s) >= target
  while (a < b) {
    const std::int64_t mid = (a + b) / 2;
    if (below(mid) < target) a = mid + 1;
    else b = mid;
  }
  const double before = below(a - 1), within = below(a) - before;
  const double fraction = within > 0.0 ? std::clamp((target - before) / within, 0.0, 1.0) : 0.5;
  return static_cast<double>(a - 1) + fraction;
}

bool known(glm::vec2 p) { return !std::isnan(p.x); }

// The `slice` colour's box: this share of its stratum either side of the seed.
constexpr float kColourBox = 0.25f;

// The seeds a frame analysed at `level` gets (live/quality.hpp): the
// count's share, at least one, still stratified, so they spread as evenly
// (exactly `count` below kFewerSolidsLevel).
int seeds_at_quality(int count, int level) {
  const double share = new_solid_share(level);
  if (share >= 1.0) return count;
  return std::max(1, static_cast<int>(std::lround(count * share)));
}

}  // namespace

VoronoiStyle::VoronoiStyle(std::uint64_t seed) : seed_(seed) {}

void VoronoiStyle::declare(ParamSet& params) {
  seed_count_ = params.add_integer("voronoi.seeds", 1, kMaxSeeds, 24,
                              "seeds per input frame (more: smaller cells); reseeds frames not yet drawn", ReadAt::ingest);
  blend_ = params.add_real("voronoi.importance_blend", 0.0, 1.0, 0.5, "",
                           "0: seeds spread evenly; 1: seeds where the colour varies", ReadAt::ingest);
  slab_ = params.add_integer("voronoi.slab", 1, 30, 10, "frames either side of t whose seeds are drawn (at most the look-ahead)");
  radius_ = params.add_real("voronoi.radius", 0.005, 0.5, 0.08, "x width",
                            "3D distance out to which a seed's cell is drawn (larger: no holes, more fill)");
  auto_radius_ = params.add_boolean("voronoi.auto_radius", true, "pick the smallest radius that leaves no holes");
  time_scale_ = params.add_real("voronoi.time_scale", 0.0, 0.05, 0.001, "x width",
                                "how far a frame is in the 3D distance, in output widths (less: cells live longer)");
  show_holes_ = params.add_boolean("voronoi.show_holes", false, "debug: pixels no cell reached in magenta");
  edges_ = params.add_real("voronoi.edges", 0.0, 8.0, 0.0, "px", "width of dark lines between cells (0: none)");
  texture_ = params.add_choice("voronoi.texture", {"none", "bubbles"}, 0, "second texture multiplied into each cell");
  texture_strength_ = params.add_real("voronoi.texture_strength", 0.0, 1.0, 0.8, "", "how strongly it multiplies in");
  saturation_ = params.add_real("voronoi.saturation", 0.0, 3.0, 1.0, "x", "colour saturation of the cells");
  follow_flow_ = params.add_real("voronoi.follow_flow", 0.0, 1.0, 0.0, "",
                                 "beyond the paper: seeds travel along the optical flow, cells follow what moves");
  colour_ = params.add_choice("voronoi.colour", {"seed", "slice"}, 1,
                              "a cell's colour: seed, its seed's own frame; slice, the low-pass video at its seed at t");
  seed_param_ = params.add_seed("voronoi.seed", "where in its stratum each seed falls (0: the run's --seed); a new one "
                                "reseeds frames not yet drawn", ReadAt::ingest);
}

// The slab draws the seeds of the frames within it either side of t, and
// never further ahead than the look-ahead (slice): its travel ends at the
// nearer end of the cube.
void VoronoiStyle::time_controls(const ParamSet&, double, std::vector<TimeControl>& out) const {
  out.push_back({slab_, TimeControl::Reach::window, 1.0});
}

StyleNeeds VoronoiStyle::needs(const ParamSnapshot& params) const {
  StyleNeeds needs;
  needs.lookahead = params.integer(slab_);
  needs.past = params.integer(slab_) + 1;
  needs.analysis.importance = true;
  needs.analysis.colour_sums = true;
  // Seed paths run forward and back in time from the seed's frame: both directions, no mask.
  needs.analysis.flow_forward = needs.analysis.flow_backward = params.real(follow_flow_) > 0.0f;
  return needs;
}

void VoronoiStyle::restart() {
  std::lock_guard lock(mutex_);
  last_ingested_ = -1;
  seeded_count_ = -1;
  index_.reset(1);
}

glm::vec2* VoronoiStyle::path_row(std::uint64_t id) {
  if (paths_.empty()) return nullptr;
  const std::int64_t frame = static_cast<std::int64_t>(id / kMaxSeeds);
  const std::size_t row = static_cast<std::size_t>(frame % path_frames_) * kMaxSeeds + id % kMaxSeeds;
  return paths_.data() + row * static_cast<std::size_t>(2 * path_reach_ + 1);
}
const glm::vec2* VoronoiStyle::path_row(std::uint64_t id) const {
  return const_cast<VoronoiStyle*>(this)->path_row(id);
}

glm::vec3* VoronoiStyle::colour_row(std::uint64_t id) {
  if (colours_.empty()) return nullptr;
  const std::int64_t frame = static_cast<std::int64_t>(id / kMaxSeeds);
  const std::size_t row = static_cast<std::size_t>(frame % path_frames_) * kMaxSeeds + id % kMaxSeeds;
  return colours_.data() + row * static_cast<std::size_t>(2 * colour_reach_ + 1);
}

glm::vec3 VoronoiStyle::box_colour(const VideoCube& cube, const VoronoiSeed& seed, std::int64_t g, std::int64_t newest,
                                   float follow) const {
  const std::int64_t shot = index_.shot(g);
  std::int64_t t0 = g, t1 = g;
  while (t0 > g - colour_frames_ && cube.sums_hold(t0 - 1) && index_.shot(t0 - 1) == shot) --t0;
  while (t1 < std::min(g + colour_frames_, newest) && cube.sums_hold(t1 + 1) && index_.shot(t1 + 1) == shot) ++t1;
  const glm::vec2 p = position_at(seed, static_cast<double>(g), follow) * glm::vec2(analysis_width_, analysis_height_);
  const int w = static_cast<int>(analysis_width_), h = static_cast<int>(analysis_height_);
  const int x0 = std::clamp(static_cast<int>(std::floor(p.x - seed.box.x)), 0, w - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(p.y - seed.box.y)), 0, h - 1);
  const CubeBox box{x0, std::clamp(static_cast<int>(std::ceil(p.x + seed.box.x)), x0 + 1, w),
                    y0, std::clamp(static_cast<int>(std::ceil(p.y + seed.box.y)), y0 + 1, h), t0, t1};
  return glm::vec3(cube.colour_sum(box) / box.volume());
}

void VoronoiStyle::fill_colour(const VideoCube& cube, const VoronoiSeed& seed, std::int64_t g, std::int64_t newest,
                               float follow) {
  glm::vec3* row = colour_row(seed.id);
  const std::int64_t f = static_cast<std::int64_t>(seed.id / kMaxSeeds);
  if (!row || g < 0 || std::abs(g - f) > colour_reach_ || !cube.sums_hold(g) || !index_.holds(g)) return;
  row[g - f + colour_reach_] = box_colour(cube, seed, g, newest, follow);
}

void VoronoiStyle::stratify(const VideoCube& cube, const CubeBox& whole, int count, double blend,
                            std::vector<CubeBox>& out) {
  out.clear();
  split(cube, whole, count, whole, blend, out);
}

void VoronoiStyle::seed_frame(const VideoCube& cube, std::int64_t n, int count, double blend, std::uint64_t seed,
                              std::vector<VoronoiSeed>& out) {
  const FrameAnalysis& a = cube.analysis(n);
  const CubeBox whole{0, a.width, 0, a.height, n, n};
  stratify(cube, whole, count, blend, strata_);
  out.clear();
  for (std::size_t k = 0; k < strata_.size(); ++k) {
    const CubeBox& box = strata_[k];
    const std::uint64_t salt = static_cast<std::uint64_t>(k) * 4;
    const auto frame = static_cast<std::uint64_t>(n);
    // x by the stratum's importance, then y within that column.
    const double x = inverse_cdf(cube, box, true, whole, blend, hash01(seed, frame, salt));
    CubeBox column = box;
    column.x0 = std::clamp(static_cast<int>(x), box.x0, box.x1 - 1);
    column.x1 = column.x0 + 1;
    const double y = inverse_cdf(cube, column, false, whole, blend, hash01(seed, frame, salt + 1));
    VoronoiSeed& s = out.emplace_back();
    s.position = {static_cast<float>(x / a.width), static_cast<float>(y / a.height)};
    s.time = static_cast<double>(n) + hash01(seed, frame, salt + 2);
    s.id = static_cast<std::uint64_t>(n) * kMaxSeeds + k;
    // The local mean colour: a 7x7 box of the frame around the seed.
    const int cx = std::clamp(static_cast<int>(x), 0, a.width - 1), cy = std::clamp(static_cast<int>(y), 0, a.height - 1);
    const CubeBox around{std::max(0, cx - 3), std::min(a.width, cx + 4), std::max(0, cy - 3), std::min(a.height, cy + 4), n, n};
    s.colour = glm::vec3(cube.colour_sum(around) / around.volume());
    s.box = glm::max(glm::vec2(1.0f), kColourBox * glm::vec2(box.x1 - box.x0, box.y1 - box.y0));
  }
}

void VoronoiStyle::trace_path(const VideoCube& cube, const VoronoiSeed& seed, std::int64_t low, std::int64_t high) {
  glm::vec2* row = path_row(seed.id);
  if (!row) return;
  const std::int64_t f = static_cast<std::int64_t>(seed.id / kMaxSeeds);
  row[path_reach_] = seed.position;
  auto step = [&](std::int64_t from, std::int64_t to) {  // to = from +- 1
    const glm::vec2 p = row[from - f + path_reach_];
    if (!known(p) || !cube.holds(std::max(from, to))) return false;
    const FrameAnalysis& a = cube.analysis(std::max(from, to));
    // Forward flow of frame to (from to - 1 to to) lies on the older frame's grid; backward on the newer's.
    const bool forward = to > from;
    const std::vector<glm::vec2>& flow = forward ? a.flow_forward : a.flow_backward;
    if (!(forward ? a.computed.flow_forward : a.computed.flow_backward) || flow.empty()) return false;
    const float px = p.x * analysis_width_ - 0.5f, py = p.y * analysis_height_ - 0.5f;
    const glm::vec2 d = a.sample(flow, px, py);
    row[to - f + path_reach_] = p + d / glm::vec2(analysis_width_, analysis_height_);
    return true;
  };
  for (std::int64_t g = f; g > std::max(low, f - path_reach_); --g)
    if (!step(g, g - 1)) break;
  for (std::int64_t g = f; g < std::min(high, f + path_reach_); ++g)
    if (!known(row[g + 1 - f + path_reach_]) && !step(g, g + 1)) break;
}

void VoronoiStyle::ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) {
  const FrameAnalysis& a = cube.analysis(n);
  if (last_ingested_ < 0 || n != last_ingested_ + 1) {  // a start or a catch-up: begin afresh
    std::lock_guard lock(mutex_);
    index_.reset(cube.capacity());
    lookahead_ = cube.lookahead();
    // No slab reaches further than 30 frames, so paths need no more, and only
    // the frames an output time can still draw need rows (t >= N - L - 1 - slab).
    path_reach_ = std::min(cube.lookahead(), 31);
    path_frames_ = std::min(cube.capacity(), cube.lookahead() + 34);
    paths_.clear();
    colour_reach_ = std::min(cube.lookahead(), 30) + 1;
    colour_frames_ = std::clamp(cube.lookahead() - 1, 0, kColourFrames);
    colours_.clear();
    seeded_count_ = -1;
  }
  analysis_width_ = static_cast<float>(a.width);
  analysis_height_ = static_cast<float>(a.height);
  last_ingested_ = n;
  const int count = params.integer(seed_count_);
  const double blend = params[blend_];
  const std::uint64_t seed = reseeded(seed_, params.integer(seed_param_));
  const bool follow = a.computed.flow_forward && a.computed.flow_backward;
  if (follow && paths_.empty()) {
    std::lock_guard lock(mutex_);
    paths_.assign(static_cast<std::size_t>(path_frames_) * kMaxSeeds * static_cast<std::size_t>(2 * path_reach_ + 1),
                  glm::vec2(std::numeric_limits<float>::quiet_NaN()));
  }
  if (gives_sums(a.computed) && colours_.empty()) {
    std::lock_guard lock(mutex_);
    colours_.assign(static_cast<std::size_t>(path_frames_) * kMaxSeeds * static_cast<std::size_t>(2 * colour_reach_ + 1),
                    glm::vec3(std::numeric_limits<float>::quiet_NaN()));
  }
  const float follow_now = params.real(follow_flow_);
  cube_ = &cube;
  follow_ingested_ = follow_now;

  // A new count, blend or seed reseeds the frames no output time has drawn
  // yet: after t + slab for the latest t that can have been shown, N - L - 1.
  std::int64_t first = n;
  if (seeded_count_ >= 0 && (count != seeded_count_ || blend != seeded_blend_ || seed != seeded_seed_)) {
    const int slab = std::min(params.integer(slab_), lookahead_);
    first = std::max<std::int64_t>(n - lookahead_ + slab, 0);
    while (first < n && !(cube.holds(first) && index_.holds(first))) ++first;
  }
  seeded_count_ = count;
  seeded_blend_ = blend;
  seeded_seed_ = seed;

  for (std::int64_t f = first; f <= n; ++f) {
    seed_frame(cube, f, seeds_at_quality(count, cube.slot(f).quality_level), blend, seed, fresh_);
    std::lock_guard lock(mutex_);
    // A cut begins a shot; a reseeded frame keeps its own.
    const std::int64_t shot = f < n ? index_.shot(f) : a.cut || !index_.holds(n - 1) ? n : index_.shot(n - 1);
    if (!paths_.empty())
      for (const VoronoiSeed& s : fresh_) {
        glm::vec2* row = path_row(s.id);
        std::fill(row, row + 2 * path_reach_ + 1, glm::vec2(std::numeric_limits<float>::quiet_NaN()));
        trace_path(cube, s, f - path_reach_, n);
      }
    index_.assign(f, fresh_, shot);
    // Its colours at the frames whose boxes are complete (through n - colour_frames_).
    if (!colours_.empty())
      for (const VoronoiSeed& s : fresh_) {
        glm::vec3* row = colour_row(s.id);
        std::fill(row, row + 2 * colour_reach_ + 1, glm::vec3(std::numeric_limits<float>::quiet_NaN()));
        for (std::int64_t g = f - colour_reach_; g <= n - colour_frames_; ++g) fill_colour(cube, s, g, n, follow_now);
      }
  }
  // Every held seed that can still be drawn follows the flow into frame n,
  // and samples its low-pass colour there.
  if (follow) {
    std::lock_guard lock(mutex_);
    index_.for_each(0.0f, 1.0f, 0.0f, 1.0f, std::max<std::int64_t>(0, n - path_reach_), first - 1,
                    [&](const VoronoiSeed& s, std::int64_t) { trace_path(cube, s, n, n + 1); });
  }
  if (!colours_.empty()) {
    std::lock_guard lock(mutex_);
    const std::int64_t g = n - colour_frames_;  // its box is complete now
    index_.for_each(0.0f, 1.0f, 0.0f, 1.0f, std::max<std::int64_t>(0, g - colour_reach_), first - 1,
                    [&](const VoronoiSeed& s, std::int64_t) { fill_colour(cube, s, g, n, follow_now); });
  }
}

// No frame after `last`: the boxes of its last frames end with it.
void VoronoiStyle::end_of_stream(std::int64_t last) {
  if (!cube_ || colours_.empty() || last != last_ingested_) return;
  std::lock_guard lock(mutex_);
  for (std::int64_t g = std::max<std::int64_t>(0, last - colour_frames_ + 1); g <= last; ++g)
    index_.for_each(0.0f, 1.0f, 0.0f, 1.0f, std::max<std::int64_t>(0, g - colour_reach_), last,
                    [&](const VoronoiSeed& s, std::int64_t) { fill_colour(*cube_, s, g, last, follow_ingested_); });
}

glm::vec3 VoronoiStyle::colour_at(const VoronoiSeed& seed, double t) const {
  if (colours_.empty()) return seed.colour;
  const std::int64_t f = static_cast<std::int64_t>(seed.id / kMaxSeeds);
  const auto below = static_cast<std::int64_t>(std::floor(t));
  std::int64_t g = static_cast<std::int64_t>(std::floor(t + 0.5));
  if (g != below && index_.shot(g) != index_.shot(below)) g = below;
  if (std::abs(g - f) > colour_reach_) return seed.colour;
  const glm::vec3 c = colour_row(seed.id)[g - f + colour_reach_];
  return std::isnan(c.x) ? seed.colour : c;
}

glm::vec2 VoronoiStyle::position_at(const VoronoiSeed& seed, double t, float follow) const {
  const glm::vec2* row = follow > 0.0f ? path_row(seed.id) : nullptr;
  if (!row) return seed.position;
  const std::int64_t f = static_cast<std::int64_t>(seed.id / kMaxSeeds);
  // Linear between the path's frames, held at its known ends.
  auto at = [&](std::int64_t g) {
    const std::int64_t i = std::clamp<std::int64_t>(g - f, -path_reach_, path_reach_);
    for (std::int64_t j = i; j != 0; j += (j > 0 ? -1 : 1))
      if (known(row[j + path_reach_])) return row[j + path_reach_];
    return seed.position;
  };
  const double g = std::floor(t);
  const float w = static_cast<float>(t - g);
  const glm::vec2 on_path = at(static_cast<std::int64_t>(g)) * (1.0f - w) + at(static_cast<std::int64_t>(g) + 1) * w;
  return seed.position + follow * (on_path - seed.position);
}

float VoronoiStyle::time_distance(double dt, float k, int slab) {
  if (slab <= 0) return 0.0f;
  const double u = std::min(1.0, std::abs(dt) / slab), u2 = u * u, u8 = u2 * u2 * u2 * u2;
  return static_cast<float>(u8 >= 1.0 ? std::copysign(1e6, dt) : k * dt / (1.0 - u8));
}

std::vector<VoronoiSeed> VoronoiStyle::seeds(std::int64_t t0, std::int64_t t1) const {
  std::lock_guard lock(mutex_);
  std::vector<VoronoiSeed> out;
  index_.for_each(0.0f, 1.0f, 0.0f, 1.0f, t0, t1, [&](const VoronoiSeed& s, std::int64_t) { out.push_back(s); });
  return out;
}

void VoronoiStyle::slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const {
  std::lock_guard lock(mutex_);
  const float aspect = context.output_height > 0 ? static_cast<float>(context.output_width) / context.output_height : 1.0f;
  const int slab = std::min(params.integer(slab_), std::max(lookahead_, 0));
  const float k = params.real(time_scale_), follow = params.real(follow_flow_);
  const float saturation = params.real(saturation_);
  const bool bubbles = params.integer(texture_) == 1;
  batch.background = params.boolean(show_holes_) ? glm::vec4(1.0f, 0.0f, 1.0f, 1.0f) : glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
  if (const float edges = params.real(edges_); edges > 0.0f) {
    FullFramePass& pass = batch.passes.emplace_back();
    pass.program = &kEdgesPass;
    pass.values[0] = {edges, 0.0f, 0.0f, 0.0f};     // width, output pixels
    pass.values[1] = {0.0f, 0.0f, 0.0f, 1.0f};      // colour
  }
  const auto t0 = static_cast<std::int64_t>(std::floor(t - slab)) , t1 = static_cast<std::int64_t>(std::floor(t + slab));
  // Only the seeds of t's shot (all of them where floor(t) is not held).
  const std::int64_t shot = index_.shot(static_cast<std::int64_t>(std::floor(t)));
  const bool follow_video = params.integer(colour_) == 1;
  // The candidates: seeds within the slab, at their positions at t, in
  // width units on both axes (so distances are isotropic in pixels).
  struct Candidate {
    glm::vec2 p;  // x in widths, y in widths
    float z;      // k (seed time - t), widths
    const VoronoiSeed* seed;
    float reach = 0.0f;     // 3D distance out to which its cell is drawn
    glm::vec2 extent{-1.0f};  // auto_radius: how far its cell reaches from it along x and y (widths); < 0: no bound
    float distance = 0.0f;  // scratch: to the grid point at hand
  };
  thread_local std::vector<Candidate> candidates;
  candidates.clear();
  // Room for every frame of the slab at its full count of seeds, whatever
  // the quality level seeded (fewer from kFewerSolidsLevel on): a level
  // stepping back up must not grow this in a show's frame loop.
  candidates.reserve(static_cast<std::size_t>(std::max(1, params.integer(seed_count_))) *
                     static_cast<std::size_t>(std::max<std::int64_t>(1, t1 - t0 + 1)));
  index_.for_each(0.0f, 1.0f, 0.0f, 1.0f, t0, t1, [&](const VoronoiSeed& s, std::int64_t n) {
    if (shot >= 0 && index_.shot(n) != shot) return;
    const double dt = s.time - t;
    if (std::abs(dt) >= slab) return;
    const glm::vec2 p = position_at(s, t, follow);
    candidates.push_back({{p.x, p.y / aspect}, time_distance(dt, k, slab), &s});
  });

  // Each seed's cell is drawn out to a 3D distance: `voronoi.radius`, or
  // with auto_radius just as far as its own cell reaches. That reach is
  // found on a grid: a grid point's nearest seed, and every seed within two
  // margins of it, must reach the point plus a margin (the half diagonal of
  // a grid cell; distance is 1-Lipschitz). Then no pixel is a hole and each
  // shows its nearest seed: a pixel's nearest seed is within two margins of
  // the nearest at the grid point beside it. The grid points a seed must
  // reach, widened by half a grid cell, also bound its cell along x and y:
  // it is drawn as that rectangle (centred on the seed) where it is smaller
  // than the square around the disk of its reach, most of the fill saved.
  const float fixed_radius = params.real(radius_);
  for (Candidate& c : candidates) c.reach = fixed_radius;
  if (params.boolean(auto_radius_) && !candidates.empty()) {
    constexpr int kGx = 80, kGy = 60;
    const float height = 1.0f / aspect, cell_x = 1.0f / kGx, cell_y = height / kGy;
    const float margin = 0.5f * std::hypot(cell_x, cell_y);
    for (Candidate& c : candidates) {
      c.reach = 0.0f;
      c.extent = glm::vec2(0.0f);
    }
    // The candidates in square buckets of side `bucket` (edge buckets also
    // hold those outside the frame), so a grid point visits rings of
    // buckets outward only until no nearer seed can lie further out.
    constexpr float bucket = 1.0f / 16.0f;
    const int bx = 16, by = std::max(1, static_cast<int>(std::ceil(height / bucket)));
    thread_local std::vector<std::uint32_t> bucket_start, order;
    bucket_start.assign(static_cast<std::size_t>(bx * by + 1), 0);
    order.reserve(candidates.capacity());  // as candidates: not grown when a quality level steps back up
    order.resize(candidates.size());
    auto bucket_of = [&](glm::vec2 p) {
      const int x = std::clamp(static_cast<int>(p.x / bucket), 0, bx - 1), y = std::clamp(static_cast<int>(p.y / bucket), 0, by - 1);
      return static_cast<std::size_t>(y * bx + x);
    };
    for (const Candidate& c : candidates) ++bucket_start[bucket_of(c.p) + 1];
    for (std::size_t b = 1; b < bucket_start.size(); ++b) bucket_start[b] += bucket_start[b - 1];
    thread_local std::vector<std::uint32_t> fill;
    fill.assign(bucket_start.begin(), bucket_start.end() - 1);
    for (std::uint32_t i = 0; i < candidates.size(); ++i) order[fill[bucket_of(candidates[i].p)]++] = i;
    // Calls f(candidate) for every candidate in the buckets of ring r around (qx, qy).
    auto ring = [&](int qx, int qy, int r, auto&& f) {
      for (int y = qy - r; y <= qy + r; ++y) {
        if (y < 0 || y >= by) continue;
        const int step = (y == qy - r || y == qy + r) ? 1 : 2 * r;
        for (int x = qx - r; x <= qx + r; x += std::max(1, step)) {
          if (x < 0 || x >= bx) continue;
          const std::size_t b = static_cast<std::size_t>(y * bx + x);
          for (std::uint32_t i = bucket_start[b]; i < bucket_start[b + 1]; ++i) f(candidates[order[i]]);
        }
      }
    };
    const int rings = std::max(bx, by);
    for (int gy = 0; gy < kGy; ++gy)
      for (int gx = 0; gx < kGx; ++gx) {
        const glm::vec2 q((gx + 0.5f) * cell_x, (gy + 0.5f) * cell_y);
        const int qx = std::min(bx - 1, static_cast<int>(q.x / bucket)), qy = std::min(by - 1, static_cast<int>(q.y / bucket));
        float nearest = std::numeric_limits<float>::max();
        int last = 0;  // the rings that can hold the nearest and its near-ties
        for (int r = 0; r <= rings; ++r) {
          if ((r - 1) * bucket > nearest + 2.0f * margin) break;
          last = r;
          ring(qx, qy, r, [&](Candidate& c) {
            const glm::vec2 d = c.p - q;
            c.distance = std::sqrt(d.x * d.x + d.y * d.y + c.z * c.z);
            nearest = std::min(nearest, c.distance);
          });
        }
        for (int r = 0; r <= last; ++r)
          ring(qx, qy, r, [&](Candidate& c) {
            if (c.distance <= nearest + 2.0f * margin) {
              c.reach = std::max(c.reach, c.distance + margin);
              c.extent = glm::max(c.extent, glm::abs(q - c.p));
            }
          });
      }
    // A pixel is within half a grid cell of a grid point along x and y.
    for (Candidate& c : candidates) c.extent += 0.5f * glm::vec2(cell_x, cell_y);
  }
  float widest = 0.0f;
  for (const Candidate& c : candidates) widest = std::max(widest, c.reach);
  drawn_radius_ = widest;

  // One bubble per cell, centred on its seed, as wide as a typical cell's
  // cross-section at the seed's distance in time: it grows and shrinks with
  // the cell as the slice passes, never with the drawing radius.
  const float cell_size = std::cbrt(std::max(1e-9f, (1.0f / aspect) * std::max(k, 1e-4f) / params.integer(seed_count_)));
  const float bubble_reach = 0.55f * cell_size;
  std::size_t drawn = 0;
  for (const Candidate& c : candidates) {
    if (std::abs(c.z) >= c.reach) continue;
    const float r = std::sqrt(c.reach * c.reach - c.z * c.z);  // the cut of its distance field at `reach`
    const glm::vec2 half = c.extent.x >= 0.0f ? glm::min(glm::vec2(r), c.extent) : glm::vec2(r);
    Sprite& sprite = batch.sprites.emplace_back();
    sprite.material = Material::distance_field;
    sprite.centre = {c.p.x, c.p.y * aspect};
    sprite.size = {2.0f * half.x, 2.0f * half.y * aspect};
    sprite.distance_z = c.z;
    const glm::vec3 colour = follow_video ? colour_at(*c.seed, t) : c.seed->colour;
    sprite.colour = glm::vec4(saturate(colour, saturation) / 255.0f, 1.0f);
    if (bubbles) {
      sprite.overlay = Pattern::bubble;
      sprite.overlay_strength = params.real(texture_strength_);
      const float bubble = std::sqrt(std::max(1e-8f, bubble_reach * bubble_reach - c.z * c.z));
      sprite.texture.centre = {0.5f, 0.5f};
      sprite.texture.size = half / bubble;
    }
    ++drawn;
  }
  drawn_ = drawn;
}

}  // namespace cubism::live
