// The interval between presented frames, as the audience sees the show's
// rhythm: ShowOutputs stamps each present(); --stats gives the median, p95
// and max (`frame_interval_ms`). What an output costs the frame loop shows
// here as a longer p95 (the stream-out bench compares with and without).
// GL thread only; nothing allocated after construction.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

namespace cubism::app {

class FrameIntervals {
 public:
  static constexpr std::size_t kWindow = 8192;  // median and p95 of the most recent intervals; max of all

  struct Summary {
    std::int64_t samples = 0;
    double median_ms = 0.0, p95_ms = 0.0, max_ms = 0.0;
  };

  FrameIntervals() : samples_(kWindow, 0.0) {}

  // A frame was presented now.
  void presented(std::chrono::steady_clock::time_point now = std::chrono::steady_clock::now()) {
    if (any_) {
      const double ms = std::chrono::duration<double, std::milli>(now - previous_).count();
      samples_[static_cast<std::size_t>(count_ % static_cast<std::int64_t>(kWindow))] = ms;
      ++count_;
      max_ms_ = std::max(max_ms_, ms);
    }
    previous_ = now;
    any_ = true;
  }

  // Not for the frame loop: it sorts a copy.
  Summary summary() const {
    Summary summary;
    summary.samples = count_;
    if (count_ == 0) return summary;
    std::vector<double> sorted(samples_.begin(),
                               samples_.begin() + std::min<std::int64_t>(count_, static_cast<std::int64_t>(kWindow)));
    std::sort(sorted.begin(), sorted.end());
    summary.median_ms = sorted[sorted.size() / 2];
    summary.p95_ms = sorted[std::min(sorted.size() - 1, sorted.size() * 95 / 100)];
    summary.max_ms = max_ms_;
    return summary;
  }

 private:
  std::vector<double> samples_;
  std::int64_t count_ = 0;
  double max_ms_ = 0.0;
  std::chrono::steady_clock::time_point previous_{};
  bool any_ = false;
};

}  // namespace cubism::app
