#include "live/summed_area_ring.hpp"

#include <algorithm>
#include <cassert>
#include <new>

#include <sys/mman.h>

namespace cubism::live {

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;

// Anonymous memory, mapped lazily (untouched pages cost nothing), asked to
// be backed by 2 MiB pages: the ring is hundreds of megabytes written in
// order, where 4 KiB faults cost as much as the sums themselves (measured).
void* map_lazily(std::size_t bytes) {
  void* memory = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (memory == MAP_FAILED) throw std::bad_alloc();
  madvise(memory, bytes, MADV_HUGEPAGE);  // advice: without it the ring still works, in small pages
  return memory;
}

}  // namespace

template <typename Cell>
void BasicSummedAreaRing<Cell>::Unmap::operator()(Cell* cells) const {
  munmap(cells, bytes);
}

template <typename Cell>
BasicSummedAreaRing<Cell>::BasicSummedAreaRing(int width, int height, int channels, int frames)
    : width_(width), height_(height), channels_(channels), frames_(std::max(1, frames)),
      layers_(nullptr, Unmap{0}) {
  const std::size_t layer = static_cast<std::size_t>(width_ + 1) * (height_ + 1) * channels_;
  const std::size_t bytes = layer * static_cast<std::size_t>(frames_ + 1) * sizeof(Cell);
  const std::size_t mapped = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  layers_ = std::unique_ptr<Cell[], Unmap>(static_cast<Cell*>(map_lazily(mapped)), Unmap{mapped});
  row_.assign(static_cast<std::size_t>(channels_), Cell{0});
}

template <typename Cell>
void BasicSummedAreaRing<Cell>::map_now() {
  // One write a small page maps it, whatever size of page backs it.
  auto* bytes = reinterpret_cast<volatile unsigned char*>(layers_.get());
  for (std::size_t offset = 0; offset < layers_.get_deleter().bytes; offset += 4096) bytes[offset] = 0;
}

template <typename Cell>
const Cell* BasicSummedAreaRing<Cell>::layer(std::int64_t n) const {
  const std::size_t size = static_cast<std::size_t>(width_ + 1) * (height_ + 1) * channels_;
  const auto slot = static_cast<std::size_t>(n % (frames_ + 1));
  return layers_.get() + slot * size;
}

template <typename Cell>
std::int64_t BasicSummedAreaRing<Cell>::oldest() const {
  if (newest_ < 0) return -1;
  return std::max(first_, newest_ - frames_ + 1);
}

