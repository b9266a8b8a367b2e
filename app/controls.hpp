// The controllers of a run, wired to its frame loop: the inbox every device
// thread pushes into, the router that turns events into parameter changes
// and actions, the OSC server, the bindings file and the presets folder
// (watched, in live, by a thread of their own), and the control log (written
// in live, replayed in render). The frame loop calls before_slice(t) once per
// sliced frame: that is where the events of the frame are applied and
// stamped with t. It also sends what the parameters hold back to the
// controllers, once a frame: OSC feedback, MIDI feedback, OSCQuery's values.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "capture/clip_transport.hpp"
#include "controllers/control_inbox.hpp"
#include "controllers/control_log.hpp"
#include "controllers/control_router.hpp"
#include "controllers/midi_output.hpp"
#include "controllers/osc_feedback.hpp"
#include "controllers/oscquery_server.hpp"
#include "controllers/osc_server.hpp"
#include "controllers/presets.hpp"
#include "live/param_set.hpp"
#include "live/transport_params.hpp"

namespace cubism::controllers {
class LinkTempo;
class MidiInput;
class HidBackend;
class HidInput;
}

namespace cubism::live {
class Engine;
}

namespace cubism::app {

// A style switch a frame asks for: a device's, a key's or the panel's
// (every input of a bank: `input` -1), or one a bank's control log replays
// (the input it took effect in, its line's "input").
struct StyleRequest {
  controllers::FixedString<64> style;  // empty: the next in the catalog; "b.NAME": layer b's
  std::int64_t cause = -1;             // control-log line that asked, or -1
  int input = -1;
  // Replayed: the frame the live switch caught up from (its line's "value"),
  // for Engine::request_style; -1: none logged (a performer's request, an older log).
  std::int64_t from = -1;
};

// What the frame loop should do after the controls of a frame were applied.
struct FrameActions {
  std::optional<bool> freeze;  // set: freeze (true) or release (false)
  bool toggle_freeze = false;
  bool switch_style = false;   // to `style`; empty: the next in the catalog (the frame's last request)
  controllers::FixedString<64> style;
  std::int64_t style_cause = -1;  // control-log line of the device event that asked, or -1
  // Every style switch of the frame, the last for each input they name, in
  // the order asked (a scene takes the last that is its own or every
  // input's). Held by the Controls: valid until their next before_slice.
  std::span<const StyleRequest> style_switches;
  // The input bank's triggers this frame, the last of each: "N" or "NAME"
  // (empty: none), logged when they take effect (app/input_bank.hpp).
  controllers::FixedString<64> input, input_b, cue;
  std::int64_t input_cause = -1, input_b_cause = -1;
};

class Controls {
 public:
  // `inbox_capacity`: the device events held between two frames (a run
  // without devices, such as an installation's scene, needs few).
  explicit Controls(live::ParamSet& params, std::size_t inbox_capacity = 4096);
  ~Controls();
  Controls(const Controls&) = delete;
  Controls& operator=(const Controls&) = delete;

