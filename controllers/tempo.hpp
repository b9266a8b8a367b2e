#pragma once
// The tempo clock: from tap tempo or MIDI clock (24 pulses per quarter
// note), with a beat phase that LFOs follow so looks pulse with the music.
// Times are steady-clock nanoseconds. Frame-loop thread only.
#include <array>
#include <cstdint>

namespace cubism::controllers {

class Tempo {
 public:
  enum class Source : std::uint8_t { none, tap, midi_clock };

  // A tap; taps more than 2 s apart start a new count. The tempo is the mean
  // of the last (up to) 4 intervals; the beat lands on the tap.
  void tap(std::int64_t now_ns);
  // MIDI real-time messages.
  void midi_clock(std::int64_t now_ns);
  void midi_start(std::int64_t now_ns);
  void midi_continue(std::int64_t now_ns);
  void midi_stop();

  double bpm() const { return bpm_; }
  Source source() const { return source_; }
  bool running() const { return running_; }
  // Beats since the reference beat at `now_ns` (fractional; its fraction is the phase).
  double beats_at(std::int64_t now_ns) const;

 private:
  void set_reference(std::int64_t now_ns, double beats);

  double bpm_ = 120.0;
  Source source_ = Source::none;
  bool running_ = true;
  std::int64_t reference_ns_ = 0;  // a time whose beat count is reference_beats_
  double reference_beats_ = 0.0;
  // tap
  std::array<std::int64_t, 5> taps_{};
  int tap_count_ = 0;
  // MIDI clock
  std::int64_t pulses_ = 0;
  std::int64_t last_pulse_ns_ = 0;
  double pulse_interval_ns_ = 0.0;  // smoothed
};

enum class LfoShape : std::uint8_t { sine, triangle, square, saw };

// A beat-synced oscillator: position in -1..1 at a beat count.
struct Lfo {
  LfoShape shape = LfoShape::sine;
  double depth = 0.25;     // swing, in 0..1 of the parameter's range, either side of its base
  double division = 1.0;   // beats per cycle
  double value_at(double beats) const;
};

}  // namespace cubism::controllers
