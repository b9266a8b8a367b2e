#pragma once
// The one door device threads use: a bounded ring of DeviceEvents, pushed
// from any thread, drained by the frame loop once per frame. A full ring
// drops the oldest event and counts it, so a flood can never block a device
// thread or grow memory; the frame loop coalesces what it drains.
#include <atomic>
#include <cstddef>
#include <mutex>
#include <vector>

#include "controllers/device_event.hpp"

namespace cubism::controllers {

class ControlInbox {
 public:
  explicit ControlInbox(std::size_t capacity = 16384);

  // Any thread. Never blocks for longer than a copy.
  void push(const DeviceEvent& event);
  // Frame loop: moves every queued event, oldest first, into `out` (cleared
  // first; its capacity is kept, so this does not allocate once warm).
  void drain(std::vector<DeviceEvent>& out);

  std::size_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  std::size_t capacity() const { return ring_.size(); }

 private:
  std::mutex mutex_;
  std::vector<DeviceEvent> ring_;
  std::size_t head_ = 0;   // next to read
  std::size_t count_ = 0;
  std::atomic<std::size_t> dropped_ = 0;
};

}  // namespace cubism::controllers