  // Loads a bindings file and, in live, watches it. "" or "FILE:LINE:COLUMN: what".
  std::string load_bindings(const std::filesystem::path& path, bool watch);
  // OSC on `bind`:`port`; its /cubism/subscribe adds clients to the OSC feedback.
  std::string start_osc(const std::string& bind, int port);
  // Feedback to controllers (docs/guide.md, "Feedback"). Every parameter
  // change, whatever made it, is sent once a frame (at the end of
  // before_slice) to the OSC feedback's clients, to the MIDI output's
  // controls with `feedback = true`, and to OSCQuery's copy of the values.
  // OSC feedback to "HOST:PORT" from now on: "" or what is wrong with it.
  std::string add_osc_feedback(const std::string& target);
  // Forwarding (`live --osc-forward HOST:PORT`, an installation's [controls]
  // peers; before the first frame): every control change these controls
  // apply from now on, whatever made it (a device, a key, the panel, a
  // preset's fade, an LFO), is sent once a frame to the peer as the OSC
  // message that makes the same change there (controllers::OscForward):
  // a parameter's value raw (/cubism/forwarded/STYLE/PARAM/raw d VALUE), the
  // actions tap, style, input, cue, freeze (on or off; a toggle is not
  // forwarded here: see freeze_toggled), restart, cue_point and jump as
  // their OSC forms; "the next style" (key N, --cycle-styles) as the style
  // it names here. A preset recall, a reseed, play and pause go as the
  // parameter values they set. What a forwarded message changed is never
  // forwarded again. "" or what is wrong.
  std::string add_osc_forward(const std::string& target, std::string_view option = "--osc-forward");
  // Forwarding: the frame loop decided this frame's freeze toggle (a key, the
  // panel, a MIDI binding: FrameActions::toggle_freeze) and the time is now
  // `frozen`: the peers get that state (freeze 1 or 0), sent at once, so they
  // freeze and release with this instance whatever their own state was.
  void freeze_toggled(bool frozen);
  // Forwarding, an installation's scene: when its first frame is drawn (its
  // turn, or its fade-in, begins) its style (and layer b's) goes to the
  // peers as a style switch, so they follow the playlist's turns.
  void forward_styles_at_start() { forward_styles_ = true; }
  // OSCQuery on 127.0.0.1:`port` (0: a free one), describing the OSC server
  // started before (start_osc). "" or why not.
  std::string start_oscquery(int port);
  // Replaces the bindings as a reload does (the MIDI feedback follows). "" or the bindings left out.
  std::string set_bindings(const controllers::Bindings& bindings);
  // MIDI through RtMidi: a virtual input port `port_name`, plus connections to
  // the hardware ports `connect` names ("all", "none", or a comma-separated
  // list of name fragments). Returns "" or why MIDI is off (not fatal live).
  // With it comes the feedback output, a virtual port `port_name`-out
  // connected to the same hardware ports (said once if it cannot be had).
  // `api`: "alsa", "jack", or "auto" (the ALSA sequencer, else JACK).
  std::string start_midi(const std::string& api, const std::string& port_name, const std::string& connect);
  // Ableton Link (`live --link`, controllers/link_tempo.hpp): from the next
  // frame the tempo clock follows the session's tempo and phase, and a tap or
  // a MIDI clock changes the session's tempo. `discovery`: join the peers on
  // the network; false: a session of one, offline (tests).
  void start_link(bool discovery);
  controllers::LinkTempo* link() { return link_.get(); }
  // HID through hidapi: opens the devices the bindings name (now, and again
  // whenever the bindings change), reopening them when they are replugged.
  void start_hid();
  std::string record(const std::filesystem::path& path);
  // The presets of `style` in `folder` (which need not exist). "" or the malformed files, one a line.
  std::string open_presets(const std::filesystem::path& folder, const std::string& style);
  // The same over a search list (controllers::preset_search): the first folder's preset of a name wins.
  std::string open_presets(const std::vector<std::filesystem::path>& folders, const std::string& style);
  // The active style changed: its presets are listed from now on.
  void set_style(const std::string& style);
  // Layer b's style at the start (--style-b; empty: no layer b). Its
  // switches are followed from the lines that log them (log_style_switch,
  // "b.NAME"): a reseed with target "b" steps that style's seed.
  void set_style_b(std::string_view style) { style_b_.assign(style); }
  // Live: the style switched to shows from the frame at t. Logged then (not
  // when asked for), so a replay switches at the very frame the live run did.
  // `from`: the frame its catch-up began at (Engine::switch_caught_up_from),
  // logged as the line's "value" so a replay catches up from it too.
  void style_switched(double t, const std::string& style, std::int64_t cause, std::int64_t from = -1);
  // Live with an input bank (these are input 0's controls, which hold its
  // one control log): input `input`'s layer a switched to `style` (layer b
  // to "b.NAME"), shown
  // from the frame input 0's time stamps t. Logged, naming the input, so a
  // replay switches that input at that very frame (each input's switch
  // shows when its own style has caught up).
  void log_style_switch(double t, std::string_view style, std::int64_t cause, std::size_t input, std::int64_t from = -1);
  // A switch of a run's without a bank (no input named): layer b's, whose presets are not listed.
  void log_style_switch(double t, std::string_view style, std::int64_t cause, std::int64_t from = -1);
  // Style switches and preset recalls wait for the next beat (1) or bar (2)
  // of the tempo while the parameter `quantize` (mix.quantize) says so;
  // they are logged when they go ahead. -1: never (the default).
  void quantize_by(live::ParamId quantize) { quantize_id_ = quantize; }
  // Live with an input bank: input `index` shows (in layer b where `layer_b`)
  // from the frame at t; logged then, as a style switch is.
  void input_switched(double t, std::size_t index, std::int64_t cause, bool layer_b);
  // Valid until the next poll_files(), set_style(), open_presets() or save_preset(): those may replace it.
  const controllers::PresetLibrary& presets() const { return *presets_; }
  // Starts a crossfade to a preset of the active style; fade < 0: the preset's own time.
  // "" or why not (unknown preset). The changes are logged with the action as their cause.
  std::string recall_preset(std::string_view name, double fade_seconds, std::int64_t now_ns, std::int64_t cause = -1);
  // Saves the active style's values as `name`. "" or what went wrong.
  std::string save_preset(const std::string& name);
  // The outcome of the last preset recall or save, for the panel.
  const std::string& preset_message() const { return preset_message_; }
  // "NAME=SHAPE[:DEPTH[:DIVISION]]", e.g. "mosaic.zoom=sine:0.2:1": a beat-synced LFO. "" or what is wrong.
  std::string add_lfo(std::string_view text);
  std::string replay(const std::filesystem::path& path);

