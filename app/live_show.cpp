// `live`: one scene on its threads, shown at the live clock's time (the
// newest analysed frame less the look-ahead), paced at the output rate, in a
// window or headless, with the performer's controls and the live outputs.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "app/frame_loop.hpp"
#include "app/live_desk.hpp"
#include "app/session.hpp"
#include "app/session_stats.hpp"
#include "app/show_outputs.hpp"
#include "app/watchdog.hpp"
#include "capture/input_recorder.hpp"
#include "live/log.hpp"

namespace cubism::app {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

class LiveDriver final : public ShowDriver {
 public:
  LiveDriver(const SessionOptions& options, Scene& scene, ShowOutputs& outputs, LiveDesk& desk, LiveTime& time,
             const FrameCallback& on_frame)
      : options_(options),
        scene_(scene),
        engine_(scene.engine()),
        controls_(scene.controls()),
        outputs_(outputs),
        desk_(desk),
        time_(time),
        on_frame_(on_frame),
        pacer_(scene.prepared().fps),
        watchdog_(options.heartbeat) {}

  // The output rate paces the loop: headless, and in a window whose swap
  // does not wait for vsync (a virtual display), which would otherwise
  // present as fast as it can and starve the analysis of its core.
  bool before_frame(std::int64_t) override {
    if (!desk_.poll()) return false;
    elapsed_ = pacer_.wait();
    if (Clock::now() >= next_check_) {
      check_in();
      next_check_ = Clock::now() + std::chrono::milliseconds(250);
    }
    return true;
  }

  FrameTime time_of(std::int64_t) override {
    const std::int64_t last = engine_.ended() ? engine_.last_frame() : -1;
    if (engine_.ended() && last < 0) {
      failure_ = Failure::failed(engine_.error().empty() ? options_.input + ": no frames" : engine_.error());
      return {};
    }
    newest_ = engine_.newest_ingested();
    const std::optional<double> t = time_.next(newest_, elapsed_, last);
    // Now, while the cube holds t's frames (by the time the frame is
    // presented the analysis may have moved a small cube past them).
    near_stand_in_ = t && near_stand_in(engine_.cube(), *t);
    desk_.update_messages(!t);
    if (!t) return {FrameTime::Kind::wait, 0.0, 0, 0.0, newest_};
    last_t_ = *t;
    const std::int64_t now_ns = steady_now_ns();
    return {FrameTime::Kind::show, *t, now_ns, controls_.router().tempo().beats_at(now_ns), newest_};
  }

  void waiting() override { outputs_.hold(scene_.picture()); }

  void take_actions(const FrameActions& actions) override {
    if (actions.freeze) time_.freeze(*actions.freeze);
    if (actions.toggle_freeze) time_.toggle_freeze();
  }

  void before_slice(const FrameTime& time) override {
    if (const std::int64_t seen = engine_.frames_in(); seen != frames_seen_) {
      frames_seen_ = seen;
      last_input_ = Clock::now();
    }
    Mixer& mixer = scene_.mixer();
    mixer.input_quiet(Clock::now() - last_input_ > std::chrono::seconds(1) && !engine_.ended(),
                      std::chrono::duration<double>(pacer_.period()).count());
    if (drew_frozen_ && !time_.clock_frozen()) mixer.release_freeze(time.now_ns);  // before this frame replaces the held picture
    drew_frozen_ = time_.clock_frozen();
    desk_.showing(time.t, time.beats, {frames_out_, output_fps_, options_.lookahead});
  }

  Failure present(std::int64_t, const FrameTime&) override {
    live::ScopedStage timer(engine_.times(), live::Stage::output);
    if (desk_.take_snapshot_request()) outputs_.snapshot_next(frames_out_);
    return outputs_.present(scene_.picture());
  }

