// A captured video frame and the pool its pixels come from.
// Sources fill pooled buffers and hand frames over; the receiver owns them.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace cubism::capture {

// Tightly packed RGB8 pixels, row 0 at the top.
struct PixelBuffer {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3 bytes

  void resize(int w, int h) {
    width = w;
    height = h;
    rgb.resize(static_cast<std::size_t>(w) * h * 3);
  }
  std::uint8_t* pixel(int x, int y) { return rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3; }
  const std::uint8_t* pixel(int x, int y) const {
    return rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3;
  }
};

struct Frame {
  std::int64_t index = -1;             // 0, 1, 2, ... in the order the source produced them
  std::int64_t capture_time_ns = 0;    // steady clock at capture
  std::int64_t pts_ns = -1;            // files: the picture's presentation time from the file's first; -1 elsewhere
  int width = 0;
  int height = 0;
  std::shared_ptr<const PixelBuffer> pixels;  // shared, never written once handed over
  int source_id = 0;

  bool valid() const { return pixels != nullptr; }
};

// A fixed set of pixel buffers recycled without allocation in steady state.
// A buffer is free again once no Frame refers to it (only the pool holds it).
// Thread-safe: any thread may acquire; release is implicit.
class FramePool {
 public:
  explicit FramePool(std::size_t initial = 8);

  // A buffer of the given size that nobody else holds. Grows the pool (and
  // counts it) only when every buffer is in use.
  std::shared_ptr<PixelBuffer> acquire(int width, int height);

  std::size_t size() const;
  std::size_t growths() const { return growths_.load(std::memory_order_relaxed); }

 private:
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<PixelBuffer>> buffers_;
  std::size_t next_ = 0;
  std::atomic<std::size_t> growths_ = 0;  // atomic: read without the mutex
};

}  // namespace cubism::capture
