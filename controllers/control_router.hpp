#pragma once
// The one door, frame-loop side: every device event (MIDI, OSC, HID), and
// every direct change (GUI, keys, presets, LFOs, replay), becomes a change of
// a ParamSet entry or an action here. Changes coalesce to the last value per
// parameter per frame; apply() writes them before the frame is sliced.
// A controller's 0..1 (a binding's shaped position, OSC's normalised value,
// an LFO's swing) travels the parameter's usable range (ParamSet::from_control).
// Frame-loop thread only; device threads reach it through a ControlInbox.
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "audio/audio_features.hpp"
#include "controllers/audio_source.hpp"
#include "controllers/bindings.hpp"
#include "controllers/device_event.hpp"
#include "controllers/midi_message.hpp"
#include "controllers/tempo.hpp"
#include "live/param_set.hpp"

namespace cubism::controllers {

struct Action {
  ActionKind kind = ActionKind::none;
  double value = -1.0;         // freeze: 1 on, 0 off, -1 toggle
  FixedString<64> target;      // style or preset name; empty style: the next one
  std::int64_t cause = -1;     // control-log line of the device event, or -1
};

struct AppliedChange {
  live::ParamId id = -1;
  double value = 0.0;
  std::int64_t cause = -1;     // control-log line of the device event that caused it, or -1
};

struct ControlCounters {
  std::uint64_t midi = 0, osc = 0, hid = 0;  // events received
  std::uint64_t bad = 0;                     // unknown address, wrong type, truncated, unbound HID ...
  std::uint64_t coalesced = 0;               // changes overwritten by a later one in the same frame
  std::uint64_t held_for_pickup = 0;         // soft takeover: moves ignored until the control passed the value
  std::uint64_t audio_blocks = 0;            // analysed blocks heard (hear()); they write no monitor lines
};

class ControlRouter {
 public:
  static constexpr std::size_t kMonitorLines = 24;

  explicit ControlRouter(live::ParamSet& params);

  // Replaces the bindings. Returns "" or one line per binding whose parameter
  // is unknown (those bindings are left out, the rest are in force).
  std::string set_bindings(const Bindings& bindings);
  const Bindings& bindings() const { return bindings_; }

  // A device event; `cause` is its control-log line (-1 when not logged).
  void handle(const DeviceEvent& event, std::int64_t cause, std::int64_t now_ns);
  // A direct change, in the parameter's own units (clamped).
  void change(live::ParamId id, double value, std::int64_t cause = -1);
  void act(ActionKind kind, double value, std::string_view target, std::int64_t cause = -1);

  // Sound, one analysed block at a time, in order (live: the blocks the
  // frame loop took from the audio input this frame; render --audio: the
  // blocks of the sound file through the frame's time). Moves the audio
  // bindings (`audio = "low"`): their changes and their triggers' actions
  // come out of the next apply(), caused by audio_cause(source).
  //
  // Per audio binding, each block (dt = 512 / block.sample_rate seconds):
  // the source's value v (the normalised level, low, mid or high; the
  // tempo's 0..1 for bpm), v = 0 where v < gate; then the follower
  //   e += (v - e) * (1 - exp(-dt / tau)), tau = attack while v > e, else release
  // (tau 0: e = v); then the smoothing, s += (e - s) * (1 - exp(-dt / smoothing))
  // (0: s = e). A trigger bound to a parameter sets e = 1 on its block and
  // e *= exp(-dt / release) on the others (release 0: e = 0). e and s below
  // 1e-6 are 0 (a decay ends). s is the control's position: shaped by the
  // binding (range, invert, curve) it goes to the parameter whenever it
  // differs from the last it sent (the first block always sends), so a
  // steady sound leaves the parameter to other hands until it moves again.
  // A trigger bound to an action acts once per block it fires in.
  // Several blocks in a frame coalesce like any control's changes (the last
  // wins). No monitor lines (counters().audio_blocks counts the blocks).
  // Deterministic: the same blocks after the same set_bindings give the same
  // changes. Allocates nothing, except when learn from audio binds.
  void hear(const audio::AudioFeatures& block);

  // Beat-synced LFO on a parameter about its current value; nullopt removes it.
  void set_lfo(live::ParamId id, std::optional<Lfo> lfo);
  std::optional<Lfo> lfo(live::ParamId id) const;

  // Crossfades a parameter from its current value to `target` over `seconds`
  // from `now_ns` (0: at the next apply). Reals and integers move smoothly,
  // booleans and choices switch half-way. Any other change of the parameter
  // ends its fade: the performer's hand wins. Changes carry `cause`.
  void fade_to(live::ParamId id, double target, double seconds, std::int64_t now_ns, std::int64_t cause);
  std::size_t fading() const { return fading_; }

  // Once per frame, before slicing: runs LFOs, writes the coalesced changes
  // into the ParamSet and reports them (one per parameter, in the order first
  // touched) and the actions since the last call. No allocation once warm.
  void apply(std::int64_t now_ns, std::vector<AppliedChange>& applied, std::vector<Action>& actions);

