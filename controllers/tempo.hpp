#pragma once
// The tempo clock: from tap tempo or MIDI clock (24 pulses per quarter
// note), or following an outside clock (Ableton Link, link_tempo.hpp), with
// a beat phase that LFOs and quantised changes follow so looks pulse with
// the music; or the tempo and beats the sound's analysis detects (live
// `--tempo audio`, AudioTempo below). Times are steady-clock nanoseconds.
// Frame-loop thread only.
#include <array>
#include <cstdint>
#include <string_view>

namespace cubism::audio {
struct AudioFeatures;
}

namespace cubism::controllers {

class Tempo {
 public:
  enum class Source : std::uint8_t { none, tap, midi_clock, link, audio };
  // "default", "tap", "MIDI clock", "Link", "audio": for the panel; "none",
  // "tap", "midi_clock", "link", "audio": for the stats.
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
  // once a frame; the sound's tempo: AudioTempo, source `audio`): the tempo
  // is `bpm` and the beat count at `now_ns` (which may lie in the past) is
  // `beats`, the source is `source` and the clock runs. While it leads, a tap
  // or a MIDI clock still measures a tempo, which changes bpm() at once with
  // the beat count continuous (and counts in tempo_changes(), so that the
  // outside clock takes it up); neither moves the beat, and MIDI start, stop
  // and continue are ignored: the phase is the outside clock's.
  void follow(std::int64_t now_ns, double bpm, double beats, Source source = Source::link);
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

// `live --tempo audio`: the tempo the sound's analysis detects leads the
// tempo clock. The frame loop hands it every analysed block it takes, with
// the steady-clock time it took it at, before the frame's controls:
//  - where the sound's samples lie on the steady clock: each block's end was
//    heard no later than it was taken, so the smallest (taken - end) seen is
//    the sound clock's offset (queueing in the ring and the frame loop's wait
//    only add to it). It rises slowly (by at most kOffsetRiseNs a block), so
//    a drift between the sound card's clock and the steady clock is followed,
//    and jumps to a measurement more than kOffsetJumpNs above it (the device
//    came back after a gap: its samples no longer run with the clock);
//  - a block whose BPM estimate has a confidence of kMinConfidence or more
//    sets the tempo (its BPM), the beat count continuous; a block with a
//    beat also lands the count's nearest whole beat on that beat's sample,
//    mapped to the steady clock. The source is then `audio`, as an outside
//    clock (Tempo::follow): a tap or a MIDI clock moves no beat, and the
//    tempo it measures lasts until the next block sets the sound's again.
// Until the first confident block (silence, a track still locking) the
// clock keeps the tempo it has (the default 120 BPM, taps, MIDI clock);
// after it, a spell without a confident estimate keeps the last one, and
// beats detected without one keep landing on the count.
class AudioTempo {
 public:
  // aubio's confidence (AudioFeatures::confidence, 0..1, re-estimated every
  // 2.7 s or so) from which its BPM leads. On the test signals: the 120 BPM
  // kick track reaches 0.56 after 8.5 s and 1.0 after 11 s (the same at
  // 90 BPM); 24 kicks at random times stay at 0.40 or under, white noise
  // and silence at 0.
  static constexpr float kMinConfidence = 0.5f;
  static constexpr std::int64_t kOffsetRiseNs = 20'000;       // 20 us a block: 2 ms a second at 48 kHz
  static constexpr std::int64_t kOffsetJumpNs = 250'000'000;  // 250 ms

  void hear(Tempo& tempo, const audio::AudioFeatures& block, std::int64_t taken_ns);
  // The steady-clock time of sample `sample` of the sound (as estimated); 0 before the first block.
  std::int64_t steady_ns_of(double sample) const;
  bool leading() const { return leading_; }
  double bpm() const { return bpm_; }  // the last confident estimate (0: none yet)

 private:
  bool have_offset_ = false, leading_ = false;
  std::int64_t offset_ns_ = 0;  // steady time of sample 0
  int sample_rate_ = 0;
  double bpm_ = 0.0;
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
