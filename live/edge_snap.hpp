// Snapping a shard line onto the strongest straight edge near it: the
// authoring tool's "snap to edge". Each endpoint slides along the line's
// normal, up to `reach` of the frame's width either way; the pair whose
// line crosses the most contrast wins (the mean, at 64 points along the
// line inside the frame, of the luma difference across it, 1 px each side).
// A coarse search in 2 px steps, then 0.5 px about the best.
#pragma once

#include "capture/frame.hpp"
#include "live/shard_set.hpp"

namespace cubism::live {

// The contrast across the segment a..b (output space, [0,1]^2 over the
// frame): luma 0..255, 0 where no point of it lies inside the frame.
double contrast_across(const capture::PixelBuffer& frame, glm::dvec2 a, glm::dvec2 b);

// `line` moved onto the strongest edge within reach (its t kept); the line
// itself when nothing within reach crosses more contrast.
LineKey snap_to_edge(const capture::PixelBuffer& frame, const LineKey& line, double reach = 0.05);

}  // namespace cubism::live
