// FramePool: recycles pixel buffers so the steady-state frame loop never allocates.
// A buffer is free when the pool's own shared_ptr is the only one left.
#include "capture/frame.hpp"

#include <atomic>

namespace cubism::capture {

FramePool::FramePool(std::size_t initial) {
  buffers_.reserve(initial);
  for (std::size_t i = 0; i < initial; ++i) buffers_.push_back(std::make_shared<PixelBuffer>());
}

std::shared_ptr<PixelBuffer> FramePool::acquire(int width, int height) {
  std::lock_guard lock(mutex_);
  const std::size_t n = buffers_.size();
  // Round-robin from the last hand-out, so the oldest-released buffer is reused first.
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = (next_ + k) % n;
    std::shared_ptr<PixelBuffer>& buffer = buffers_[i];
    // Only the pool hands out references, and only under this mutex, so a count of 1
    // cannot rise behind our back. The fence pairs with the releasing thread's
    // decrement: its last reads of the pixels happen before our writes.
    if (buffer.use_count() != 1) continue;
    std::atomic_thread_fence(std::memory_order_acquire);
    if (buffer->width != width || buffer->height != height) buffer->resize(width, height);
    next_ = (i + 1) % n;
    return buffer;
  }
  auto buffer = std::make_shared<PixelBuffer>();
  buffer->resize(width, height);
  buffers_.push_back(buffer);
  growths_.fetch_add(1, std::memory_order_relaxed);
  next_ = 0;
  return buffer;
}

std::size_t FramePool::size() const {
  std::lock_guard lock(mutex_);
  return buffers_.size();
}

}  // namespace cubism::capture
