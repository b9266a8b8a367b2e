// Adaptive quality (docs/architecture.md, "Quality under load"): when the
// analysis falls behind capture, the latency stays the look-ahead and the
// analysis gives way, in steps, before a frame is dropped. The controller
// decides from one measurement a frame; a decision takes effect from the
// next frame the analysis takes, and is recorded with that frame's cube
// index, so a replay makes it at the very same frame.
#pragma once

#include <cstdint>

#include "live/frame_analyser.hpp"

namespace cubism::live {

// Live: `automatic` (the default) lets the controller decide; `fixed`
// keeps level 0. Render: fixed, unless it replays a log holding decisions
// (then it follows them).
enum class QualityMode : std::uint8_t { fixed, automatic };

// One decision: from cube frame `frame` on, the analysis runs at `level`.
struct QualityDecision {
  std::int64_t frame = 0;
  int level = 0;
};

// Level 0 is the settings as given; each level above is cheaper:
//   1: the fastest flow preset, the flow at most half its rows;
//   2: the flow at most a quarter of its rows;
//   3: the flow at its smallest (60 rows), a narrower low-pass blur.
// The analysis size (analysis.height) never changes: the summed-area
// tables and every field keep their size, only how they are made changes.
inline constexpr int kQualityLevels = 4;
AnalysisSettings at_quality(AnalysisSettings settings, int level);

// From this level on the styles also seed fewer new solids a frame (new
// strokes, new seeds): level 1 only cheapens the flow.
inline constexpr int kFewerSolidsLevel = 2;

// The share of a frame's new solids a style seeds at `level` (the level
// its frame was analysed at, CubeSlot::quality_level): 1 below
// kFewerSolidsLevel (exactly as at level 0), halved at each level from
// there (0.5 at 2, 0.25 at 3); a level out of range counts as the nearest.
// A style thins deterministically, by the frame and the solid's identity
// only, so a replay that follows the logged levels seeds the same solids.
double new_solid_share(int level);

// Steps down fast and up slowly, deterministically in its measurements.
// A measurement is the frame's lateness: how long after its capture the
// analysis was done with it, in frame periods (0.3: on time, with room;
// above 1: the next frame was already waiting; a dropped frame counts as
// far behind).
class QualityController {
 public:
  // Behind: at least this late on kBehindFrames frames in a row: a step down.
  static constexpr double kBehind = 0.8;
  static constexpr int kBehindFrames = 2;
  // Far behind (a frame waited for the one before it): a step down at once.
  static constexpr double kFarBehind = 1.5;
  // After a step down, the next waits this many frames (the cheaper
  // analysis takes a frame or two to show in the measurements).
  static constexpr int kSettleFrames = 3;
  // At ease: at most this late on kEaseFrames frames in a row: a step up.
  static constexpr double kEase = 0.45;
  static constexpr int kEaseFrames = 75;

  // One frame's lateness (NaN or negative counts as on time: a source
  // without capture times). Returns the level for the next frame.
  int observe(double lateness);
  int level() const { return level_; }
  std::int64_t changes() const { return changes_; }

 private:
  int level_ = 0;
  int behind_run_ = 0;
  int ease_run_ = 0;
  int settle_ = 0;
  std::int64_t changes_ = 0;
};

}  // namespace cubism::live
