// A 3D summed-area table over the frames of the cube, kept as a ring: each
// frame adds one layer, P_n(x, y) = sum over frames m <= n, x' < x, y' < y
// of the frame's values. Any box sum over (x0..x1, y0..y1, t0..t1) inside the
// window is eight lookups. Values are integers and the sums are unsigned
// 64-bit arithmetic modulo 2^64: P itself may wrap over hours of frames,
// yet every box difference is exact whenever the true box sum fits in 64
// bits (it does by far for any box in the window). No drift, no float.
//
// Layers are (width + 1) x (height + 1): a row and a column of zeros.
// Analysis thread writes; readers must not read a layer being rewritten
// (frames older than the window are). Box queries are O(1).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace cubism::live {

class SummedAreaRing {
 public:
  // `frames`: how many consecutive frames' boxes can be asked for; the ring
  // holds one more layer (the one before the oldest frame). `channels`
  // values per pixel (e.g. variance, R, G, B).
  SummedAreaRing(int width, int height, int channels, int frames);

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  int frames() const { return frames_; }

  // Frame n's values, width * height * channels, interleaved; n must be the
  // frame after the last one pushed (or the first of a fresh ring: any n).
  // One frame's work: its 2D prefix sums plus the previous layer.
  void push(std::int64_t n, std::span<const std::uint32_t> values);

  std::int64_t newest() const { return newest_; }
  // Oldest frame whose boxes can still be asked for.
  std::int64_t oldest() const;

  // The sum of channel c over x in [x0, x1), y in [y0, y1), frames in [t0, t1]
  // (inclusive; clamped to oldest()..newest() and to the frame).
  std::uint64_t box_sum(int c, int x0, int x1, int y0, int y1, std::int64_t t0, std::int64_t t1) const;

 private:
  const std::uint64_t* layer(std::int64_t n) const;
  std::uint64_t corner(const std::uint64_t* layer, int c, int x, int y) const {
    return layer[(static_cast<std::size_t>(y) * (width_ + 1) + x) * channels_ + c];
  }

  int width_, height_, channels_, frames_;
  std::vector<std::uint64_t> layers_;  // (frames_ + 1) layers
  std::vector<std::uint64_t> row_;     // one row's running sums, per channel
  std::int64_t first_ = -1, newest_ = -1;
};

}  // namespace cubism::live
