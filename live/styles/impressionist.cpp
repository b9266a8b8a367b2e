// Impressionist stroke-solids: see impressionist.hpp.
#include "live/styles/impressionist.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/common.hpp>
#include <glm/exponential.hpp>
#include <glm/geometric.hpp>

#include "live/quality.hpp"
#include "live/stable_random.hpp"

namespace cubism::live {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool inside(glm::vec2 p, int width, int height) {
  return p.x >= 0.0f && p.y >= 0.0f && p.x <= static_cast<float>(width - 1) && p.y <= static_cast<float>(height - 1);
}

std::uint8_t valid_at(const FrameAnalysis& a, glm::vec2 p) {
  if (a.flow_valid.empty()) return 0;
  const int x = std::clamp(static_cast<int>(std::lround(p.x)), 0, a.width - 1);
  const int y = std::clamp(static_cast<int>(std::lround(p.y)), 0, a.height - 1);
  return a.flow_valid[static_cast<std::size_t>(y) * a.width + x];
}

glm::vec2 direction_at(const FrameAnalysis& a, glm::vec2 p) {
  const float angle = a.sample_orientation(p.x, p.y);
  return {std::cos(2.0f * angle), std::sin(2.0f * angle)};
}

// The colour of frame n at analysis pixel p (bilinear, from the frame itself).
glm::vec3 colour_at(const VideoCube& cube, const FrameAnalysis& a, glm::vec2 p, std::int64_t n) {
  return cube.sample(p.x / a.scale, p.y / a.scale, static_cast<double>(n));
}

// A stroke's curve at time t: its samples fitted by `fit` around the three
// knots whose basis is non-zero at t, windows clipped to the stroke's life.
template <typename T, typename Get>
T evaluate(const Stroke& stroke, double t, const SplineFit& fit, std::int64_t through, Get&& get) {
  const SplineWeights w = spline_weights(t, fit.knot_spacing());
  // The samples through `through` only: a window past it reaches frames a
  // slice at t may not read (SliceContext::lookahead).
  const std::int64_t last = std::min(stroke.last(), through);
  T value{};
  T window[64];
  for (int k = 0; k < 3; ++k) {
    const std::int64_t knot = (w.first + k) * fit.knot_spacing();
    const std::int64_t from = knot - fit.radius(), to = knot + fit.radius();
    const int front = static_cast<int>(std::max<std::int64_t>(0, stroke.first - from));
    const int back = static_cast<int>(std::max<std::int64_t>(0, to - last));
    T control{};
    if (fit.window() - front - back >= 3) {
      const int count = fit.window() - front - back;
      for (int i = 0; i < count; ++i)
        window[i] = get(stroke.samples[static_cast<std::size_t>(from + front + i - stroke.first)]);
      control = fit.control_point<T>(std::span<const T>(window, static_cast<std::size_t>(count)), front, back);
    } else {  // a knot at the very end of a short stroke: its nearest sample
      const std::int64_t nearest = std::clamp(knot, stroke.first, last);
      control = get(stroke.samples[static_cast<std::size_t>(nearest - stroke.first)]);
    }
    value += control * w.w[static_cast<std::size_t>(k)];
  }
  return value;
}

// A noise curve of the same structure as the parameter curves: a quadratic
// B-spline on the same knots with stable random control points in -1..1.
float noise_at(std::uint64_t seed, const Stroke& stroke, double t, int knot_spacing, std::uint64_t salt) {
  const SplineWeights w = spline_weights(t, knot_spacing);
  float value = 0.0f;
  for (int k = 0; k < 3; ++k)
    value += w.w[static_cast<std::size_t>(k)] *
             (2.0f * hash01(seed ^ salt, stroke.id, static_cast<std::uint64_t>(w.first + k)) - 1.0f);
  return value;
}

// The seeding cell of a frame analysed at `level` (live/quality.hpp): from
// kFewerSolidsLevel on, cells 1 / sqrt(share) times as wide, so about the
// level's share of them, and of the new strokes, where the frame is bare
// (`spacing` itself below kFewerSolidsLevel). The cell index a seed's jitter
// hashes is in the frame's own grid, so a replay at the same level seeds
// the same strokes.
// At least 3 analysis pixels: a finer layer on a small frame would seed
// more strokes than its detail can show.
int seeding_spacing(double spacing, int level) {
  const double share = new_solid_share(level);
  const double cell = std::max(3.0, spacing);
  if (share >= 1.0) return static_cast<int>(std::lround(cell));
  return static_cast<int>(std::lround(cell / std::sqrt(share)));
}

}  // namespace

