// Cubist diamonds (Video Cubism section 3.2.1), live: the cells of a 3D
// Voronoi diagram whose seeds live in space-time; each output frame is a
// slice of it, so a cell is born small, grows and shrinks as the slice
// passes its seed.
//
// Seeds are placed as frames arrive: each new frame's slab [n, n + 1) is
// split, kd-tree fashion, into `voronoi.seeds` strata of equal importance
// (from the summed-area table, importance blended uniform <-> variance by
// `voronoi.importance_blend`), and each stratum gets one seed, placed
// within it by importance (a jittered inverse-CDF draw) at a jittered time.
// Above a blend of 0.5 the split favours detail more than its share: the
// seeds of a box go to its parts by their importance raised to a power
// rising from 1 (blend 0.5) to 2 (blend 1), measured as volume x (mean
// density)^power, so busy parts get more seeds than their importance says
// and flat ones fewer (detail_power).
// A seed's colour (`voronoi.colour`): `seed`, the local mean colour around
// it in its own frame (colour SAT); `slice` (the default), the low-pass
// colour at the seed's position at the slice time t: the mean colour of a
// space-time box around it (colour SAT), half its stratum across (at least
// 3 x 3 pixels), over frames round(t) - 2 .. round(t) + 2 of its shot
// (kColourFrames; fewer where the look-ahead is shorter). A cell follows
// the video under it, so a subject stays readable, and the box's extent
// in time keeps an edge passing the seed from flashing the cell. The
// style works out each seed's colour at every frame g it can be drawn at
// once frame g + 2 is ingested (the frames round(t) + 2 <= floor(t) + L),
// so the slice stays pure in t. With
// `voronoi.follow_flow` a seed also carries its path along the optical flow
// through the look-ahead, and its cell moves with it.
//
// A frame analysed at a quality level from kFewerSolidsLevel on
// (live/quality.hpp: the analysis fell behind) gets that level's share of
// the seeds, stratified as ever (larger cells in its slab); the count a
// change is judged by stays `voronoi.seeds`, so a level is no reseeding.
//
// The jitters are drawn from the seed (--seed, and `voronoi.seed` read at
// ingest: live/stable_random.hpp `reseeded`).
//
// A change of the seeding parameters (voronoi.seeds, importance_blend,
// seed: the `reseed` action) reseeds only the frames whose seeds no output
// time has drawn: frames after t + slab (t the last output time possible at
// that ingest, N - L - 1), so what is on screen never jumps: the new seeds
// grow in from the slab's far edge.
//
// Shot cuts (FrameAnalysis::cut): each frame belongs to the shot of the
// latest cut at or before it, and a slice at t draws only the seeds of
// floor(t)'s shot, so the old shot's cells end at the cut and the new
// shot's, from the frames after it, fill the picture from the cut frame
// on (the nearest seed of every pixel is one of them: no holes, no raw video).
//
// Drawn as one distance-field sprite per seed within the slab around t: a
// disc whose fragments carry the exact 3D distance to the seed, the depth
// test keeping the nearest (render/Renderer, shaders/sprite_distance.frag);
// lines between the cells are a pass of its own over that distance field
// (kEdgesPass, shaders/voronoi_edges.frag).
//
// Threads: ingest (analysis thread) is the only writer of the seeds and
// holds the lock only to swap a frame's seeds in; slice (main thread) reads
// under the same lock.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <mutex>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "live/style.hpp"

namespace cubism::live {

struct VoronoiSeed {
  glm::vec2 position{0};  // output space [0,1]^2 at the seed's own time
  double time = 0.0;      // cube time, frames: its frame plus a jitter in [0, 1)
  glm::vec3 colour{0};    // 0..255, the local mean around it
  glm::vec2 box{1.0f};    // half extent of the box its slice colour is the mean of, analysis pixels
  std::uint64_t id = 0;   // frame * kMaxSeeds + its stratum: stable, unique
};

// The seeds of the frames held, binned in 3D: one bin per frame, and inside
// it a coarse spatial grid (seeds ordered by grid cell), so the seeds near
// any box of space-time are found without visiting the rest.
class SeedIndex {
 public:
  static constexpr int kGrid = 8;  // spatial bins per side of a frame

  // Frames [n - capacity + 1, n] are kept; older bins are reused.
  explicit SeedIndex(int capacity = 1);
  void reset(int capacity);

