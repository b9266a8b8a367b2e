#pragma once
// The control log: every control event of a performance, one JSON object a
// line, stamped with t, the cube time of the first frame sliced after the
// event was applied (docs/architecture.md, "Time"). Written live, replayed by render.
//
//   {"t": 12.0, "source": "param", "name": "mosaic.zoom", "value": 1.5}
//   {"t": 12.0, "source": "param", "name": "mosaic.zoom", "value": 1.5, "cause": 7}
//   {"t": 12.1, "source": "param", "name": "mosaic.zoom", "value": 2.25, "cause": "audio.low"}
//   {"t": 12.5, "source": "action", "action": "style", "cause": "audio.beat"}
//   {"t": 30.0, "source": "midi", "port": "cubism", "bytes": [176, 20, 127]}
//   {"t": 31.0, "source": "osc", "address": "/cubism/mosaic/zoom", "args": [0.5]}
//   {"t": 40.0, "source": "hid", "device": "046d:c21d", "report": [0, 128, 127, 0]}
//   {"t": 41.0, "source": "action", "action": "freeze", "value": 1}
//   {"t": 41.5, "source": "action", "action": "style", "target": "voronoi", "input": 1, "cause": 7}
//   {"t": 42.0, "source": "bindings", "event": "reload", "file": "bindings.toml"}
//   {"t": 42.37, "source": "frame"}
//   {"t": 43.0, "source": "osc", "address": "/cubism/mosaic/zoom", "args": [null]}
//   {"t": 43.0, "source": "quality", "frame": 55, "level": 1}
//   {"t": 43.0, "source": "recording", "missing": 57}
//   {"t": 44.0, "source": "transport", "frame": 60, "playing": true, "speed": -0.5, "loop_in": 0.0,
//    "loop_out": 1.0, "position": 31.5}
//   {"t": 44.0, "source": "transport", "input": 1, "frame": 12, "playing": true, "speed": 1.0, ...}
//   {"t": 45.0, "source": "stand_in", "frame": 70, "count": 2}
//   {"t": 45.0, "source": "stand_in", "input": 1, "frame": 33, "count": 1}
//   {"t": 46.0, "source": "tempo", "bpm": 124.5, "beats": 1031.2640625}
//   {"t": 47.0, "source": "tempo", "bpm": 120.0, "beats": 88.5, "clock": "audio"}
//
// null stands for an OSC argument live refused (a blob, a number that is not
// finite); "truncated": true marks a device event cut to fit, which live
// counted as bad and so does the replay.//
// "input" on an action line names the input of a bank the action took
// effect in (live --deck: each scene's style switch is a line of its own, at
// the frame it showed there); without it (a log of one input, an older
// log) the action is every input's.
//
// A "frame" line records the t of each frame live presented; render, given
// such a log, shows exactly those times, so the replay equals the
// performance frame for frame (freezes and catch-ups included).
//
// A "quality" line is a decision of live's adaptive quality: from cube
// frame "frame" on the analysis ran at "level" (0 .. 3); render, given such
// a log, analyses each frame at the level it had live. A "recording" line
// names a cube frame missing from the input recording (render stands the
// frame before it in, so the later frames keep their live indices).
// A "transport" line is a decision of the clip transport (--transport): from
// cube frame "frame" on it played with that state ("position" in clip
// frames, printed to read back exactly); render, given such a log, plays
// the clip through the transport by these decisions, frame for frame.
// "input" names the input of a bank (`live --input A --input B`, a deck)
// whose transport decided; a line without it is input 0's (every log
// written before banks had transports).
// A "stand_in" line says that live stood cube frames "frame" .. "frame" +
// "count" - 1 of "input" (0 without it) in for by the frame before them
// (the analysis fell behind and the capture queue dropped them); render,
// given such a log, stands in the same frames, so a replay from the clip
// itself (not the input recording, which lacks them anyway) equals the show.
// A "tempo" line, written once a frame while an outside clock (Ableton
// Link, `live --link`; the tempo heard, `--tempo audio`: "clock" says
// which, "link" when absent) leads the tempo, is its tempo and the beat count at
// that frame's time after Link was read; replay makes the tempo clock follow
// it there (Tempo::follow at the render clock's time of t), so from that
// point of the frame on (the LFOs, mix.quantize's beats and bars) the beat
// is the live run's, which a Link session of the past cannot give again.
//
// "cause" is the line number (from 1) of the device event that caused a
// parameter change, or the audio source ("audio.level", "audio.low",
// "audio.mid", "audio.high", "audio.onset", "audio.beat", "audio.bpm") of
// a change or action an audio binding made (ControlRouter::hear); read back
// as audio_cause(source). Replay applies, before slicing the frame that
// shows t, that frame's lines (those before its frame line; a log without
// frame lines: every event stamped <= t) in log order: parameter events
// as recorded (an audio one too); a device event with no recorded effects
// (a hand-written log) goes through the bindings.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "controllers/audio_source.hpp"
#include "controllers/control_router.hpp"
#include "controllers/device_event.hpp"
#include "live/param_set.hpp"

