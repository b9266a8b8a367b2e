#include "live/quality.hpp"

#include <algorithm>

namespace cubism::live {

AnalysisSettings at_quality(AnalysisSettings settings, int level) {
  level = std::clamp(level, 0, kQualityLevels - 1);
  constexpr int kSmallestFlow = 60;  // analysis.flow_height's least value
  if (level >= 1) {
    settings.flow_preset = 0;
    settings.flow_height = std::max(kSmallestFlow, std::min(settings.flow_height, settings.height) / 2);
  }
  if (level >= 2) settings.flow_height = std::max(kSmallestFlow, settings.flow_height / 2);
  if (level >= 3) {
    settings.flow_height = kSmallestFlow;
    settings.lowpass_radius = std::min(settings.lowpass_radius, 2);
  }
  return settings;
}

double new_solid_share(int level) {
  level = std::clamp(level, 0, kQualityLevels - 1);
  return level < kFewerSolidsLevel ? 1.0 : 1.0 / static_cast<double>(1 << (level - kFewerSolidsLevel + 1));
}

int QualityController::observe(double lateness) {
  if (!(lateness >= 0.0)) lateness = 0.0;  // NaN too
  if (settle_ > 0) --settle_;
  behind_run_ = lateness >= kBehind ? behind_run_ + 1 : 0;
  ease_run_ = lateness <= kEase ? ease_run_ + 1 : 0;
  const bool step_down = lateness >= kFarBehind || behind_run_ >= kBehindFrames;
  if (step_down && settle_ == 0 && level_ < kQualityLevels - 1) {
    ++level_;
    ++changes_;
    settle_ = kSettleFrames;
    behind_run_ = 0;
    ease_run_ = 0;
  } else if (ease_run_ >= kEaseFrames && level_ > 0) {
    --level_;
    ++changes_;
    ease_run_ = 0;
  }
  return level_;
}

}  // namespace cubism::live