  // Replaces frame n's seeds; `shot` is the first frame of its shot.
  void assign(std::int64_t n, const std::vector<VoronoiSeed>& seeds, std::int64_t shot);
  bool holds(std::int64_t n) const;
  // The first frame of held frame n's shot; -1 for a frame not held.
  std::int64_t shot(std::int64_t n) const { return holds(n) ? bin(n).shot : -1; }
  std::int64_t newest() const { return newest_; }

  // Calls f(seed, frame) for every seed in frames [t0, t1] whose position
  // lies in [x0, x1] x [y0, y1] (output space), in frame then grid order.
  template <typename F>
  void for_each(float x0, float x1, float y0, float y1, std::int64_t t0, std::int64_t t1, F&& f) const;

 private:
  struct Bin {
    std::int64_t frame = -1;
    std::int64_t shot = -1;
    std::vector<VoronoiSeed> seeds;            // ordered by grid cell
    std::array<std::uint32_t, kGrid * kGrid + 1> cell_start{};  // seeds of cell c: [cell_start[c], cell_start[c + 1])
  };
  static int cell_of(float v) { return v <= 0.0f ? 0 : v >= 1.0f ? kGrid - 1 : static_cast<int>(v * kGrid); }
  Bin& bin(std::int64_t n) { return bins_[static_cast<std::size_t>(n % static_cast<std::int64_t>(bins_.size()))]; }
  const Bin& bin(std::int64_t n) const {
    return bins_[static_cast<std::size_t>(n % static_cast<std::int64_t>(bins_.size()))];
  }

  std::vector<Bin> bins_;
  std::int64_t newest_ = -1;
};

template <typename F>
void SeedIndex::for_each(float x0, float x1, float y0, float y1, std::int64_t t0, std::int64_t t1, F&& f) const {
  const int cx0 = cell_of(x0), cx1 = cell_of(x1), cy0 = cell_of(y0), cy1 = cell_of(y1);
  for (std::int64_t n = t0; n <= t1; ++n) {
    if (!holds(n)) continue;
    const Bin& b = bin(n);
    for (int cy = cy0; cy <= cy1; ++cy)
      for (std::uint32_t i = b.cell_start[static_cast<std::size_t>(cy * kGrid + cx0)];
           i < b.cell_start[static_cast<std::size_t>(cy * kGrid + cx1 + 1)]; ++i) {
        const VoronoiSeed& s = b.seeds[i];
        if (s.position.x >= x0 && s.position.x <= x1 && s.position.y >= y0 && s.position.y <= y1) f(s, n);
      }
  }
}

class VoronoiStyle final : public Style {
 public:
  static constexpr int kMaxSeeds = 512;  // seeds per frame, at most
  static constexpr int kColourFrames = 2;  // `slice` colour: frames either side of round(t) in its box
  // Lines where cells meet (voronoi.edges > 0), from the distance field the
  // cells leave: u_pass[0].x their width in output pixels, u_pass[1] their colour.
  static constexpr PassProgram kEdgesPass{"voronoi_edges.frag", PassStage::distance_field};
  explicit VoronoiStyle(std::uint64_t seed);

  std::string_view name() const override { return "voronoi"; }
  std::string_view description() const override { return "Cubist diamonds: slices of 3D Voronoi cells"; }
  void declare(ParamSet& params) override;
  StyleNeeds needs(const ParamSnapshot& params) const override;
  void time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const override;
  void ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) override;
  void restart() override;
  void end_of_stream(std::int64_t last) override;
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

  // The strata of one frame: `count` boxes (analysis pixels) of equal
  // importance within `whole` for `blend`, kd-split along the longer side.
  static void stratify(const VideoCube& cube, const CubeBox& whole, int count, double blend, std::vector<CubeBox>& out);
  // How strongly a blend favours detail in the split: 1 up to blend 0.5
  // (seeds in proportion to importance), rising to 2 at blend 1.
  static double detail_power(double blend) { return 1.0 + std::max(0.0, 2.0 * blend - 1.0); }

  // The time part of the 3D distance of a seed dt frames from the slice:
  // k dt near it, growing without bound as |dt| nears the slab's edge
  // (k dt / (1 - (dt / slab)^8)), so a seed entering the slab starts with
  // a cell of size 0 instead of popping in with a grown one.
  static float time_distance(double dt, float k, int slab);