namespace cubism::controllers {

// A clip transport decision (capture::TransportDecision, spelt out here: controllers sit beside capture).
struct TransportLine {
  std::int64_t frame = 0;
  bool playing = true;
  double speed = 1.0, loop_in = 0.0, loop_out = 1.0, position = 0.0;
  std::int64_t input = 0;  // of a bank; 0 with one input
};

class ControlLogWriter {
 public:
  ControlLogWriter() = default;
  ~ControlLogWriter();
  ControlLogWriter(const ControlLogWriter&) = delete;
  ControlLogWriter& operator=(const ControlLogWriter&) = delete;

  // Creates or truncates the file; "" or one line naming what is wrong.
  std::string open(const std::filesystem::path& path);
  bool is_open() const { return file_ != nullptr; }
  void close();

  // Each returns the line number it wrote (from 1), or -1 when not open or
  // when a time or value is not finite: such a line is dropped and counted,
  // never written (JSON has no NaN). Strings are written as valid UTF-8 (a
  // byte that is not becomes U+FFFD); an OSC argument of a type Cubism does
  // not take, or a number that is not finite, is written as null.
  std::int64_t device(double t, const DeviceEvent& event);
  std::int64_t param(double t, const live::ParamSpec& spec, double value, std::int64_t cause);
  // `input` >= 0: the bank input it took effect in ("input"); -1: none named.
  std::int64_t action(double t, const Action& action, int input = -1);
  std::int64_t bindings(double t, std::string_view event, std::string_view file);
  std::int64_t frame(double t);
  std::int64_t quality(double t, std::int64_t frame, int level);
  std::int64_t recording_gap(double t, std::int64_t frame);
  std::int64_t transport(double t, const TransportLine& decision);
  // Cube frames first .. first + count - 1 of `input` were stood in for live.
  std::int64_t stand_in(double t, std::int64_t input, std::int64_t first, std::int64_t count);
  // While an outside clock leads the tempo (Ableton Link, the tempo heard):
  // its tempo and the beat count it gave at this frame's time, once a frame
  // (a "tempo" line). `audio`: the clock is the tempo heard ("clock": "audio").
  std::int64_t tempo(double t, double bpm, double beats, bool audio = false);
  void flush();
  // Lines dropped because a time or value was not finite.
  std::uint64_t dropped() const { return dropped_; }

 private:
  std::int64_t finish_line();
  // The file is open and `t` and `value` are finite; counts the line dropped if not.
  bool writable(double t, double value = 0.0);

  std::FILE* file_ = nullptr;
  std::string line_;  // reused
  std::int64_t lines_ = 0;
  std::uint64_t dropped_ = 0;
};

enum class LoggedKind : std::uint8_t { param, device, action, bindings, frame, quality, recording_gap, transport, stand_in,
                                       tempo };


struct LoggedEvent {
  std::int64_t line = 0;
  double t = 0.0;
  LoggedKind kind = LoggedKind::param;
  // param
  live::ParamId param = -1;
  double value = 0.0;
  std::int64_t cause = -1;  // a line (>= 1), an audio source (audio_cause(), <= -2), or -1: none
  // device
  DeviceEvent device;
  bool has_recorded_effects = false;
  // action
  Action action;
  int input = -1;  // the bank input it took effect in ("input"), -1: none named (every input)
  // quality (frame, level), recording_gap (frame), stand_in (stand_in_input, frame, count)
  std::int64_t frame = -1;
  int level = 0;
  std::int64_t stand_in_input = 0, count = 0;
  // transport
  TransportLine transport;
  // tempo
  double bpm = 0.0, beats = 0.0;
  bool audio_clock = false;  // "clock": "audio" (else Link's)
};

// Reads a whole log, resolving parameter names against `params`. On failure
// returns "FILE:LINE: what is wrong" (one line, any value quoted cut short)
// and leaves `out` empty.
std::string read_control_log(const std::filesystem::path& path, const live::ParamSet& params,
                             std::vector<LoggedEvent>& out);
// The same for a log's text, named `name` in messages (no file needed).
std::string parse_control_log(std::string_view text, std::string_view name, const live::ParamSet& params,
                              std::vector<LoggedEvent>& out);

// Steps through a read log as render's clock advances.
class ControlReplay {
 public:
  explicit ControlReplay(std::vector<LoggedEvent> events);

