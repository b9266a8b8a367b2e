// When a lost camera is looked for again: at once or after the first
// delay, then after a delay that doubles up to a ceiling
// (CameraRequest::first_retry_ms .. max_retry_ms). Both camera sources
// keep one; the thread that calls next() owns it.
#pragma once

#include <algorithm>
#include <chrono>

#include "capture/frame_source.hpp"

namespace cubism::capture {

class ReconnectBackoff {
 public:
  using Clock = std::chrono::steady_clock;

  explicit ReconnectBackoff(const CameraRequest& request) : first_ms_(request.first_retry_ms), max_ms_(request.max_retry_ms) {}

  // Lost just now: the first attempt is due at once (a camera waited for from the start) or after the first delay.
  void start(bool at_once) {
    delay_ms_ = first_ms_;
    next_ = Clock::now() + std::chrono::milliseconds(at_once ? 0 : delay_ms_);
  }
  bool due() const { return Clock::now() >= next_; }
  // An attempt failed: the next one after twice the delay (at most the ceiling).
  void failed() {
    delay_ms_ = std::min(max_ms_, std::max(1, delay_ms_ * 2));
    next_ = Clock::now() + std::chrono::milliseconds(delay_ms_);
  }
  // How long next() may sleep before the next attempt, given its own timeout.
  Clock::time_point sleep_until(std::chrono::milliseconds timeout) const { return std::min(next_, Clock::now() + timeout); }

 private:
  int first_ms_, max_ms_;
  int delay_ms_ = 0;
  Clock::time_point next_{};
};

}  // namespace cubism::capture