  // A key, the GUI or the command line asked for an action.
  void act(controllers::ActionKind kind, double value = -1.0, std::string_view target = "") {
    router_.act(kind, value, target);
  }
  // One analysed block of sound (live: each block the audio input gave since
  // the last frame, before before_slice; render --audio: the sound file's
  // blocks through the frame's time): the audio bindings follow it
  // (ControlRouter::hear).
  void hear(const audio::AudioFeatures& block) {
    ++blocks_heard_;
    router_.hear(block);
  }
  // The blocks hear() was given, from the start.
  std::uint64_t blocks_heard() const { return blocks_heard_; }
  // A direct change (GUI, keyboard, presets).
  void change(live::ParamId id, double value) { router_.change(id, value); }

  // Before slicing the frame that shows t: feeds the replay (render) or drains
  // the inbox (live), applies the frame's changes, logs them stamped t.
  FrameActions before_slice(double t, std::int64_t now_ns);
  // After presenting that frame: samples control latency (event arrival to presentation).
  // Live with a log: also records t as a presented frame.
  void presented(double t, std::int64_t now_ns);
  // Render replaying a recorded live session: the t of its output frame k, if the log has one.
  std::optional<double> replay_frame_time(std::int64_t k) const;
  bool replays_frame_times() const { return replay_ && !replay_->frame_times().empty(); }
  // Live with a log: the engine's quality decision, and a frame missing from
  // the input recording, logged stamped t (the frame they concern is in the line).
  void quality_changed(double t, std::int64_t frame, int level) { log_.quality(t, frame, level); }
  void recording_gap(double t, std::int64_t frame) { log_.recording_gap(t, frame); }
  // The clip transport of the run's input (--transport), which outlives
  // this. Live: before_slice hands it the transport.* values and the
  // transport actions (play, pause, restart, cue_point, jump) each frame,
  // and logs the decisions it made (each names the cube frame it acts
  // from). Render replaying a log: it follows the log's decisions instead.
  void attach_transport(capture::ClipTransport& transport, const live::TransportParamIds& ids);
  // The input bank (these controls input 0's, the performer's): input
  // `input`'s transport, attached to `own` (that input's scene's controls),
  // is handed over to these, which drive it and log its decisions (each line
  // naming the input) from now on; render replaying a log makes it follow
  // the log's decisions for that input. `ids`: these controls' transport.*.
  void adopt_transport(std::size_t input, Controls& own, const live::TransportParamIds& ids);
  // The input bank's contract: the transport.* parameters and the transport
  // actions (play, pause, restart, cue_point, jump, scrub) act on the SHOWN
  // input's transport alone. From the next frame they act on input
  // `input`'s (none if it has no transport: a camera, a synthetic input).
  // A transport keeps its own state when the picture switches to it; a
  // parameter acts on it once its value moves (as the bank's knobs do on
  // the scenes' other parameters).
  void aim_transport(std::size_t input) { aimed_ = input; }
  // Before the first frame (live): input `input`'s transport (nullptr: none)
  // and what these controls ask of it; hand_transport_request() gives it a
  // request changed here (a deck's start: its speed, loop points, cues).
  capture::ClipTransport* transport_of(std::size_t input) {
    return input < transports_.size() ? transports_[input].transport : nullptr;
  }
  capture::TransportRequest* transport_request_of(std::size_t input) {
    return transport_of(input) ? &transports_[input].request : nullptr;
  }
  void hand_transport_request(std::size_t input) {
    if (capture::ClipTransport* transport = transport_of(input)) transport->request(transports_[input].request);
  }
  // Live: the cube frames `engine` (input `input`'s) stood in for since the
  // last call, logged stamped t, a run of consecutive frames a line (render
  // stands the same frames in: Engine::follow_stand_ins).
  void log_stand_ins(double t, std::size_t input, live::Engine& engine);
  // Render: the replayed log (nullptr without one): its quality decisions and recording gaps.
  const controllers::ControlReplay* replayed() const { return replay_.get(); }
  // Live, a few times a second, at a frame boundary: puts in force what the
  // file watcher read and parsed since the last call (a changed bindings file,
  // changed or added presets; a malformed file is said once by the watcher and
  // the last good version stays), and saves learned bindings. The first call
  // starts the watcher thread; after that, a call with nothing new allocates nothing.
  void poll_files(double t);
  // The file watcher's completed looks (0 before the first poll_files): a
  // look that began after an edit ended when this has grown by two (tests wait for that).
  std::uint64_t file_looks() const;

