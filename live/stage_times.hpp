// Named per-stage timers whose summaries the stats report (median, p95).
// Each stage keeps its most recent samples in a fixed ring, so recording
// never allocates; any thread may record, one mutex per stage.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string_view>
#include <vector>

namespace cubism::live {

// `analysis` is the whole of a frame's analysis; flow, gradient, importance,
// sat and lowpass are its parts (recorded only when computed).
enum class Stage { capture, analysis, ingest, slice, draw, output, flow, gradient, importance, sat, lowpass, count };

constexpr std::array<std::string_view, static_cast<std::size_t>(Stage::count)> kStageNames = {
    "capture", "analysis", "ingest", "slice", "draw", "output", "flow", "gradient", "importance", "sat", "lowpass"};

struct StageSummary {
  std::int64_t samples = 0;
  double median_ms = 0.0;
  double p95_ms = 0.0;
};

class StageTimes {
 public:
  static constexpr std::size_t kWindow = 8192;  // summaries cover the most recent samples

  StageTimes();
  void record(Stage stage, double milliseconds);
  StageSummary summary(Stage stage) const;  // not for the frame loop: it sorts a copy

 private:
  struct Ring {
    mutable std::mutex mutex;
    std::vector<double> samples;  // kWindow, preallocated
    std::int64_t count = 0;
  };
  std::array<Ring, static_cast<std::size_t>(Stage::count)> rings_;
};

// Records the time from construction to destruction into one stage.
class ScopedStage {
 public:
  ScopedStage(StageTimes& times, Stage stage) : times_(times), stage_(stage), start_(std::chrono::steady_clock::now()) {}
  ~ScopedStage() {
    const auto elapsed = std::chrono::steady_clock::now() - start_;
    times_.record(stage_, std::chrono::duration<double, std::milli>(elapsed).count());
  }
  ScopedStage(const ScopedStage&) = delete;
  ScopedStage& operator=(const ScopedStage&) = delete;

 private:
  StageTimes& times_;
  Stage stage_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace cubism::live