  bool presented(std::int64_t, const FrameTime& time) override {
    log_engine_decisions(time.t);
    controls_.presented(time.t, steady_now_ns());
    watchdog_.presented(frames_out_ + 1);
    if (std::string failed = watchdog_.take_error(); !failed.empty()) live::log_error(failed);
    const double frame_seconds = std::chrono::duration<double>(Clock::now() - last_presented_).count();
    last_presented_ = Clock::now();
    if (frame_seconds > 0) output_fps_ = output_fps_ == 0.0 ? 1.0 / frame_seconds : 0.9 * output_fps_ + 0.1 / frame_seconds;
    ++frames_out_;
    bool go_on = true;
    if (on_frame_) {
      FrameReport report{frames_out_ - 1, time.t, newest_, &scene_.picture(), std::nullopt, false,
                         near_stand_in_};
      on_frame_(report);
      if (report.freeze) time_.freeze(*report.freeze);
      go_on = !report.quit;
    }
    if (options_.frames >= 0 && frames_out_ >= options_.frames) go_on = false;
    const std::int64_t last = engine_.ended() ? engine_.last_frame() : -1;
    if (last >= 0 && time.t >= static_cast<double>(last)) go_on = false;  // played to the end (no --loop)
    return go_on;
  }

  // What the analysis decided or lost since the last frame, to the control
  // log stamped t (each line names the cube frame it concerns, so a replay
  // acts at that frame whatever t says): quality steps, and frames missing
  // from the input recording.
  void log_engine_decisions(double t) {
    live::QualityDecision decision;
    while (engine_.take_quality_decision(decision)) {
      controls_.quality_changed(t, decision.frame, decision.level);
      char line[96];  // said without allocating: a decision comes mid-show
      std::snprintf(line, sizeof line, "quality %d from frame %lld (%s)", decision.level,
                    static_cast<long long>(decision.frame),
                    decision.level > quality_level_ ? "the analysis fell behind" : "the analysis keeps up again");
      live::log_info(line);
      quality_level_ = decision.level;
    }
    std::int64_t missing = 0;
    while (engine_.take_recording_gap(missing)) {
      controls_.recording_gap(t, missing);
      ++recording_gaps_;
    }
  }
  std::int64_t recording_gaps() const { return recording_gaps_; }
  double last_t() const { return last_t_; }

  // `--record-input`: its warnings are said as they come.
  void watch_recorder(capture::InputRecorder* recorder) { input_recorder_ = recorder; }
  std::int64_t frames_out() const { return frames_out_; }
  std::int64_t missed_deadlines() const { return pacer_.missed(); }
  Failure& failure() { return failure_; }

 private:
  // A few times a second: shaders and files reloaded, what the recorders
  // and the inputs said since.
  void check_in() {
    if (!options_.shader_dir.empty()) scene_.gpu().tools.shaders.reload();
    if (input_recorder_)
      if (std::string warning = input_recorder_->take_warning(); !warning.empty()) live::log_warning(warning);
    if (std::string failed = engine_.take_recording_error(); !failed.empty())
      live::log_error(failed + " (recording stopped; the show goes on)");
    // An input gone quiet (a camera lost, a stuck read) is said once a spell, whichever sign comes first.
    const bool quiet = frames_seen_ > 0 && !engine_.ended() && Clock::now() - last_input_ > std::chrono::seconds(1);
    if (!quiet) quiet_said_ = false;
    if (const std::int64_t outages = engine_.source_outages(); outages > outages_logged_) {
      if (!quiet_said_)
        live::log_warning(options_.input + ": the camera was lost; the picture holds while it is looked for again (outage " +
                          std::to_string(outages) + ")");
      outages_logged_ = outages;
      quiet_said_ = true;
    }
    if (quiet && !quiet_said_) {
      live::log_warning(options_.input + ": no input frame for 1 s; the picture holds until frames come again");
      quiet_said_ = true;
    }
    if (std::string failed = engine_.take_second_error(); !failed.empty())
      live::log_error("--input2 " + options_.input2 + ": " + failed + " (its last frames hold)");
    controls_.poll_files(last_t_);
  }