  const live::ParamSet& params() const { return params_; }
  controllers::ControlInbox& inbox() { return inbox_; }
  controllers::ControlRouter& router() { return router_; }
  const controllers::OscServer* osc() const { return osc_.get(); }
  const controllers::OscFeedback* osc_feedback() const { return osc_feedback_.get(); }
  const controllers::OscQueryServer* oscquery() const { return oscquery_.get(); }
  const controllers::OscForward* osc_forward() const { return forward_.get(); }
  const controllers::MidiOutput* midi_output() const { return midi_out_.get(); }
  // Median and 95th percentile of control latency in ms; samples == 0 when none were measured.
  struct Latency {
    std::size_t samples = 0;
    double median_ms = 0.0, p95_ms = 0.0;
  };
  Latency latency() const;
  void finish();  // flushes and closes the log

 private:
  live::ParamSet& params_;
  controllers::ControlInbox inbox_;
  controllers::ControlRouter router_;
  std::unique_ptr<controllers::OscServer> osc_;
  std::string osc_bind_;
  // Feedback: what was last sent of each parameter (NaN: nothing yet), this frame's changes.
  std::unique_ptr<controllers::OscFeedback> osc_feedback_;
  std::unique_ptr<controllers::OscQueryServer> oscquery_;
  std::unique_ptr<controllers::MidiOutput> midi_out_;
  controllers::MidiFeedback midi_feedback_;
  std::vector<double> feedback_sent_;
  std::vector<controllers::FeedbackChange> feedback_changes_;
  controllers::OscFeedback& feedback_sender();  // made (and started) at the first need
  void publish_feedback();
  void bindings_changed() { midi_feedback_.set_bindings(router_.bindings(), params_); }
  // Forwarding: the sender, the value each parameter last had in common with
  // the peers (sent, or set by a forwarded message; NaN before the first
  // frame), the control-log lines of this frame's forwarded events.
  std::unique_ptr<controllers::OscForward> forward_;
  std::vector<double> forward_known_;
  std::vector<std::string> forward_addresses_;  // by ParamId: "/cubism/forwarded/[b/]STYLE/PARAM/raw"
  std::vector<std::int64_t> forwarded_lines_;
  controllers::ForwardMessage forward_message_;
  bool forward_started_ = false;
  bool forward_styles_ = false;  // forward_styles_at_start
  // One message to the peers' queue: "/cubism/forwarded/" + rest, one argument of `type` ('N': none).
  void forward(std::string_view rest, char type, double number = 0.0, std::string_view text = {});
  bool forwarded_cause(std::int64_t cause) const;
  void note_forwarded_changes();  // after each apply(): what forwarded events set is known to the peers
  void forward_actions();         // the actions of this frame's first apply() not caused by a forward
  void forward_changes();         // the values that differ from what the peers know
  std::unique_ptr<controllers::MidiInput> midi_;
  std::unique_ptr<controllers::LinkTempo> link_;
  std::unique_ptr<controllers::HidBackend> hid_backend_;
  std::unique_ptr<controllers::HidInput> hid_;
  std::vector<std::string> hid_selectors_;
  void restart_hid();
  controllers::ControlLogWriter log_;
  std::unique_ptr<controllers::ControlReplay> replay_;
  // The presets of each style read so far, one library a style (live: the
  // watcher reads every style's, so that a style switch reads no file here);
  // replaced whole by the watcher's copies. presets_ is the active style's.
  using PresetShelf = std::vector<controllers::PresetLibrary>;
  std::unique_ptr<PresetShelf> shelf_;
  controllers::PresetLibrary* presets_ = nullptr;
  std::uint64_t presets_generation_ = 0;  // counts open_presets and save_preset: older copies are stale
  controllers::PresetLibrary* on_shelf(std::string_view style);
  std::string style_;
  std::string style_b_;  // layer b's active style (set_style_b, log_style_switch); empty: none
  std::string preset_message_;
  // A reseed action: the active style's (layer b's with target "b") STYLE.seed one on. Whether it changed one.
  bool reseed(std::string_view target, std::int64_t cause);