ImpressionistStyle::ImpressionistStyle(std::uint64_t seed)
    : seed_(seed), fits_{SplineFit(2, 3), SplineFit(4, 5), SplineFit(8, 9), SplineFit(16, 17)} {}

void ImpressionistStyle::declare(ParamSet& params) {
  density_ = params.add_real("impressionist.density", 0.0, 1.0, 1.0, "", "fraction of the strokes drawn (fewer: faster, calmer)");
  spacing_ = params.add_real("impressionist.spacing", 0.25, 32.0, 2.0, "x stroke width",
                             "seeding cell, in its layer's stroke widths: a new stroke where a cell has none", ReadAt::ingest);
  layers_ = params.add_integer("impressionist.layers", 1, kMaxLayers, kMaxLayers,
                               "stroke sizes: broad strokes everywhere, each finer layer where the detail needs it",
                               ReadAt::ingest);
  layer_scale_ = params.add_real("impressionist.layer_scale", 0.2, 1.0, 0.5, "x",
                                 "each finer layer's stroke size, as a share of the coarser one's");
  detail_ = params.add_real("impressionist.detail", 0.0, 128.0, 8.0, "luma",
                            "a finer layer paints where the luma under a coarser stroke varies more than this "
                            "(standard deviation; 0: finer layers everywhere)",
                            ReadAt::ingest);
  detail_share_ = params.add_real("impressionist.detail_share", 0.05, 1.0, 1.0, "",
                                  "the most of the frame each finer layer covers: where the detail is greatest "
                                  "(less bounds the strokes, and so the cost, on footage that is detail everywhere)",
                                  ReadAt::ingest);
  break_distance_ = params.add_real("impressionist.break_distance", 0.0, 442.0, 50.0, "RGB",
                                    "a stroke breaks in two where its colour jumps by more than this", ReadAt::ingest);
  taper_ = params.add_integer("impressionist.taper", 0, 30, 6,
                              "size grows from 0 and shrinks back over this many frames at the ends (not at a cut)");
  length_ = params.add_real("impressionist.length", 0.002, 0.3, 0.06, "x width",
                            "the broadest layer's stroke length, in output widths");
  width_ = params.add_real("impressionist.width", 0.001, 0.15, 0.02, "x width",
                           "the broadest layer's stroke width, in output widths (paint brushes; jellybeans, leaves and "
                           "butterflies keep their own shape)");
  atlas_ = params.add_choice("impressionist.atlas",
                             {"paint", "soft", "jellybean", "leaf", "butterfly", "bristle", "flat", "file"}, 0,
                             "brush image: a paint stroke, a soft dab, jellybeans, leaves, butterflies (they flap), "
                             "a dry bristle brush, a flat brush, or the image --atlas loaded");
  gamma_r_ = params.add_real("impressionist.gamma_r", 0.2, 5.0, 1.0, "", "gamma of red");
  gamma_g_ = params.add_real("impressionist.gamma_g", 0.2, 5.0, 1.0, "", "gamma of green");
  gamma_b_ = params.add_real("impressionist.gamma_b", 0.2, 5.0, 1.0, "", "gamma of blue");
  coherence_ = params.add_real("impressionist.coherence", 0.0, 1.0, 1.0, "",
                               "1: stroke-solids that live along the flow; 0: strokes seeded anew every frame", ReadAt::ingest);
  jitter_ = params.add_real("impressionist.jitter", 0.0, 2.0, 0.3, "x width", "a stable shift of each stroke across itself");
  orientation_.smooth = params.add_integer("impressionist.orientation.smooth", 0, 3, 1, "orientation curve on knots 2, 4, 8, 16 frames apart (less turning)");
  orientation_.scale = params.add_real("impressionist.orientation.scale", 0.0, 4.0, 1.0, "x", "orientation multiplied");
  orientation_.offset = params.add_real("impressionist.orientation.offset", -180.0, 180.0, 0.0, "deg", "orientation turned");
  orientation_.noise = params.add_real("impressionist.orientation.noise", 0.0, 90.0, 0.0, "deg", "a wandering turn of each stroke, on the curve's knots");
  position_smooth_ = params.add_integer("impressionist.position.smooth", 0, 3, 0, "position curve smoothing (knots 2 .. 16 frames apart)");
  size_.scale = params.add_real("impressionist.size.scale", 0.0, 4.0, 1.0, "x", "stroke size multiplied");
  size_.offset = params.add_real("impressionist.size.offset", -0.05, 0.05, 0.0, "x width", "stroke length and width added");
  size_.noise = params.add_real("impressionist.size.noise", 0.0, 1.0, 0.0, "x", "a wandering change of each stroke's size, as a share of it");
  colour_.smooth = params.add_integer("impressionist.colour.smooth", 0, 3, 1, "colour curve smoothing (knots 2 .. 16 frames apart)");
  colour_.scale = params.add_real("impressionist.colour.scale", 0.0, 2.0, 1.0, "x", "colour multiplied");
  colour_.offset = params.add_real("impressionist.colour.offset", -128.0, 128.0, 0.0, "RGB", "colour added");
  colour_.noise = params.add_real("impressionist.colour.noise", 0.0, 128.0, 0.0, "RGB", "a wandering shift of each stroke's colour");
  seed_param_ = params.add_seed("impressionist.seed", "where new strokes start and their own size, jitter and noise "
                                "(0: the run's --seed); a new one changes only the strokes born after it", ReadAt::ingest);
}

