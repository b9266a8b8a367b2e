// The controllers of a run, wired to its frame loop: the inbox every device
// thread pushes into, the router that turns events into parameter changes
// and actions, the OSC server, the bindings file (watched), and the control
// log (written in live, replayed in render). The frame loop calls
// before_slice(t) once per sliced frame: that is where the events of the
// frame are applied and stamped with t (DESIGN.md section 3).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "controllers/control_inbox.hpp"
#include "controllers/control_log.hpp"
#include "controllers/control_router.hpp"
#include "controllers/osc_server.hpp"
#include "live/param_set.hpp"

namespace cubism::controllers {
class MidiInput;
}

namespace cubism::app {

// What the frame loop should do after the controls of a frame were applied.
struct FrameActions {
  std::optional<bool> freeze;  // set: freeze (true) or release (false)
  bool toggle_freeze = false;
};

class Controls {
 public:
  explicit Controls(live::ParamSet& params);
  ~Controls();
  Controls(const Controls&) = delete;
  Controls& operator=(const Controls&) = delete;

  // Loads a bindings file and, in live, watches it. "" or "FILE:LINE:COLUMN: what".
  std::string load_bindings(const std::filesystem::path& path, bool watch);
  std::string start_osc(const std::string& bind, int port);
  // MIDI through RtMidi: a virtual input port `port_name`, plus connections to
  // the hardware ports `connect` names ("all", "none", or a comma-separated
  // list of name fragments). Returns "" or why MIDI is off (not fatal live).
  std::string start_midi(const std::string& port_name, const std::string& connect);
  std::string record(const std::filesystem::path& path);
  std::string replay(const std::filesystem::path& path);

  // A key, the GUI or the command line asked for an action.
  void act(controllers::ActionKind kind, double value = -1.0) { router_.act(kind, value, ""); }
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
  // Live, a few times a second: reloads a changed bindings file (the last
  // good one stays in force when the new one is malformed) and saves learned bindings.
  void poll_files(double t);

  controllers::ControlInbox& inbox() { return inbox_; }
  controllers::ControlRouter& router() { return router_; }
  const controllers::OscServer* osc() const { return osc_.get(); }
  // Median and 95th percentile of control latency in ms; samples == 0 when none were measured.
  struct Latency {
    std::size_t samples = 0;
    double median_ms = 0.0, p95_ms = 0.0;
  };
  Latency latency() const;
  void finish();  // flushes and closes the log

 private:
  live::ParamSet& params_;
  controllers::ControlInbox inbox_{4096};
  controllers::ControlRouter router_;
  std::unique_ptr<controllers::OscServer> osc_;
  std::unique_ptr<controllers::MidiInput> midi_;
  controllers::ControlLogWriter log_;
  std::unique_ptr<controllers::ControlReplay> replay_;

  std::filesystem::path bindings_path_;
  bool watch_bindings_ = false;
  std::filesystem::file_time_type bindings_stamp_{};
  std::string last_bindings_error_;

  std::vector<controllers::DeviceEvent> drained_;
  std::vector<controllers::AppliedChange> applied_;
  std::vector<controllers::Action> actions_;
  std::vector<std::int64_t> arrivals_;       // this frame's device events
  std::vector<double> latency_ms_;           // ring of samples
  std::size_t latency_count_ = 0;
  double last_t_ = 0.0;
};

}  // namespace cubism::app