  // Learn mode: the next MIDI CC, note or pitch bend that arrives is bound to
  // `id` (replacing an earlier binding of that control). take_learned() hands
  // the new binding over once, so the caller can save the bindings file.
  //
  // Learn works from sound too (hear()): from the first block after learn()
  // each of level, low, mid and high keeps its lowest normalised value; its
  // rise is its value now less that lowest. A band (low, mid, high) whose
  // rise is 0.4 or more is a candidate; of the candidates the one that rises
  // most wins (rises within 0.05 of each other: the larger rise of the raw,
  // ungained value, as the automatic gain lifts any band that wakes from
  // silence to near 1). When all three bands rise (the music got louder, not
  // one band), or only level does, level wins. The same winner three blocks
  // running is bound to `id` (`audio = "low"`, default shaping), replacing
  // every earlier audio binding of that parameter. Whichever comes first,
  // a MIDI control or the sound, is bound; learning then ends.
  void learn(live::ParamId id) {
    learning_ = id;
    audio_learn_ = {};
  }
  void cancel_learn() { learning_.reset(); }
  std::optional<live::ParamId> learning() const { return learning_; }
  bool take_learned(Binding& out);

  Tempo& tempo() { return tempo_; }
  const Tempo& tempo() const { return tempo_; }
  const ControlCounters& counters() const { return counters_; }
  // The last kMonitorLines events, oldest first: "midi cubism: cc 20 ch1 = 0.50 -> mosaic.zoom".
  template <typename F>
  void for_each_monitor_line(F&& f) const {
    const std::size_t n = monitor_count_ < kMonitorLines ? monitor_count_ : kMonitorLines;
    for (std::size_t i = 0; i < n; ++i) f(monitor_[(monitor_count_ - n + i) % kMonitorLines].view());
  }

 private:
  struct BindingState {
    live::ParamId id = -1;         // resolved parameter, -1 for actions
    bool picked_up = false;
    double last_target = -1.0;     // the last unit value this control asked for
    double last_written = 0.0;     // the parameter value it last wrote
    bool wrote = false;            // last_written is set
    bool pressed = false;          // for actions: edge detection
    // audio: the follower, the smoothed position, and the last position sent (-1: none yet)
    double envelope = 0.0, smoothed = 0.0, sent = -1.0;
  };
  // Learn from sound: level, low, mid, high (in that order) since learn().
  struct AudioLearn {
    static constexpr float kNone = std::numeric_limits<float>::infinity();  // no block yet
    std::array<float, 4> lowest{kNone, kNone, kNone, kNone}, lowest_raw{kNone, kNone, kNone, kNone};
    int leader = -1;  // the band that won the last block, -1: none
    int held = 0;     // blocks running it has won
  };
  struct PortDecoder {
    FixedString<64> port;
    MidiDecoder decoder;
  };

  void handle_midi(const DeviceEvent& event, std::int64_t cause, std::int64_t now_ns);
  void handle_osc(const DeviceEvent& event, std::int64_t cause);
  void handle_hid(const DeviceEvent& event, std::int64_t cause);
  // A bound control moved to `position` (0..1); `continuous` allows soft takeover.
  void drive(std::size_t binding, double position, bool continuous, std::int64_t cause);
  void bad(const char* what, std::string_view detail);
  void monitor(const char* format, ...) __attribute__((format(printf, 2, 3)));
  double pending_or_current(live::ParamId id) const;
  void learn_from(const audio::AudioFeatures& block);
  MidiDecoder& decoder_for(std::string_view port);

  live::ParamSet& params_;
  Bindings bindings_;
  std::vector<BindingState> states_;
  std::vector<PortDecoder> decoders_;

  std::vector<double> pending_;
  std::vector<double> asked_;  // what pending_ was asked as, before the usable range held it (ParamSet::asked)
  std::vector<std::int64_t> pending_cause_;
  std::vector<char> touched_;
  std::vector<live::ParamId> touched_order_;
  std::vector<Action> actions_;

  struct LfoSlot {
    bool active = false;
    Lfo lfo;
    double base_unit = 0.0;
    double last_written = 0.0;
  };
  std::vector<LfoSlot> lfos_;

  struct FadeSlot {
    bool active = false;
    double from = 0.0, to = 0.0;
    std::int64_t start_ns = 0, duration_ns = 0;
    std::int64_t cause = -1;
  };
  std::vector<FadeSlot> fades_;
  std::size_t fading_ = 0;

  std::optional<live::ParamId> learning_;
  AudioLearn audio_learn_;
  std::optional<Binding> learned_;
  Tempo tempo_;
  ControlCounters counters_;
  std::array<FixedString<128>, kMonitorLines> monitor_{};
  std::size_t monitor_count_ = 0;
};

}  // namespace cubism::controllers
