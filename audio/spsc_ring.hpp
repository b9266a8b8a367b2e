// A lock-free ring between exactly one producer thread and one consumer
// thread: the audio thread pushes, the frame loop (or a test) pops. Its
// slots are allocated once, at construction; push and pop never allocate,
// never lock and never wait. A full ring refuses the push (the producer
// counts it as dropped) rather than overwrite what the consumer may be
// reading.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>

namespace cubism::audio {

template <typename T>
class SpscRing {
 public:
  // Room for `capacity` items (at least 1).
  explicit SpscRing(std::size_t capacity) : size_(capacity + 1), slots_(std::make_unique<T[]>(capacity + 1)) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer only. False (and nothing stored) when the ring is full.
  bool push(const T& item) {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t next = head + 1 == size_ ? 0 : head + 1;
    if (next == tail_.load(std::memory_order_acquire)) return false;
    slots_[head] = item;
    head_.store(next, std::memory_order_release);
    return true;
  }
  // Consumer only. False when the ring is empty.
  bool pop(T& out) {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail];
    tail_.store(tail + 1 == size_ ? 0 : tail + 1, std::memory_order_release);
    return true;
  }
  std::size_t capacity() const { return size_ - 1; }

 private:
  const std::size_t size_;
  std::unique_ptr<T[]> slots_;
  alignas(64) std::atomic<std::size_t> head_{0};  // next slot the producer writes
  alignas(64) std::atomic<std::size_t> tail_{0};  // next slot the consumer reads
};

}  // namespace cubism::audio