  std::filesystem::path bindings_path_;
  bool watch_bindings_ = false;
  std::filesystem::file_time_type bindings_stamp_{};  // of the version in force (or just saved)
  // Reads and parses the watched files off the frame-loop thread (controls.cpp).
  class FileWatch;
  std::unique_ptr<FileWatch> watch_;  // started by the first poll_files()

  // The clip transports these controls drive (by input: [0] this scene's
  // own, a bank's others adopted; nullptr: none) and what they ask each for.
  struct TransportTarget {
    capture::ClipTransport* transport = nullptr;
    capture::TransportRequest request;
  };
  std::vector<TransportTarget> transports_;
  std::size_t aimed_ = 0;  // the one the controls act on (the shown input's)
  TransportTarget* aimed_target() {
    return aimed_ < transports_.size() && transports_[aimed_].transport ? &transports_[aimed_] : nullptr;
  }
  live::TransportParamIds transport_ids_;
  capture::TransportRequest seen_;  // the transport.* values last frame: their changes go to the aimed transport
  // This frame's applied changes and actions, into transport_request_'s commands.
  void note_transport_changes();
  // Hands the request over (live) and logs the decisions made since, stamped t.
  void update_transport(double t);

  struct Deferred {
    controllers::Action action;
    double at_beat = 0.0;
  };
  std::vector<Deferred> deferred_;  // quantised actions waiting for their beat (at most kMostDeferred)
  live::ParamId quantize_id_ = -1;
  void quantize(std::int64_t now_ns);
  std::vector<controllers::DeviceEvent> drained_;
  std::vector<controllers::AppliedChange> applied_;
  std::vector<controllers::Action> actions_;
  std::vector<StyleRequest> style_requests_;  // this frame's (FrameActions::style_switches)
  void request_style(const controllers::Action& action, FrameActions& out);
  std::vector<std::int64_t> arrivals_;       // this frame's device events
  std::vector<double> latency_ms_;           // ring of samples
  std::size_t latency_count_ = 0;
  double last_t_ = 0.0;
  std::uint64_t blocks_heard_ = 0;
};

}  // namespace cubism::app
