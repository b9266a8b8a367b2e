#include "controllers/tempo.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "audio/audio_features.hpp"

namespace cubism::controllers {

namespace {
constexpr double kNsPerMinute = 60e9;
constexpr std::int64_t kTapTimeoutNs = 2'000'000'000;
}  // namespace

std::string_view Tempo::display_name(Source source) {
  switch (source) {
    case Source::tap: return "tap";
    case Source::midi_clock: return "MIDI clock";
    case Source::link: return "Link";
    case Source::audio: return "audio";
    case Source::none: break;
  }
  return "default";
}

std::string_view Tempo::stats_name(Source source) {
  switch (source) {
    case Source::tap: return "tap";
    case Source::midi_clock: return "midi_clock";
    case Source::link: return "link";
    case Source::audio: return "audio";
    case Source::none: break;
  }
  return "none";
}

void Tempo::set_reference(std::int64_t now_ns, double beats) {
  reference_ns_ = now_ns;
  reference_beats_ = beats;
}

void Tempo::measured(std::int64_t now_ns, double bpm, Source source) {
  if (followed_) set_reference(now_ns, beats_at(now_ns));  // the beat count goes on, at the new tempo
  bpm_ = bpm;
  ++tempo_changes_;
  if (!followed_) source_ = source;
}

void Tempo::follow(std::int64_t now_ns, double bpm, double beats, Source source) {
  followed_ = true;
  source_ = source;
  running_ = true;
  bpm_ = bpm;
  set_reference(now_ns, beats);
}

void Tempo::tap(std::int64_t now_ns) {
  if (tap_count_ > 0 && now_ns - taps_[static_cast<std::size_t>(tap_count_ - 1)] > kTapTimeoutNs) tap_count_ = 0;
  if (tap_count_ == static_cast<int>(taps_.size())) {
    std::rotate(taps_.begin(), taps_.begin() + 1, taps_.end());
    --tap_count_;
  }
  taps_[static_cast<std::size_t>(tap_count_++)] = now_ns;
  if (tap_count_ >= 2) {
    const double interval = static_cast<double>(taps_[static_cast<std::size_t>(tap_count_ - 1)] - taps_[0]) /
                            static_cast<double>(tap_count_ - 1);
    if (interval > 0) measured(now_ns, std::clamp(kNsPerMinute / interval, 20.0, 400.0), Source::tap);
    else if (!followed_) source_ = Source::tap;
  }
  ++taps_seen_;
  last_tap_ns_ = now_ns;
  if (followed_) return;  // the outside clock lands the beat, if it may (LinkTempo::update)
  running_ = true;
  set_reference(now_ns, std::round(beats_at(now_ns)));  // the beat lands on the tap
}

void Tempo::midi_clock(std::int64_t now_ns) {
  if (last_pulse_ns_ > 0) {
    const double interval = static_cast<double>(now_ns - last_pulse_ns_);
    if (interval > 0 && interval < 1e9) {
      pulse_interval_ns_ = pulse_interval_ns_ > 0 ? 0.9 * pulse_interval_ns_ + 0.1 * interval : interval;
      measured(now_ns, std::clamp(kNsPerMinute / (pulse_interval_ns_ * 24.0), 20.0, 400.0), Source::midi_clock);
    }
  }
  last_pulse_ns_ = now_ns;
  if (running_ && !followed_) {
    ++pulses_;
    set_reference(now_ns, static_cast<double>(pulses_) / 24.0);
  }
}

void Tempo::midi_start(std::int64_t now_ns) {
  if (followed_) return;
  pulses_ = 0;
  running_ = true;
  set_reference(now_ns, 0.0);
}

void Tempo::midi_continue(std::int64_t now_ns) {
  if (followed_) return;
  running_ = true;
  set_reference(now_ns, static_cast<double>(pulses_) / 24.0);
}

void Tempo::midi_stop() {
  if (!followed_) running_ = false;
}

double Tempo::beats_at(std::int64_t now_ns) const {
  if (!running_) return reference_beats_;
  return reference_beats_ + static_cast<double>(now_ns - reference_ns_) * bpm_ / kNsPerMinute;
}

void AudioTempo::hear(Tempo& tempo, const audio::AudioFeatures& block, std::int64_t taken_ns) {
  if (block.sample_rate <= 0) return;
  sample_rate_ = block.sample_rate;
  const std::int64_t measured =
      taken_ns - static_cast<std::int64_t>(static_cast<double>(block.end_sample) * 1e9 / block.sample_rate);
  if (!have_offset_ || measured < offset_ns_ || measured - offset_ns_ > kOffsetJumpNs) offset_ns_ = measured;
  else offset_ns_ += std::min(kOffsetRiseNs, measured - offset_ns_);
  have_offset_ = true;
  if (block.bpm > 0.0f && block.confidence >= kMinConfidence) {
    bpm_ = block.bpm;
    leading_ = true;
  }
  if (!leading_) return;
  if (block.beat && block.beat_sample >= 0.0) {
    // The whole beat nearest the count at the beat's time lands on it.
    const std::int64_t beat_ns = steady_ns_of(block.beat_sample);
    tempo.follow(beat_ns, bpm_, std::round(tempo.beats_at(beat_ns)), Tempo::Source::audio);
  } else if (tempo.bpm() != bpm_ || tempo.source() != Tempo::Source::audio || !tempo.running()) {
    tempo.follow(taken_ns, bpm_, tempo.beats_at(taken_ns), Tempo::Source::audio);
  }
}

std::int64_t AudioTempo::steady_ns_of(double sample) const {
  if (!have_offset_ || sample_rate_ <= 0) return 0;
  return offset_ns_ + static_cast<std::int64_t>(sample * 1e9 / sample_rate_);
}

double Lfo::value_at(double beats) const {
  const double cycles = beats / std::max(division, 1e-6);
  const double phase = cycles - std::floor(cycles);
  switch (shape) {
    case LfoShape::sine: return std::sin(2.0 * std::numbers::pi * phase);
    case LfoShape::triangle: return phase < 0.5 ? 4.0 * phase - 1.0 : 3.0 - 4.0 * phase;
    case LfoShape::square: return phase < 0.5 ? 1.0 : -1.0;
    case LfoShape::saw: return 2.0 * phase - 1.0;
  }
  return 0.0;
}

}  // namespace cubism::controllers
