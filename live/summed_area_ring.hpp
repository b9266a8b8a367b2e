// A 3D summed-area table over the frames of the cube, kept as a ring: each
// frame adds one layer, P_n(x, y) = sum over frames m <= n, x' < x, y' < y
// of the frame's values. Any box sum over (x0..x1, y0..y1, t0..t1) inside the
// window is eight lookups. Values are integers and the sums are unsigned
// arithmetic modulo 2^bits of the cell: P itself may wrap over hours of
// frames, yet every box difference is exact whenever the true box sum fits
// in the cell (callers pick the cell so that the whole window's does: 64
// bits for variance, 32 for 8-bit colour when width * height * frames * 255
// < 2^32). No drift, no float.
//
// Layers are (width + 1) x (height + 1): a row and a column of zeros.
// Analysis thread writes; readers must not read a layer being rewritten
// (frames older than the window are). Box queries are O(1). The layers are
// made once, uninitialised (every cell of a layer is written before it is
// read), so making even a large ring touches no memory; clear() starts the
// ring afresh in the same memory. Throws std::bad_alloc if the memory
// cannot be mapped.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace cubism::live {

template <typename Cell>
class BasicSummedAreaRing {
 public:
  // `frames`: how many consecutive frames' boxes can be asked for; the ring
  // holds one more layer (the one before the oldest frame). `channels`
  // values per pixel.
  BasicSummedAreaRing(int width, int height, int channels, int frames);

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  int frames() const { return frames_; }

  // Frame n's values: width * height pixels of `stride` interleaved values,
  // of which this ring takes `channels` from `first` on. n must be the frame
  // after the last one pushed (or the first of a fresh ring: any n). One
  // frame's work: its 2D prefix sums plus the previous layer.
  void push(std::int64_t n, std::span<const std::uint32_t> values, int stride, int first = 0);
  void push(std::int64_t n, std::span<const std::uint32_t> values) { push(n, values, channels_, 0); }
  // Frame n (the one after the newest pushed) has the newest frame's values
  // again: its layer is the newest plus the newest's own part (the newest
  // less the layer before it, zero before the first), cell by cell, exactly
  // as push() of the same values gives. Needs no values: a frame that
  // stands in for a skipped one repeats its predecessor's.
  void repeat(std::int64_t n);

  std::int64_t newest() const { return newest_; }
  // Oldest frame whose boxes can still be asked for.
  std::int64_t oldest() const;
  // Whether frame n's layer is held (n in oldest()..newest()).
  bool holds(std::int64_t n) const { return newest_ >= 0 && n <= newest_ && n >= oldest(); }
  // Maps every layer's memory now (the kernel zeroes it) rather than at
  // the first push into it: for a ring made before a show starts, so that
  // its first frames cost what every later one does.
  void map_now();
  // Forgets every layer (the next push may be any frame); keeps the memory.
  void clear() { first_ = newest_ = -1; }

  // The sum of channel c over x in [x0, x1), y in [y0, y1), frames in [t0, t1]
  // (inclusive; clamped to oldest()..newest() and to the frame).
  std::uint64_t box_sum(int c, int x0, int x1, int y0, int y1, std::int64_t t0, std::int64_t t1) const;

 private:
  const Cell* layer(std::int64_t n) const;
  Cell corner(const Cell* layer, int c, int x, int y) const {
    return layer[(static_cast<std::size_t>(y) * (width_ + 1) + x) * channels_ + c];
  }

  int width_, height_, channels_, frames_;
  struct Unmap {
    std::size_t bytes;
    void operator()(Cell* cells) const;
  };
  // (frames_ + 1) layers, uninitialised until pushed, in transparent huge
  // pages where the kernel gives them (a first push into a layer takes a
  // few hundred page faults instead of a few thousand).
  std::unique_ptr<Cell[], Unmap> layers_;
  std::vector<Cell> row_;     // one row's running sums, per channel
  std::int64_t first_ = -1, newest_ = -1;
};

using SummedAreaRing = BasicSummedAreaRing<std::uint64_t>;
using SummedAreaRing32 = BasicSummedAreaRing<std::uint32_t>;

extern template class BasicSummedAreaRing<std::uint64_t>;
extern template class BasicSummedAreaRing<std::uint32_t>;

}  // namespace cubism::live
