// Per-frame features computed on the analysis thread, at an analysis
// resolution independent of the output (the input scaled to at most
// `max_height` rows). Today: luma and mean colour; optical flow,
// orientation, curvature and importance join here.
#pragma once

#include "live/video_cube.hpp"

namespace cubism::live {

class FrameAnalyser {
 public:
  explicit FrameAnalyser(int max_height = 320) : max_height_(max_height) {}

  // Fills `out` from `frame`, reusing out's buffers (no allocation once sized).
  void analyse(const capture::Frame& frame, FrameAnalysis& out) const;

 private:
  int max_height_;
};

}  // namespace cubism::live
