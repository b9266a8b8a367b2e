// StageTimes: fixed rings of samples and their order statistics.
#include "live/stage_times.hpp"

#include <algorithm>
#include <cmath>

namespace cubism::live {

StageTimes::StageTimes() {
  for (Ring& ring : rings_) ring.samples.assign(kWindow, 0.0);
}

void StageTimes::record(Stage stage, double milliseconds) {
  Ring& ring = rings_[static_cast<std::size_t>(stage)];
  std::lock_guard lock(ring.mutex);
  ring.samples[static_cast<std::size_t>(ring.count % static_cast<std::int64_t>(kWindow))] = milliseconds;
  ++ring.count;
}

StageSummary StageTimes::summary(Stage stage) const {
  const Ring& ring = rings_[static_cast<std::size_t>(stage)];
  std::vector<double> copy;
  StageSummary summary;
  {
    std::lock_guard lock(ring.mutex);
    summary.samples = ring.count;
    const auto held = static_cast<std::size_t>(std::min<std::int64_t>(ring.count, kWindow));
    copy.assign(ring.samples.begin(), ring.samples.begin() + static_cast<std::ptrdiff_t>(held));
  }
  if (copy.empty()) return summary;
  std::sort(copy.begin(), copy.end());
  auto quantile = [&](double q) {
    const double position = q * static_cast<double>(copy.size() - 1);
    const auto below = static_cast<std::size_t>(std::floor(position));
    const std::size_t above = std::min(below + 1, copy.size() - 1);
    const double w = position - static_cast<double>(below);
    return copy[below] * (1 - w) + copy[above] * w;
  };
  summary.median_ms = quantile(0.5);
  summary.p95_ms = quantile(0.95);
  return summary;
}

}  // namespace cubism::live