// A stroke's end is known a frame after its last sample, at most the
// look-ahead before t reaches it (slice's `through`): a taper longer than
// L - 1 frames would start shrinking a stroke that already shows full size.
void ImpressionistStyle::time_controls(const ParamSet&, double, std::vector<TimeControl>& out) const {
  out.push_back({taper_, TimeControl::Reach::ahead, 1.0, 1.0});
}

StyleNeeds ImpressionistStyle::needs(const ParamSnapshot& params) const {
  StyleNeeds needs;
  const int smooth = std::max({params.integer(orientation_.smooth), params.integer(position_smooth_), params.integer(colour_.smooth)});
  needs.lookahead = std::max(params.integer(taper_), fit(smooth).radius());
  needs.past = needs.lookahead;
  // Strokes extend along the forward flow where it is consistent, and seeds
  // grow back along the backward flow: both directions and their mask.
  needs.analysis.flow_forward = needs.analysis.flow_backward = needs.analysis.flow_valid = true;
  needs.analysis.gradient = true;  // orientation
  return needs;
}

void ImpressionistStyle::restart() {
  std::lock_guard lock(mutex_);
  strokes_.clear();
  last_ingested_ = -1;
  shot_start_ = 0;
}

void ImpressionistStyle::end_of_stream(std::int64_t last) {
  std::lock_guard lock(mutex_);
  for (Stroke& s : strokes_) {
    if (s.ended) continue;
    s.ended = true;
    s.ended_at = last + 1;
  }
}

std::vector<Stroke> ImpressionistStyle::strokes() const {
  std::lock_guard lock(mutex_);
  return strokes_;
}

void ImpressionistStyle::ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) { grow(cube, n, params); }

