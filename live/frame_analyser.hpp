// Per-frame analysis on the analysis thread (docs/architecture.md, "Analysis"), at an
// analysis resolution independent of the output: optical flow forward,
// backward or both with DIS seeded by the previous flow, and their
// forward-backward consistency mask; orientation and gradient magnitude;
// curvature; local colour variance (importance, kept raw); the summed-area
// layer of variance and colour; a low-pass colour. Only what `needs` asks
// for is computed.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "live/param_set.hpp"
#include "live/stage_times.hpp"
#include "live/video_cube.hpp"

namespace cv {
class Mat;
class DISOpticalFlow;
}  // namespace cv

namespace cubism::live {

// The `analysis.*` parameters (read when a frame is ingested).
struct AnalysisSettings {
  int height = 320;             // analysis rows at most
  int flow_preset = 0;          // 0 ultrafast, 1 fast, 2 medium (DIS presets)
  int flow_height = 240;        // flow computed at most this many rows (a whole fraction of the analysis size)
  int variance_radius = 2;      // importance window: (2r + 1)^2 pixels
  int lowpass_radius = 6;       // spatial blur of the low-pass colour (Gaussian, sigma r / 2)
  double lowpass_temporal = 0;  // 0..0.95: how much of the previous frame's low-pass stays
  double cut_threshold = 0.5;   // FrameAnalysis::cut_score above this is a cut; 1: never
};

struct AnalysisParamIds {
  ParamId height = -1, flow_height = -1, flow_preset = -1, variance_radius = -1, lowpass_radius = -1, lowpass_temporal = -1,
          cut_threshold = -1;
  ParamId overlay = -1, overlay_opacity = -1;  // `--show analysis` (read when slicing)
  AnalysisSettings read(const ParamSnapshot& params) const;
};
// Declares the `analysis.*` section once per run (every style shares it).
AnalysisParamIds declare_analysis_params(ParamSet& params, int default_height = 320);
// The ids of an already declared section (any missing stays -1: its default applies).
AnalysisParamIds find_analysis_params(const ParamSet& params);

// Shot cuts: how two frames' cut signatures differ, each part 0 (alike) ..
// 1 (nothing alike). `structure`: the cells' normalised luma (where things
// are: motion moves a few cells' worth, a cut all of them); `colour`: the
// gain-normalised colour histograms (what is there, wherever it is: motion
// keeps it, a cut to another place changes it); `difference` their
// geometric mean, high only when both are. Neither part sees a flash, a fade
// or an exposure change (both are normalised for the frame's brightness).
// The cut score is how far `difference` rises above the shot's usual
// difference (its motion): FrameAnalyser::analyse.
struct CutParts {
  float structure = 0.0f, colour = 0.0f, difference = 0.0f;
};
CutParts cut_parts(const FrameAnalysis::CutSignature& before, const FrameAnalysis::CutSignature& now);

class FrameAnalyser {
 public:
  FrameAnalyser();
  ~FrameAnalyser();
  FrameAnalyser(const FrameAnalyser&) = delete;
  FrameAnalyser& operator=(const FrameAnalyser&) = delete;

  // Fills `out` from `frame`, reusing out's buffers (no allocation once
  // sized). `previous` is frame n-1's analysis, or nullptr for the first
  // frame; when it is the analysis this analyser wrote last, what it kept of
  // it (its luma and flows at the flow's size) is used instead of being made
  // again from its fields. `sums` receives the frame's summed-area values
  // (variance, R, G, B per analysis pixel) when needs.importance or
  // needs.colour_sums. `times` (optional) records each part: flow, gradient
  // (with curvature), importance (with the summed-area values), lowpass; the
  // cube's add_sums is the `sat` part. The cut signature and score are
  // computed whatever `needs` asks (FrameAnalysis::cut): frame n's against
  // `previous`'s, none for the first frame.
  void analyse(const capture::Frame& frame, const AnalysisNeeds& needs, const AnalysisSettings& settings,
               const FrameAnalysis* previous, FrameAnalysis& out, std::vector<std::uint32_t>& sums,
               StageTimes* times = nullptr);

  // Sizes (and so maps and zeroes) the fields of `out` that analyse writes
  // for `needs` at width x height analysis pixels, ahead of the frames:
  // a cube's slots sized before a show starts cost its first frames no
  // more than any later one (the first writes into fresh memory fault it
  // in, twice the cost of the analysis itself at 640x480, measured).
  static void size_fields(const AnalysisNeeds& needs, int width, int height, FrameAnalysis& out);

  // The analysis of a frame whose pixels are `previous`'s (one standing in
  // for a frame the source skipped): every field `previous` computed, the
  // same, and no motion: the flows zero, every pixel consistent, no cut. A copy
  // into out's buffers (no allocation once sized), a small part of an
  // analysis' cost. The summed-area layer is the cube's (repeat_sums).
  static void repeat(const FrameAnalysis& previous, FrameAnalysis& out);

 private:
  struct Scratch;  // OpenCV images and the DIS instances, reused frame to frame
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace cubism::live