  const SessionOptions& options_;
  Scene& scene_;
  live::Engine& engine_;
  Controls& controls_;
  ShowOutputs& outputs_;
  LiveDesk& desk_;
  LiveTime& time_;
  const FrameCallback& on_frame_;
  FramePacer pacer_;
  Watchdog watchdog_;
  capture::InputRecorder* input_recorder_ = nullptr;  // a supervisor's sign of life (and systemd's, under NOTIFY_SOCKET)
  double elapsed_ = 0.0;
  double last_t_ = 0.0;  // the last sliced t: stamps file events between frames
  bool near_stand_in_ = false;  // t of the frame being made lies on or next to a stand-in
  std::int64_t newest_ = -1, frames_out_ = 0, frames_seen_ = -1, outages_logged_ = 0, recording_gaps_ = 0;
  int quality_level_ = 0;  // the last decision logged
  Clock::time_point next_check_ = Clock::now(), last_input_ = Clock::now(), last_presented_ = Clock::now();
  double output_fps_ = 0.0;
  bool drew_frozen_ = false;  // whether the last frame drawn showed a frozen time
  bool quiet_said_ = false;   // this spell without input frames was said
  Failure failure_;
};

// Controls in live: a broken bindings file or a busy port is said once; the show goes on without it.
Failure configure_live_controls(const SessionOptions& options, Controls& controls) {
  if (!options.record_controls.empty())
    if (std::string error = controls.record(options.record_controls); !error.empty()) return Failure::bad_input(error);
  if (!options.bindings_file.empty())
    if (std::string error = controls.load_bindings(options.bindings_file, true); !error.empty())
      live::log_error(error + " (running without bindings)");
  if (options.osc_port >= 0)
    if (std::string error = controls.start_osc(options.osc_bind, options.osc_port); !error.empty())
      live::log_error(error + " (running without OSC)");
  if (options.midi)
    if (std::string error = controls.start_midi(options.midi_api, options.midi_port, options.midi_connect); !error.empty())
      live::log_warning(error + " (running without MIDI)");
  if (options.hid) controls.start_hid();
  return Failure::of(FailureKind::bad_input, prepare_controls(options, controls));
}

// The outputs live asks for: bad input when they cannot be had.
Failure open_live_outputs(const SessionOptions& options, const Prepared& p, render::WindowContext* window,
                          ShowOutputs& outputs) {
  if (window) outputs.show_in(*window);
  if (!options.v4l2_out.empty())
    outputs.loop_back(options.v4l2_out, options.v4l2_device ? options.v4l2_device() : nullptr);
  if (!options.record_output.empty()) outputs.record(options.record_output);
  return outputs.begin(p.width, p.height, p.fps);
}

// The frames that enter the cube, losslessly, with their capture times: `render --input` replays them.
Failure record_input(const SessionOptions& options, Scene& scene, std::unique_ptr<capture::InputRecorder>& recorder) {
  if (options.record_input.empty()) return {};
  const capture::SourceInfo& info = scene.prepared().info;
  recorder = std::make_unique<capture::InputRecorder>();
  if (std::string failed = recorder->open(options.record_input, info.width, info.height, info.fps); !failed.empty())
    return Failure::bad_input(failed);
  scene.engine().record_to(recorder.get());
  return {};
}

void finish_input_recording(const SessionOptions& options, Scene& scene, capture::InputRecorder& recorder,
                            SessionStats& stats) {
  if (std::string failed = scene.engine().take_recording_error(); !failed.empty()) live::log_error(failed);
  const capture::RecorderStats recorded = recorder.stats();
  if (std::string failed = recorder.finish(); !failed.empty()) live::log_error(failed);
  else if (!recorder.failed())  // a failure write() gave was said when the engine took it
    live::log_info("recorded " + std::to_string(recorded.written) + " frames to " + options.record_input +
                   (recorded.dropped ? " (" + std::to_string(recorded.dropped) + " dropped)" : ""));
  stats.recorded_frames = recorded.written;
  stats.recording_dropped = recorded.dropped;
}

}  // namespace

