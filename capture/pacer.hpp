// Pacer: the steady-clock schedule a paced source delivers its frames on
// (frame n is due at start + n / fps). Shared by the file and synthetic sources.
#pragma once

#include <chrono>
#include <cstdint>
#include <thread>

namespace cubism::capture {

// Not thread-safe: owned and called by the one thread that drives its source.
class Pacer {
 public:
  using clock = std::chrono::steady_clock;

  // Forgets the schedule; the next wait() anchors it at that moment.
  void reset(double fps) {
    fps_ = fps > 0.0 ? fps : 25.0;
    anchored_ = false;
  }

  // Sleeps until frame `index` is due, but never longer than `timeout`.
  // True when the frame is due now, false when the timeout ran out first.
  // A consumer that falls more than a second behind re-anchors the schedule at
  // the late frame instead of receiving a burst of overdue frames.
  bool wait(std::int64_t index, std::chrono::milliseconds timeout) {
    const clock::time_point now = clock::now();
    if (!anchored_) {
      anchor_time_ = now;
      anchor_index_ = index;
      anchored_ = true;
    }
    clock::time_point due = due_time(index);
    if (now - due > std::chrono::seconds(1)) {
      anchor_time_ = now;
      anchor_index_ = index;
      due = now;
    }
    if (due <= now) return true;
    if (due - now > timeout) {
      std::this_thread::sleep_for(timeout);
      return false;
    }
    std::this_thread::sleep_until(due);
    return true;
  }

 private:
  clock::time_point due_time(std::int64_t index) const {
    const double seconds = static_cast<double>(index - anchor_index_) / fps_;
    return anchor_time_ + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(seconds));
  }

  double fps_ = 25.0;
  bool anchored_ = false;
  clock::time_point anchor_time_{};
  std::int64_t anchor_index_ = 0;
};

}  // namespace cubism::capture