  // Feeds the events of the next frame, in log order: parameter events as
  // changes, device events without recorded effects through the router's
  // bindings, actions into `actions`. A log with frame lines (a recorded
  // show) is fed one frame a call: the lines not fed yet up to and
  // including the next frame line, whatever their t (lines live wrote in
  // frame k, render applies in frame k, so the frames of a freeze, which all
  // show one t, keep their own changes). A log without (hand-written) is fed
  // by time: every event stamped <= t not fed yet. `now_ns` stands in for
  // the arrival time (tempo). Returns how many events (frame lines
  // included) it fed.
  std::size_t feed_until(double t, std::int64_t now_ns, ControlRouter& router);

  std::size_t remaining() const { return events_.size() - next_; }
  // The presented times of a recorded live session, in order; empty for a hand-written log.
  const std::vector<double>& frame_times() const { return frame_times_; }
  // The live run's quality decisions and recording gaps, in log order.
  struct QualityLine {
    std::int64_t frame = 0;
    int level = 0;
  };
  const std::vector<QualityLine>& quality_decisions() const { return quality_; }
  const std::vector<std::int64_t>& recording_gaps() const { return gaps_; }
  // The live run's clip transport decisions, in log order.
  // Every input's (TransportLine::input says whose).
  const std::vector<TransportLine>& transport_decisions() const { return transport_; }
  // Input `input`'s alone, as the transport follows them.
  std::vector<TransportLine> transport_decisions_of(std::int64_t input) const;
  // The cube frames of `input` live stood in for (stand_in lines), ascending.
  std::vector<std::int64_t> stand_ins_of(std::int64_t input) const;
  // Whether line `line` is an action line (not a device event that asked for one).
  bool is_action_line(std::int64_t line) const { return find_action_line(line) != nullptr; }
  // The bank input action line `line` names ("input"); -1: none (every input) or no such action line.
  int action_input(std::int64_t line) const {
    const ActionLine* found = find_action_line(line);
    return found ? found->input : -1;
  }
  // For "the log wins" (render --controls with --audio): whether the log has
  // a param line for `param` caused by `source` ("cause": "audio.low"), and
  // whether it has an action line caused by `source`.
  bool holds_audio(AudioSource source, live::ParamId param) const;
  bool holds_audio_actions(AudioSource source) const { return audio_actions_[static_cast<std::size_t>(source)]; }
  // The highest bank input an action line names; -1: none names one.
  int highest_action_input() const {
    int highest = -1;
    for (const ActionLine& a : action_lines_) highest = std::max(highest, a.input);
    return highest;
  }

 private:
  std::vector<LoggedEvent> events_;
  std::vector<double> frame_times_;
  std::vector<QualityLine> quality_;
  std::vector<std::int64_t> gaps_;
  std::vector<TransportLine> transport_;
  struct ActionLine {
    std::int64_t line = 0;
    int input = -1;
  };
  std::vector<ActionLine> action_lines_;  // sorted by line
  std::vector<std::pair<AudioSource, live::ParamId>> audio_params_;  // sorted, unique
  std::array<bool, kAudioSourceNames.size()> audio_actions_{};
  const ActionLine* find_action_line(std::int64_t line) const {
    const auto it = std::lower_bound(action_lines_.begin(), action_lines_.end(), line,
                                     [](const ActionLine& a, std::int64_t l) { return a.line < l; });
    return it != action_lines_.end() && it->line == line ? &*it : nullptr;
  }
  std::size_t next_ = 0;
};

}  // namespace cubism::controllers
