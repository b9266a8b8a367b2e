// FrameQueue: a two-slot ring under one mutex.
#include "live/frame_queue.hpp"

namespace cubism::live {

void FrameQueue::push(capture::Frame frame) {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    if (count_ == kCapacity) {  // drop the oldest
      ring_[head_] = {};
      head_ = (head_ + 1) % kCapacity;
      --count_;
      ++dropped_;
    }
    ring_[(head_ + count_) % kCapacity] = std::move(frame);
    ++count_;
  }
  ready_.notify_one();
}

std::optional<capture::Frame> FrameQueue::pop(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  const bool ready = ready_.wait_for(lock, timeout, [&] { return count_ > 0 || closed_ || woken_; });
  woken_ = false;
  if (!ready || count_ == 0) return std::nullopt;
  capture::Frame frame = std::move(ring_[head_]);
  ring_[head_] = {};
  head_ = (head_ + 1) % kCapacity;
  --count_;
  return frame;
}

void FrameQueue::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  ready_.notify_all();
}

void FrameQueue::wake() {
  {
    std::lock_guard lock(mutex_);
    woken_ = true;
  }
  ready_.notify_all();
}

std::int64_t FrameQueue::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

}  // namespace cubism::live