template <typename Cell>
void BasicSummedAreaRing<Cell>::push(std::int64_t n, std::span<const std::uint32_t> values, int stride, int first) {
  assert(values.size() == static_cast<std::size_t>(width_) * height_ * stride && first + channels_ <= stride);
  assert(newest_ < 0 || n == newest_ + 1);
  const bool has_previous = newest_ >= 0;
  if (!has_previous) first_ = n;
  auto* out = const_cast<Cell*>(layer(n));
  const Cell* previous = has_previous ? layer(n - 1) : nullptr;
  const std::size_t row_stride = static_cast<std::size_t>(width_ + 1) * channels_;
  // Row 0 and column 0 stay zero; each cell is the 2D prefix of this frame
  // plus the same cell of the previous layer (wrapping, exactly, mod 2^64).
  std::fill(out, out + row_stride, Cell{0});
  for (int y = 1; y <= height_; ++y) {
    Cell* row = out + static_cast<std::size_t>(y) * row_stride;
    const Cell* above = row - row_stride;
    const Cell* above_previous = previous ? previous + static_cast<std::size_t>(y - 1) * row_stride : nullptr;
    const Cell* same_previous = previous ? previous + static_cast<std::size_t>(y) * row_stride : nullptr;
    const std::uint32_t* in = values.data() + static_cast<std::size_t>(y - 1) * width_ * stride + first;
    for (int c = 0; c < channels_; ++c) row[c] = Cell{0};
    if (channels_ == 4) {
      // The common case (variance, R, G, B), with the running sums in
      // registers so the four lanes go together.
      Cell a0 = 0, a1 = 0, a2 = 0, a3 = 0;
      for (int x = 1; x <= width_; ++x) {
        const std::uint32_t* v = in + static_cast<std::size_t>(x - 1) * stride;
        a0 += v[0];
        a1 += v[1];
        a2 += v[2];
        a3 += v[3];
        const std::size_t i = static_cast<std::size_t>(x) * 4;
        if (previous) {
          row[i + 0] = a0 + (above[i + 0] - above_previous[i + 0]) + same_previous[i + 0];
          row[i + 1] = a1 + (above[i + 1] - above_previous[i + 1]) + same_previous[i + 1];
          row[i + 2] = a2 + (above[i + 2] - above_previous[i + 2]) + same_previous[i + 2];
          row[i + 3] = a3 + (above[i + 3] - above_previous[i + 3]) + same_previous[i + 3];
        } else {
          row[i + 0] = a0 + above[i + 0];
          row[i + 1] = a1 + above[i + 1];
          row[i + 2] = a2 + above[i + 2];
          row[i + 3] = a3 + above[i + 3];
        }
      }
      continue;
    }
    std::fill(row_.begin(), row_.end(), Cell{0});
    for (int x = 1; x <= width_; ++x) {
      for (int c = 0; c < channels_; ++c) {
        const std::size_t i = static_cast<std::size_t>(x) * channels_ + c;
        row_[static_cast<std::size_t>(c)] += static_cast<Cell>(in[static_cast<std::size_t>(x - 1) * stride + c]);
        // This frame's 2D prefix = row running sum + (above - above's previous-frame part).
        const Cell above_this_frame = above[i] - (above_previous ? above_previous[i] : Cell{0});
        row[i] = row_[static_cast<std::size_t>(c)] + above_this_frame + (same_previous ? same_previous[i] : Cell{0});
      }
    }
  }
  newest_ = n;
}

template <typename Cell>
void BasicSummedAreaRing<Cell>::repeat(std::int64_t n) {
  assert(newest_ >= 0 && n == newest_ + 1);
  const std::size_t size = static_cast<std::size_t>(width_ + 1) * (height_ + 1) * channels_;
  auto* out = const_cast<Cell*>(layer(n));
  const Cell* newest = layer(n - 1);
  // With a ring of two layers, n's layer is n - 2's: each cell is read before it is written.
  const Cell* before = n - 2 >= first_ ? layer(n - 2) : nullptr;
  if (before) {
    for (std::size_t i = 0; i < size; ++i) out[i] = static_cast<Cell>(newest[i] + (newest[i] - before[i]));
  } else {
    for (std::size_t i = 0; i < size; ++i) out[i] = static_cast<Cell>(newest[i] + newest[i]);
  }
  newest_ = n;
}

template <typename Cell>
std::uint64_t BasicSummedAreaRing<Cell>::box_sum(int c, int x0, int x1, int y0, int y1, std::int64_t t0, std::int64_t t1) const {
  if (newest_ < 0) return 0;
  x0 = std::clamp(x0, 0, width_);
  x1 = std::clamp(x1, 0, width_);
  y0 = std::clamp(y0, 0, height_);
  y1 = std::clamp(y1, 0, height_);
  t0 = std::max(t0, oldest());
  t1 = std::min(t1, newest_);
  if (x1 <= x0 || y1 <= y0 || t1 < t0) return 0;
  auto area = [&](const Cell* l) {
    return static_cast<Cell>(corner(l, c, x1, y1) - corner(l, c, x0, y1) - corner(l, c, x1, y0) + corner(l, c, x0, y0));
  };
  const Cell upto_t1 = area(layer(t1));
  // Frames before the ring's first have no layer: their sum is zero.
  const Cell before_t0 = t0 - 1 >= first_ ? area(layer(t0 - 1)) : Cell{0};
  return static_cast<Cell>(upto_t1 - before_t0);
}

template class BasicSummedAreaRing<std::uint64_t>;
template class BasicSummedAreaRing<std::uint32_t>;

}  // namespace cubism::live
