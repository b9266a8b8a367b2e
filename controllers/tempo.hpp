#pragma once
// The tempo clock: from tap tempo or MIDI clock (24 pulses per quarter
// note), or following an outside clock (Ableton Link, link_tempo.hpp), with
// a beat phase that LFOs and quantised changes follow so looks pulse with
// the music. Times are steady-clock nanoseconds. Frame-loop thread only.
#include <array>
#include <cstdint>
#include <string_view>

namespace cubism::controllers {

class Tempo {
 public:
  enum class Source : std::uint8_t { none, tap, midi_clock, link };
  // "default", "tap", "MIDI clock", "Link": for the panel; "none", "tap", "midi_clock", "link": for the stats.
  static std::string_view display_name(Source source);
  static std::string_view stats_name(Source source);

  // A tap; taps more than 2 s apart start a new count. The tempo is the mean
  // of the last (up to) 4 intervals; the beat lands on the tap.
  void tap(std::int64_t now_ns);
  // MIDI real-time messages.
  void midi_clock(std::int64_t now_ns);
  void midi_start(std::int64_t now_ns);
  void midi_continue(std::int64_t now_ns);
  void midi_stop();

  // An outside clock leads from now on (Ableton Link: LinkTempo calls this
  // once a frame): the tempo is `bpm` and the beat count at `now_ns` is
  // `beats`, the source is `link` and the clock runs. While it leads, a tap
  // or a MIDI clock still measures a tempo, which changes bpm() at once with
  // the beat count continuous (and counts in tempo_changes(), so that the
  // outside clock takes it up); neither moves the beat, and MIDI start, stop
  // and continue are ignored: the phase is the outside clock's.
  void follow(std::int64_t now_ns, double bpm, double beats);
  bool followed() const { return followed_; }
  // Changes of the tempo a tap or a MIDI clock made (not follow's), and the
  // taps, counted from the start, and the time of the last tap.
  std::uint64_t tempo_changes() const { return tempo_changes_; }
  std::uint64_t taps() const { return taps_seen_; }
  std::int64_t last_tap_ns() const { return last_tap_ns_; }

  double bpm() const { return bpm_; }
  Source source() const { return source_; }
  bool running() const { return running_; }
  // Beats since the reference beat at `now_ns` (fractional; its fraction is the phase).
  double beats_at(std::int64_t now_ns) const;

 private:
  void set_reference(std::int64_t now_ns, double beats);
  // A tap or a MIDI clock measured `bpm` at now_ns.
  void measured(std::int64_t now_ns, double bpm, Source source);

  double bpm_ = 120.0;
  Source source_ = Source::none;
  bool running_ = true;
  bool followed_ = false;
  std::int64_t reference_ns_ = 0;  // a time whose beat count is reference_beats_
  double reference_beats_ = 0.0;
  std::uint64_t tempo_changes_ = 0, taps_seen_ = 0;
  std::int64_t last_tap_ns_ = 0;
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
