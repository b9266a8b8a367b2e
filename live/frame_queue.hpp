// The bounded hand-over from a capture thread to the analysis thread. When
// full, the oldest frame is dropped and counted, so capture never blocks and
// latency never grows.
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>

#include "capture/frame.hpp"

namespace cubism::live {

class FrameQueue {
 public:
  static constexpr std::size_t kCapacity = 2;

  // Capture thread.
  void push(capture::Frame frame);
  // Analysis thread: the oldest queued frame, or nothing after `timeout`,
  // once closed and empty, or on a wake() while empty.
  std::optional<capture::Frame> pop(std::chrono::milliseconds timeout);
  // Any thread: the reader waiting in pop() returns now (there is other
  // work for it: a style switch asked for); a wake() while it is not
  // waiting makes its next pop() return at once.
  void wake();
  // Wakes the reader; later pushes are ignored.
  void close();

  std::int64_t dropped() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::array<capture::Frame, kCapacity> ring_;
  std::size_t head_ = 0;  // next to pop
  std::size_t count_ = 0;
  std::int64_t dropped_ = 0;
  bool closed_ = false;
  bool woken_ = false;
};

}  // namespace cubism::live