  // Tests and stats: copies of the seeds of frames [t0, t1]; a seed's
  // position at cube time t (its path, when it follows the flow, scaled by
  // `follow`); the largest 3D radius the last slice drew a cell with.
  std::vector<VoronoiSeed> seeds(std::int64_t t0, std::int64_t t1) const;
  glm::vec2 position_at(const VoronoiSeed& seed, double t, float follow) const;
  // The colour a seed's cell shows at slice time t for `voronoi.colour`
  // slice: its low-pass colour at frame round(t) (floor(t) where round(t)
  // is in another shot); its own colour where that is not known.
  // box_colour: that low-pass colour at frame g, from the frames the cube
  // holds up to `newest` (the mean over the seed's box at its position at
  // g, frames g +- colour_frames_ within g's shot).
  glm::vec3 colour_at(const VoronoiSeed& seed, double t) const;
  glm::vec3 box_colour(const VideoCube& cube, const VoronoiSeed& seed, std::int64_t g, std::int64_t newest,
                       float follow) const;
  int colour_frames() const { return colour_frames_; }
  float drawn_radius() const { return drawn_radius_; }
  std::size_t drawn() const { return drawn_; }

 private:
  // The seeds of frame n for the current seeding parameters (deterministic).
  void seed_frame(const VideoCube& cube, std::int64_t n, int count, double blend, std::uint64_t seed,
                  std::vector<VoronoiSeed>& out);
  // Follows the flow: backward from each new seed through the held frames,
  // and every held seed forward into frame n.
  void grow_paths(const VideoCube& cube, std::int64_t n);
  // Path positions of `seed` from its frame back to `low` and forward to
  // `high` (clamped to the reach and the frames the cube holds).
  void trace_path(const VideoCube& cube, const VoronoiSeed& seed, std::int64_t low, std::int64_t high);

  std::uint64_t seed_;
  ParamId seed_count_ = -1, blend_ = -1, slab_ = -1, radius_ = -1, auto_radius_ = -1, time_scale_ = -1;
  ParamId show_holes_ = -1, edges_ = -1, texture_ = -1, texture_strength_ = -1, saturation_ = -1, follow_flow_ = -1;
  ParamId seed_param_ = -1, colour_ = -1;

  mutable std::mutex mutex_;
  SeedIndex index_;
  // Paths along the flow: for the seed of stratum k of frame f, row
  // (f mod capacity) * kMaxSeeds + k holds its positions (output space) at
  // frames f - reach .. f + reach; NaN where not (yet) known.
  std::vector<glm::vec2> paths_;
  int path_reach_ = 0;   // min(L, 31): no slab reaches further
  // Low-pass colours: the same rows, at frames f - colour_reach_ ..
  // f + colour_reach_ (a slab of at most 30 draws its seeds at round(t) up
  // to 31 frames either side); NaN where not (yet) known.
  std::vector<glm::vec3> colours_;
  int colour_reach_ = 0;
  glm::vec3* colour_row(std::uint64_t id);
  const glm::vec3* colour_row(std::uint64_t id) const { return const_cast<VoronoiStyle*>(this)->colour_row(id); }
  int colour_frames_ = 0;  // kColourFrames, or fewer where L is shorter (at most L - 1)
  // Works out frame g's low-pass colour into the seed's row.
  void fill_colour(const VideoCube& cube, const VoronoiSeed& seed, std::int64_t g, std::int64_t newest, float follow);
  const VideoCube* cube_ = nullptr;  // the last ingest's, for end_of_stream
  float follow_ingested_ = 0.0f;
  int path_frames_ = 1;  // frames of paths kept: those an output time can still draw
  glm::vec2* path_row(std::uint64_t id);
  const glm::vec2* path_row(std::uint64_t id) const;
  std::int64_t last_ingested_ = -1;
  int lookahead_ = 0;
  int seeded_count_ = -1;                // seeding parameters of the newest frame
  double seeded_blend_ = -1.0;
  std::uint64_t seeded_seed_ = 0;
  float analysis_width_ = 1.0f, analysis_height_ = 1.0f;
  mutable float drawn_radius_ = 0.0f;
  mutable std::size_t drawn_ = 0;
  // Analysis-side scratch, kept between frames.
  std::vector<CubeBox> strata_;
  std::vector<VoronoiSeed> fresh_;
};

}  // namespace cubism::live
