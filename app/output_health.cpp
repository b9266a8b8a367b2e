#include "app/output_health.hpp"

#include <cstdio>

namespace cubism::app {

void OutputHealth::reset(double now) {
  last_picture_ = last_input_ = now;
  have_checksums_ = false;
  same_picture_since_ = now;
  input_changed_since_ = false;
  black_since_ = -1.0;
}

HealthVerdict OutputHealth::look(const HealthSample& s) {
  if (s.input_arrived) last_input_ = s.now;
  if (!s.has_picture) {
    if (s.now - last_picture_ >= settings_.absent_seconds) return HealthVerdict::absent;
    return s.now - last_input_ >= settings_.silent_seconds ? HealthVerdict::silent : HealthVerdict::fine;
  }
  last_picture_ = s.now;
  if (s.now - last_input_ >= settings_.silent_seconds) return HealthVerdict::silent;
  if (!have_checksums_ || s.picture_checksum != picture_checksum_) {
    same_picture_since_ = s.now;
    input_changed_since_ = false;
  } else if (s.input_checksum != input_checksum_) {
    input_changed_since_ = true;
  }
  have_checksums_ = true;
  picture_checksum_ = s.picture_checksum;
  input_checksum_ = s.input_checksum;
  constexpr double kBlack = 2.0 / 255.0;
  if (s.picture_luma < kBlack && s.master_on && s.input_luma >= kBlack) {
    if (black_since_ < 0) black_since_ = s.now;
    if (s.now - black_since_ >= settings_.black_seconds) return HealthVerdict::black;
  } else {
    black_since_ = -1.0;
  }
  // Black by the master fader is meant, however long it lasts.
  if (s.master_on && input_changed_since_ && s.now - same_picture_since_ >= settings_.stuck_seconds)
    return HealthVerdict::stuck;
  return HealthVerdict::fine;
}

std::string OutputHealth::describe(HealthVerdict verdict) const {
  char text[128];
  switch (verdict) {
    case HealthVerdict::fine: return "fine";
    case HealthVerdict::absent:
      std::snprintf(text, sizeof text, "no picture for %.1f s", settings_.absent_seconds);
      break;
    case HealthVerdict::silent:
      std::snprintf(text, sizeof text, "no input frame for %.1f s", settings_.silent_seconds);
      break;
    case HealthVerdict::stuck:
      std::snprintf(text, sizeof text, "the same picture for %.1f s while the input changed", settings_.stuck_seconds);
      break;
    case HealthVerdict::black:
      std::snprintf(text, sizeof text, "a black picture for %.1f s (mix.master up, the input not black)",
                    settings_.black_seconds);
      break;
  }
  return text;
}

PictureSummary summarise_picture(std::span<const std::uint8_t> rgb, std::size_t pixel_stride) {
  PictureSummary summary;
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a
  double luma = 0.0;
  std::size_t visited = 0;
  const std::size_t step = 3 * (pixel_stride ? pixel_stride : 1);
  for (std::size_t i = 0; i + 2 < rgb.size(); i += step) {
    for (int c = 0; c < 3; ++c) hash = (hash ^ rgb[i + c]) * 1099511628211ull;
    luma += 0.299 * rgb[i] + 0.587 * rgb[i + 1] + 0.114 * rgb[i + 2];
    ++visited;
  }
  summary.checksum = hash;
  summary.luma = visited ? luma / (255.0 * static_cast<double>(visited)) : 0.0;
  return summary;
}

}  // namespace cubism::app