void ImpressionistStyle::grow(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) {
  const FrameAnalysis& a = cube.analysis(n);
  const int w = a.width, h = a.height;
  const float break_distance = params.real(break_distance_);
  const double coherence = params[coherence_];
  const std::uint64_t seed = reseeded(seed_, params.integer(seed_param_));
  const std::int64_t life_cap = coherence >= 0.999 ? std::numeric_limits<std::int64_t>::max()
                                                   : 1 + static_cast<std::int64_t>(coherence * coherence * 200.0);
  const bool has_flow = a.computed.flow_forward && a.computed.flow_valid && !a.flow_forward.empty();
  // A new shot: a cut, the first frame ingested, or a gap in what was
  // ingested. Every stroke ends before it; none grows back across it.
  const bool starts_shot = a.cut || last_ingested_ < 0 || last_ingested_ != n - 1;
  if (starts_shot) shot_start_ = n;
  last_ingested_ = n;
  // Only this thread changes the strokes: it reads them without the lock,
  // works out the frame's growth, and takes the lock only to apply it, so
  // slice() on the main thread waits for a moment, not for the growth.

  // 1. Every live stroke extends along the forward flow, or ends, or breaks.
  steps_.assign(strokes_.size(), Step{});
  for (std::size_t i = 0; i < strokes_.size(); ++i) {
    const Stroke& s = strokes_[i];
    Step& step = steps_[i];
    if (s.ended) continue;
    step.kind = Step::end;
    if (starts_shot || !has_flow || s.last() != n - 1 || static_cast<std::int64_t>(s.samples.size()) >= life_cap) continue;
    const glm::vec2 p = s.samples.back().position;
    const glm::vec2 q = p + a.sample(a.flow_forward, p.x, p.y);
    if (!valid_at(a, p) || !inside(q, w, h)) continue;
    const glm::vec3 colour = colour_at(cube, a, q, n);
    step.sample = {q, direction_at(a, q), colour};
    // Past the break distance it breaks in two at the jump: this one ends, a new one starts there.
    step.kind = glm::length(colour - s.samples.back().colour) > break_distance ? Step::split : Step::append;
  }

  // 2. The layers' seeding cells: a share of the frame's width (the
  // layer's stroke width times `spacing`), coarser at a high quality level.
  const int layers = std::clamp(params.integer(layers_), 1, kMaxLayers);
  const double layer_scale = params[layer_scale_];
  const float detail = params.real(detail_);
  const bool has_detail = a.grey.size() == static_cast<std::size_t>(w) * h;
  if (has_detail && layers > 1 && detail > 0.0f) {
    // Summed-area tables of luma and its square: the variation under any box.
    const std::size_t stride = static_cast<std::size_t>(w) + 1;
    grey_sums_.assign(stride * (h + 1), 0.0);
    grey_squares_.assign(stride * (h + 1), 0.0);
    for (int y = 0; y < h; ++y) {
      double row = 0.0, row_squares = 0.0;
      for (int x = 0; x < w; ++x) {
        const double v = a.grey[static_cast<std::size_t>(y) * w + x];
        row += v;
        row_squares += v * v;
        grey_sums_[(y + 1) * stride + x + 1] = grey_sums_[y * stride + x + 1] + row;
        grey_squares_[(y + 1) * stride + x + 1] = grey_squares_[y * stride + x + 1] + row_squares;
      }
    }
  }
  // The luma's standard deviation over the box of half-size `half` around p.
  const auto variation = [&](glm::vec2 p, float half) {
    const std::size_t stride = static_cast<std::size_t>(w) + 1;
    const int x0 = std::clamp(static_cast<int>(p.x - half), 0, w), x1 = std::clamp(static_cast<int>(p.x + half) + 1, 0, w);
    const int y0 = std::clamp(static_cast<int>(p.y - half), 0, h), y1 = std::clamp(static_cast<int>(p.y + half) + 1, 0, h);
    const double count = static_cast<double>(x1 - x0) * (y1 - y0);
    if (count <= 0.0) return 0.0f;
    const auto box = [&](const std::vector<double>& t) {
      return t[y1 * stride + x1] - t[y0 * stride + x1] - t[y1 * stride + x0] + t[y0 * stride + x0];
    };
    const double mean = box(grey_sums_) / count;
    return static_cast<float>(std::sqrt(std::max(0.0, box(grey_squares_) / count - mean * mean)));
  };
  struct Grid {
    int spacing = 1, cells_x = 1, cells_y = 1;
    std::size_t offset = 0;          // into coverage_
    float coarser_half_length = 0;   // half the coarser layer's stroke length, analysis pixels
  };
  std::array<Grid, kMaxLayers> grids{};
  std::size_t cells = 0;
  for (int l = 0; l < layers; ++l) {
    Grid& g = grids[static_cast<std::size_t>(l)];
    const double stroke_width = params[width_] * std::pow(layer_scale, l) * w;
    g.spacing = seeding_spacing(params[spacing_] * stroke_width, cube.slot(n).quality_level);
    g.cells_x = std::max(1, w / g.spacing);
    g.cells_y = std::max(1, h / g.spacing);
    g.offset = cells;
    g.coarser_half_length = static_cast<float>(0.5 * params[length_] * std::pow(layer_scale, l - 1) * w);
    cells += static_cast<std::size_t>(g.cells_x) * g.cells_y;
  }
  // Coverage of the new frame, per layer's cell, by that layer's strokes.
  coverage_.assign(cells, 0);
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    const Step& step = steps_[i];
    if (step.kind != Step::append && step.kind != Step::split) continue;
    const int l = strokes_[i].layer;
    if (l >= layers) continue;
    const Grid& g = grids[static_cast<std::size_t>(l)];
    const glm::vec2 p = step.sample.position;
    const int cx = std::min(g.cells_x - 1, static_cast<int>(p.x) / g.spacing);
    const int cy = std::min(g.cells_y - 1, static_cast<int>(p.y) / g.spacing);
    std::uint16_t& c = coverage_[g.offset + static_cast<std::size_t>(cy) * g.cells_x + cx];
    if (c < 65535) ++c;
  }

  // 3. Seeds where a cell is empty (a finer layer's only where the detail
  // needs it), each grown backward along the backward flow (up to the
  // look-ahead, not across the shot's start) so it is there before the
  // output time.
  const std::int64_t oldest = cube.oldest();
  const int back_frames = coherence >= 0.999 ? cube.lookahead() : static_cast<int>(std::min<std::int64_t>(cube.lookahead(), life_cap - 1));
  born_.clear();
  const double detail_share = std::clamp(params[detail_share_], 0.0, 1.0);
  for (int l = 0; l < layers; ++l) {
    const Grid& g = grids[static_cast<std::size_t>(l)];
    if (l > 0 && !has_detail && detail > 0.0f) break;
    // The cells to seed: every empty one of the broadest layer; of a finer
    // layer, the empty ones where a coarser stroke would cover varied luma,
    // and of those no more than keep the layer within `detail_share` of its
    // cells, the most varied first (in cell order after: the drawing order).
    seed_cells_.clear();
    std::size_t covered = 0;
    for (int cy = 0; cy < g.cells_y; ++cy)
      for (int cx = 0; cx < g.cells_x; ++cx) {
        const std::size_t cell = static_cast<std::size_t>(cy) * g.cells_x + cx;
        if (coverage_[g.offset + cell] != 0) {
          ++covered;
          continue;
        }
        float varied = 0.0f;
        if (l > 0 && detail > 0.0f) {
          varied = variation({(cx + 0.5f) * g.spacing, (cy + 0.5f) * g.spacing}, g.coarser_half_length);
          if (varied < detail) continue;
        }
        seed_cells_.push_back({static_cast<std::uint32_t>(cell), varied});
      }
    if (l > 0) {
      const auto allowed = static_cast<std::size_t>(detail_share * static_cast<double>(g.cells_x) * g.cells_y);
      const std::size_t room = allowed > covered ? allowed - covered : 0;
      if (seed_cells_.size() > room) {
        const auto by_variation = [](const SeedCell& p, const SeedCell& q) {
          return p.variation != q.variation ? p.variation > q.variation : p.cell < q.cell;
        };
        std::nth_element(seed_cells_.begin(), seed_cells_.begin() + static_cast<std::ptrdiff_t>(room), seed_cells_.end(),
                         by_variation);
        seed_cells_.resize(room);
        std::sort(seed_cells_.begin(), seed_cells_.end(), [](const SeedCell& p, const SeedCell& q) { return p.cell < q.cell; });
      }
    }
    for (const SeedCell& seed_cell : seed_cells_) {
      const std::size_t cell = seed_cell.cell;
      const int cx = static_cast<int>(cell % static_cast<std::size_t>(g.cells_x));
      const int cy = static_cast<int>(cell / static_cast<std::size_t>(g.cells_x));
      // Layer 0 hashes the cell as before; finer layers their own range.
      const std::uint64_t key = (static_cast<std::uint64_t>(l) << 40) + cell * 2;
      const float jx = hash01(seed, static_cast<std::uint64_t>(n), key);
      const float jy = hash01(seed, static_cast<std::uint64_t>(n), key + 1);
      glm::vec2 p((static_cast<float>(cx) + jx) * g.spacing, (static_cast<float>(cy) + jy) * g.spacing);
      p = glm::min(p, glm::vec2(static_cast<float>(w - 1), static_cast<float>(h - 1)));
      const glm::vec3 colour = colour_at(cube, a, p, n);
      backward_.clear();
      glm::vec2 at = p;
      glm::vec3 at_colour = colour;
      for (int k = 1; k <= back_frames && has_flow; ++k) {
        const std::int64_t m = n - k + 1;  // from frame m to m - 1
        if (m - 1 < oldest || m <= shot_start_) break;
        const FrameAnalysis& am = cube.analysis(m);
        if (!am.computed.flow_backward || !am.computed.flow_valid || am.flow_backward.empty() || am.width != w || am.height != h) break;
        const glm::vec2 before = at + am.sample(am.flow_backward, at.x, at.y);
        // The forward flow from there must come back here: the mask of m, at m - 1's pixel.
        if (!inside(before, w, h) || !valid_at(am, before)) break;
        const FrameAnalysis& a_before = cube.analysis(m - 1);
        const glm::vec3 c = colour_at(cube, a_before, before, m - 1);
        if (glm::length(c - at_colour) > break_distance) break;
        backward_.push_back({before, a_before.computed.gradient ? direction_at(a_before, before) : glm::vec2(1, 0), c});
        at = before;
        at_colour = c;
      }
      Stroke& s = born_.emplace_back();
      s.first = n - static_cast<std::int64_t>(backward_.size());
      s.layer = l;
      s.starts_shot = s.first == shot_start_;
      s.samples.assign(backward_.rbegin(), backward_.rend());
      s.samples.push_back({p, direction_at(a, p), colour});
    }
  }

  // 4. Applied under the lock: ends, new samples, the strokes a break
  // started, then the seeds (ids in that order: the drawing order).
  std::lock_guard lock(mutex_);
  analysis_width_ = static_cast<float>(w);
  analysis_height_ = static_cast<float>(h);
  const std::size_t existing = strokes_.size();
  for (std::size_t i = 0; i < existing; ++i) {
    const Step& step = steps_[i];
    Stroke& s = strokes_[i];
    switch (step.kind) {
      case Step::none: break;
      case Step::end:
        s.ended = true;
        s.ended_at = n;
        s.ends_shot = starts_shot;
        break;
      case Step::append: s.samples.push_back(step.sample); break;
      case Step::split: {
        s.ended = true;
        s.ended_at = n;
        Stroke next;
        next.id = next_id_++;
        next.first = n;
        next.born_at = n;
        next.layer = s.layer;
        next.random = seed;
        next.seed = hash01(seed, next.id, 1);
        next.samples.push_back(step.sample);
        strokes_.push_back(std::move(next));
        break;
      }
    }
  }
  for (Stroke& s : born_) {
    s.id = next_id_++;
    s.born_at = n;
    s.random = seed;
    s.seed = hash01(seed, s.id, 1);
    strokes_.push_back(std::move(s));
  }

  // 5. Strokes the window can no longer show are dropped (ids stay in order),
  // and a long-lived stroke forgets samples older than any output time's
  // curve window can reach, so memory stays bounded over weeks.
  std::erase_if(strokes_, [&](const Stroke& s) { return s.ended && s.last() < oldest; });
  constexpr std::int64_t kKeep = 32;  // frames before the oldest (curve windows reach 17)
  for (Stroke& s : strokes_) {
    const std::int64_t keep_from = oldest - kKeep;
    if (s.first >= keep_from - 2 * kKeep) continue;  // trimmed in batches, not every frame
    const std::int64_t drop = std::min<std::int64_t>(keep_from - s.first, static_cast<std::int64_t>(s.samples.size()) - 1);
    s.samples.erase(s.samples.begin(), s.samples.begin() + drop);
    s.first += drop;
  }
}