SessionResult run_live(const SessionOptions& options, const FrameCallback& on_frame,
                       const ControlsCallback& on_controls) {
  SceneOrFailure made = make_scene(options, true, [&](Prepared&, Controls& controls) {
    return configure_live_controls(options, controls);
  });
  if (made.failure) return result_of(made.failure);
  Scene& scene = *made.scene;
  Prepared& p = scene.prepared();
  if (on_controls) on_controls(scene.controls());

  render::WindowOptions window_options;
  window_options.width = p.width;
  window_options.height = p.height;
  window_options.fullscreen = options.fullscreen;
  window_options.monitor = options.monitor;
  window_options.title = "Cubism: " + options.style + " on " + options.input;
  OpenedContext opened = open_context(options.window, window_options);
  if (!opened.context) return result_of(opened.failure);
  // Every style slices at any real t, so the window runs at the display's
  // refresh (not the input's rate) unless --fps says otherwise.
  if (opened.window && options.fps <= 0 && opened.window->refresh_rate() > 0) p.fps = opened.window->refresh_rate();
  render::FrameRing ring;  // made by fits_gl_limits, kept by the Gpu
  if (Failure failure = fits_gl_limits(p, scene.engine().cube().capacity(), ring)) return result_of(failure);
  GpuTools tools(options.shader_dir);
  const AttachedGpu gpu(scene, std::make_unique<Gpu>(tools, p.width, p.height, std::move(ring)));
  scene.mixer().warm_up();
  if (!options.atlas_file.empty())
    if (std::string error = tools.patterns.load_user_brush(options.atlas_file); !error.empty())
      return result_of(Failure::bad_input(error));
  ShowOutputs outputs(render::OutputPolicy::live);
  if (Failure failure = open_live_outputs(options, p, opened.window, outputs)) return result_of(failure);
  if (!options.outage_still.empty()) {
    capture::PixelBuffer still;
    if (std::string failed = render::read_image(options.outage_still, p.width, p.height, still); !failed.empty())
      return result_of(Failure::bad_input("--outage-still " + failed));
    scene.mixer().set_still(still);
  }
  std::unique_ptr<capture::InputRecorder> input_recorder;
  if (Failure failure = record_input(options, scene, input_recorder)) return result_of(failure);

  SessionResult result;
  result.stats.renderer = opened.context->describe();
  live::log_info("live: " + options.input + " (" + std::to_string(p.info.width) + "x" + std::to_string(p.info.height) +
                 " at " + std::to_string(p.info.fps) + " fps), style " + options.style +
                 (p.has_b ? ", layer b " + options.style_b : std::string()) + ", output " +
                 std::to_string(static_cast<int>(std::lround(p.fps))) + " fps, look-ahead " +
                 std::to_string(options.lookahead) + " frames, " + result.stats.renderer);

  LiveTime time(options.lookahead, p.past, p.info.fps);  // the past as grown (prepare)
  LiveDesk desk(scene, time, opened.window, outputs.window(), options);
  LiveDriver driver(options, scene, outputs, desk, time, on_frame);
  driver.watch_recorder(input_recorder.get());
  const Clock::time_point start = Clock::now();
  scene.engine().adapt_quality(options.quality == "fixed" ? live::QualityMode::fixed : live::QualityMode::automatic);
  scene.start();
  Failure failure = run_frames(scene, driver, true);
  scene.engine().stop();
  driver.log_engine_decisions(driver.last_t());  // made after the last frame: for frames it never showed
  scene.controls().finish();
  if (Failure finished = outputs.finish()) live::log_error(finished.message);
  if (input_recorder) finish_input_recording(options, scene, *input_recorder, result.stats);
  if (!failure) failure = std::move(driver.failure());
  if (failure) return result_of(failure);

  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  result.stats.frames_out = driver.frames_out();
  result.stats.end_to_end_fps = wall > 0 ? static_cast<double>(driver.frames_out()) / wall : 0.0;
  result.stats.caught_up = time.caught_up();
  result.stats.held = time.held();
  result.stats.missed_deadlines = driver.missed_deadlines();
  result.stats.recording_gaps = driver.recording_gaps();
  const OutputCounts counts = outputs.counts();
  result.stats.output_recorded = counts.recorded;
  result.stats.output_record_dropped = counts.record_dropped;
  result.stats.v4l2_out_written = counts.v4l2_written;
  result.stats.v4l2_out_dropped = counts.v4l2_dropped;
  return finished_run(scene, options, std::move(result.stats));
}

}  // namespace cubism::app
