// Impressionist stroke-solids (Video Cubism section 3.1), grown live: a
// stroke is a path through the cube, one sample a frame (position,
// orientation, colour). At each new frame every live stroke extends along
// the forward flow and ends where it leaves the frame, fails the flow's
// consistency mask, or meets a colour jump (it breaks in two there); new
// strokes are seeded where the frame is thinly covered and grown backward
// along the backward flow up to the look-ahead, so they exist before the
// output time reaches them. Size tapers from 0 at both ends.
//
// Layered, as a painter works: layer 0's broad strokes cover the whole
// frame; each finer layer (its strokes `layer_scale` times the size) is
// seeded only where the luma under a coarser stroke there varies more
// than one colour can show (`detail`), so flat regions keep broad marks and edges
// get fine ones. Sizes and seeding cells are shares of the frame's width,
// so the look is the same at any input size.
//
// Shots: at a cut (FrameAnalysis::cut of frame n), and at the first frame
// ingested, every live stroke ends at n - 1 at full size, and the strokes
// seeded at n, which cannot grow back across the cut, are drawn fully
// grown from n: no frame around a cut shows the bare video.
//
// Drawn as one tinted brush sprite per stroke crossing t, layer by layer
// (coarse first), each layer in birth order, its parameters read through
// quadratic B-spline curves (live/spline_fit.hpp). A frame analysed at a
// quality level from kFewerSolidsLevel on (live/quality.hpp) is seeded on
// coarser cells: about the level's share of the new strokes.
//
// A stroke's random choices (where in its cell it starts, its size
// variation, jitter and noise curves) come from the seed in force when it
// was born (--seed, and `impressionist.seed` read at ingest:
// live/stable_random.hpp `reseeded`), kept with it: a new seed (the
// `reseed` action) changes the strokes born after it, and no stroke on
// screen jumps.
//
// Threads: ingest (analysis thread) is the only writer of the strokes; it
// works out a frame's growth without the lock and holds it only to apply
// it. slice (main thread) reads them under the same lock.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <mutex>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "live/spline_fit.hpp"
#include "live/style.hpp"

namespace cubism::live {

struct StrokeSample {
  glm::vec2 position{0};  // analysis pixels
  glm::vec2 direction{1, 0};  // orientation as a doubled-angle unit vector (cos 2a, sin 2a)
  glm::vec3 colour{0};    // 0..255
};

struct Stroke {
  std::uint64_t id = 0;          // birth order: the drawing order
  std::int64_t first = 0;        // frame of samples.front()
  bool ended = false;            // no more samples will come; its last frame is first + samples.size() - 1
  std::int64_t born_at = 0;      // the frame whose ingest made it
  std::int64_t ended_at = 0;     // once ended: the frame whose ingest ended it (the end of the stream: the last + 1)
  int layer = 0;                 // 0 the coarsest; drawn coarse first
  bool starts_shot = false;      // its first frame begins a shot: drawn fully grown from it, no taper in
  bool ends_shot = false;        // ended by a cut: drawn fully grown through its last frame, no taper out
  float seed = 0.0f;             // 0..1, stable per stroke (density, size variation)
  std::uint64_t random = 0;      // the style's seed at its birth: its noise and size variation
  std::vector<StrokeSample> samples;
  std::int64_t last() const { return first + static_cast<std::int64_t>(samples.size()) - 1; }
};

class ImpressionistStyle final : public Style {
 public:
  static constexpr int kMaxLayers = 3;  // stroke sizes, coarse to fine
  explicit ImpressionistStyle(std::uint64_t seed);

  std::string_view name() const override { return "impressionist"; }
  std::string_view description() const override { return "impressionist stroke-solids"; }
  void declare(ParamSet& params) override;
  StyleNeeds needs(const ParamSnapshot& params) const override;
  void time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const override;
  void ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) override;
  void end_of_stream(std::int64_t last) override;
  void restart() override;
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

  // Tests and stats: a copy of the strokes, and how many the last slice drew.
  std::vector<Stroke> strokes() const;
  std::size_t drawn() const { return drawn_; }

 private:
  struct Curve {  // a parameter's curve controls
    ParamId smooth = -1, scale = -1, offset = -1, noise = -1;
  };
  // Grows the strokes into frame n: extension, breaks, ends, seeds, backward growth.
  void grow(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params);
  const SplineFit& fit(int smooth) const { return fits_[static_cast<std::size_t>(std::clamp(smooth, 0, 3))]; }

  std::uint64_t seed_;
  std::array<SplineFit, 4> fits_;  // smoothing levels 0..3: knots every 2, 4, 8, 16 frames
  ParamId density_ = -1, spacing_ = -1, break_distance_ = -1, taper_ = -1, length_ = -1, width_ = -1;
  ParamId atlas_ = -1, gamma_r_ = -1, gamma_g_ = -1, gamma_b_ = -1, coherence_ = -1, jitter_ = -1;
  Curve orientation_, size_, colour_;  // size_ has scale and offset only: its curve is the taper
  ParamId position_smooth_ = -1, seed_param_ = -1;
  ParamId layers_ = -1, layer_scale_ = -1, detail_ = -1, detail_share_ = -1;

  mutable std::mutex mutex_;
  std::vector<Stroke> strokes_;  // by id
  std::uint64_t next_id_ = 0;
  std::int64_t last_ingested_ = -1;
  std::int64_t shot_start_ = 0;  // the newest frame that begins a shot (a cut, or the first ingested)
  float analysis_width_ = 1.0f, analysis_height_ = 1.0f;  // of the frames the strokes live in
  mutable std::size_t drawn_ = 0;
  // Analysis-side scratch for a frame's growth, kept between frames.
  struct Step {
    enum Kind : std::uint8_t { none, end, append, split } kind = none;
    StrokeSample sample;
  };
  std::vector<Step> steps_;              // one per stroke: what the new frame does to it
  std::vector<Stroke> born_;             // the frame's seeds, grown backward
  std::vector<StrokeSample> backward_;
  std::vector<double> grey_sums_, grey_squares_;  // summed-area tables of the newest frame's luma
  std::vector<std::uint16_t> coverage_;  // strokes per seeding cell at the newest frame, layer after layer
  struct SeedCell {
    std::uint32_t cell = 0;  // in its layer's grid
    float variation = 0;     // the luma's deviation under a coarser stroke there
  };
  std::vector<SeedCell> seed_cells_;  // the newest frame's cells to seed, one layer at a time
};

}  // namespace cubism::live