void ImpressionistStyle::slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const {
  const float density = params.real(density_);
  // The frame-by-frame painter (coherence 0) draws each frame's strokes whole: no taper.
  const double taper = params[coherence_] >= 0.999 ? params.integer(taper_) : params.integer(taper_) * params[coherence_];
  const float size_scale = params.real(size_.scale), size_offset = params.real(size_.offset);
  const float length = params.real(length_), width = params.real(width_), jitter = params.real(jitter_);
  const float aspect = context.output_height > 0 ? static_cast<float>(context.output_width) / context.output_height : 1.0f;
  const double turn_scale = params[orientation_.scale], turn_offset = params[orientation_.offset] * kPi / 180.0;
  const float colour_scale = params.real(colour_.scale), colour_offset = params.real(colour_.offset);
  const float colour_noise = params.real(colour_.noise), size_noise = params.real(size_.noise);
  const double turn_noise = params[orientation_.noise] * kPi / 180.0;
  const glm::vec3 inverse_gamma(1.0f / params.real(gamma_r_), 1.0f / params.real(gamma_g_), 1.0f / params.real(gamma_b_));
  static constexpr Pattern kAtlases[] = {Pattern::paint_stroke, Pattern::soft_brush, Pattern::jellybean,
                                         Pattern::leaf,         Pattern::butterfly,  Pattern::bristle,
                                         Pattern::flat_brush,   Pattern::user_brush};
  const Pattern atlas = kAtlases[std::clamp(params.integer(atlas_), 0, 7)];
  // The paint brush's bristles shade its tint by 0.7 .. 1: its colour is
  // lifted by about their mean, so a stroke shows the video's brightness
  // and the strokes, not a darker copy of the picture, make the look.
  const float lift = atlas == Pattern::paint_stroke ? 1.12f : 1.0f;
  // Objects are drawn in their own proportions (width per length), or a
  // butterfly squashed to a paint stroke's 3:1 reads as a smear.
  const float object_shape = atlas == Pattern::jellybean ? 0.8f
                             : atlas == Pattern::leaf    ? 0.65f
                             : atlas == Pattern::butterfly ? 1.0f
                                                           : 0.0f;
  const SplineFit& position_fit = fit(params.integer(position_smooth_));
  const SplineFit& orientation_fit = fit(params.integer(orientation_.smooth));
  const SplineFit& colour_fit = fit(params.integer(colour_.smooth));
  batch.background = {0.0f, 0.0f, 0.0f, 1.0f};
  batch.background_video = true;  // the frame under the strokes where they leave gaps
  batch.background_time = t;

  // What the frames through floor(t) + L brought, and nothing later
  // (SliceContext::lookahead): a stroke born later is not there yet, one
  // ended later has not ended yet (an end reaches back a taper and a frame,
  // one more than the look-ahead may give), so live equals render.
  const std::int64_t through = context.lookahead < 0 ? std::numeric_limits<std::int64_t>::max()
                                                    : static_cast<std::int64_t>(std::floor(t + 1e-9)) + context.lookahead;
  const float layer_scale = params.real(layer_scale_);
  std::lock_guard lock(mutex_);
  std::size_t drawn = 0;
  // Layer by layer, coarse first (finer strokes paint over the broad ones),
  // each in birth order. Objects (jellybeans, leaves, butterflies) are the
  // broad layer's only: at a finer layer's size, packed on the detail, they
  // no longer read as themselves.
  const int layers = object_shape > 0.0f ? 1 : kMaxLayers;
  for (int layer = 0; layer < layers; ++layer) {
    const float layer_size = std::pow(layer_scale, static_cast<float>(layer));
    for (const Stroke& s : strokes_) {
      if (s.layer != layer || s.samples.empty() || s.born_at > through || s.first > through) continue;
      const bool ended = s.ended && s.ended_at <= through;
      const bool cut_end = ended && s.ends_shot;
      // Without a taper a stroke covers the half frame either side of its
      // samples. A shot's strokes cover it exactly: from its first frame on,
      // and through the frame before the cut.
      const double reach = taper > 0 ? 0.0 : 0.5;
      const double from = s.starts_shot ? static_cast<double>(s.first) : static_cast<double>(s.first) - reach;
      const double until = cut_end ? static_cast<double>(s.last()) + 1.0 : static_cast<double>(s.last()) + reach;
      if (from > t || until <= t) continue;
      if (s.seed >= density) continue;
      // Taper: 0 at birth and, once ended, at the last frame; none at a shot's ends.
      double grown = taper > 0 && !s.starts_shot ? (t - static_cast<double>(s.first)) / taper : 1.0;
      if (ended && !cut_end && taper > 0) grown = std::min(grown, (static_cast<double>(s.last()) - t) / taper);
      const auto size = static_cast<float>(std::clamp(grown, 0.0, 1.0)) * layer_size;
      if (size <= 0.0f) continue;
      const glm::vec2 position = evaluate<glm::vec2>(s, t, position_fit, through, [](const StrokeSample& x) { return x.position; });
      const glm::vec2 direction = evaluate<glm::vec2>(s, t, orientation_fit, through, [](const StrokeSample& x) { return x.direction; });
      glm::vec3 colour = lift * evaluate<glm::vec3>(s, t, colour_fit, through, [](const StrokeSample& x) { return x.colour; });
      if (colour_noise > 0.0f)
        colour += colour_noise * glm::vec3(noise_at(s.random, s, t, colour_fit.knot_spacing(), 11),
                                           noise_at(s.random, s, t, colour_fit.knot_spacing(), 12),
                                           noise_at(s.random, s, t, colour_fit.knot_spacing(), 13));
      colour = glm::clamp(colour * colour_scale + colour_offset, 0.0f, 255.0f) / 255.0f;
      colour = glm::pow(colour, inverse_gamma);
      double angle = 0.5 * std::atan2(direction.y, direction.x) * turn_scale + turn_offset;
      if (turn_noise > 0.0) angle += turn_noise * noise_at(s.random, s, t, orientation_fit.knot_spacing(), 21);
      Sprite& sprite = batch.sprites.emplace_back();
      // Analysis pixels to output space; the jitter shifts the stroke across itself.
      const float across = (s.seed * 2.0f - 1.0f) * jitter * width;
      const glm::vec2 normal(-std::sin(static_cast<float>(angle)), std::cos(static_cast<float>(angle)));
      sprite.centre = glm::vec2(position.x / analysis_width_, position.y / analysis_height_) + normal * glm::vec2(across, across * aspect);
      float variation = 0.75f + 0.5f * hash01(s.random, s.id, 2);
      if (size_noise > 0.0f) variation *= std::max(0.0f, 1.0f + size_noise * noise_at(s.random, s, t, position_fit.knot_spacing(), 31));
      const float along = (length * variation * size_scale + size_offset) * size;
      sprite.size = glm::vec2(along, (object_shape > 0.0f ? along * object_shape
                                                           : (width * variation * size_scale + size_offset) * size) *
                                         aspect);
      if (atlas == Pattern::butterfly) {  // wings flap: a beat every 6 frames, each its own phase
        const double phase = (t - static_cast<double>(s.first)) / 6.0 + s.seed;
        sprite.size.y *= static_cast<float>(0.3 + 0.7 * std::abs(std::cos(kPi * phase)));
      }
      sprite.angle = static_cast<float>(-angle);  // counter-clockwise on screen; the field's angles turn clockwise (y down)
      sprite.colour = glm::vec4(colour, 1.0f);
      sprite.material = Material::atlas;
      sprite.atlas = atlas;
      ++drawn;
    }
  }
  drawn_ = drawn;
}

}  // namespace cubism::live
