// `live`: one scene on its threads, shown at the live clock's time (the
// newest analysed frame less the look-ahead), paced at the output rate, in a
// window or headless, with the performer's controls and the live outputs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string_view>
#include <utility>

#include "app/frame_loop.hpp"
#include "app/input_bank.hpp"
#include "app/live_audio.hpp"
#include "app/live_desk.hpp"
#include "app/output_mapping.hpp"
#include "app/session.hpp"
#include "app/session_stats.hpp"
#include "app/show_outputs.hpp"
#include "app/view_outputs.hpp"
#include "app/watchdog.hpp"
#include "capture/input_recorder.hpp"
#include "live/log.hpp"
#include "live/style.hpp"

namespace cubism::app {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

class LiveDriver final : public ShowDriver {
 public:
  LiveDriver(const SessionOptions& options, Scene& scene, ShowOutputs& outputs, LiveDesk& desk, LiveTime& time,
             const FrameCallback& on_frame, LiveAudio* audio)
      : options_(options),
        scene_(scene),
        engine_(scene.engine()),
        controls_(scene.controls()),
        outputs_(outputs),
        desk_(desk),
        time_(time),
        on_frame_(on_frame),
        audio_(audio),
        pacer_(scene.prepared().fps),
        watchdog_(options.heartbeat),
        cycle_every_(options.cycle_styles > 0.0
                         ? std::max<std::int64_t>(1, std::llround(options.cycle_styles * scene.prepared().fps))
                         : 0),
        next_cycle_(cycle_every_),
        cycle_shown_(scene.mixer().shown_style()) {}

  // The output rate paces the loop: headless, and in a window whose swap
  // does not wait for vsync (a virtual display), which would otherwise
  // present as fast as it can and starve the analysis of its core. The
  // sound since the last frame is taken then, before this frame's controls
  // and its beat (time_of reads the tempo that --tempo audio just moved).
  bool before_frame(std::int64_t) override {
    if (!desk_.poll()) return false;
    if (cycle_every_ > 0 && frames_out_ >= next_cycle_) cycle_style();
    elapsed_ = pacer_.wait();
    if (audio_) audio_->take(controls_, steady_now_ns());
    if (Clock::now() >= next_check_) {
      check_in();
      if (mapping_) mapping_->reload_if_changed();
      if (views_) views_->check_in();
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
    if (actions.toggle_freeze) {
      time_.toggle_freeze();
      controls_.freeze_toggled(time_.frozen());  // its outcome, to the peers (--osc-forward)
    }
  }

  void before_slice(const FrameTime& time) override {
    if (const std::int64_t seen = engine_.frames_in(); seen != frames_seen_) {
      frames_seen_ = seen;
      last_input_ = Clock::now();
    }
    Mixer& mixer = scene_.mixer();
    if (views_) views_->ask_layers_of(mixer);  // every frame: the performer's screen closing sets it back
    mixer.input_quiet(Clock::now() - last_input_ > std::chrono::seconds(1) && !engine_.ended(),
                      std::chrono::duration<double>(pacer_.period()).count());
    if (drew_frozen_ && !time_.clock_frozen()) mixer.release_freeze(time.now_ns);  // before this frame replaces the held picture
    drew_frozen_ = time_.clock_frozen();
    const render::AudioLevels audio = audio_ ? audio_->levels(time.now_ns) : render::AudioLevels{};  // none: "none"
    desk_.showing(time.t, time.beats, {frames_out_, output_fps_, options_.lookahead, audio});
  }

  Failure present(std::int64_t, const FrameTime&) override {
    live::ScopedStage timer(engine_.times(), live::Stage::output);
    if (desk_.take_snapshot_request()) outputs_.snapshot_next(frames_out_);
    Failure failure = outputs_.present(mapping_ ? mapping_->apply(scene_.picture()) : scene_.picture());
    if (views_) {
      render::RenderTarget& picture = scene_.picture();
      if (Failure failed = views_->present(picture, ViewOutputs::layer_a_of(scene_.mixer(), picture),
                                           ViewOutputs::layer_b_of(scene_.mixer())))
        live::log_error(failed.message + " (the show goes on)");
    }
    return failure;
  }

  bool presented(std::int64_t, const FrameTime& time) override {
    log_engine_decisions(time.t);
    controls_.presented(time.t, steady_now_ns());
    watchdog_.presented(frames_out_ + 1);
    if (std::string failed = watchdog_.take_error(); !failed.empty()) live::log_error(failed);
    const double frame_seconds = std::chrono::duration<double>(Clock::now() - last_presented_).count();
    last_presented_ = Clock::now();
    if (frame_seconds > 0) output_fps_ = output_fps_ == 0.0 ? 1.0 / frame_seconds : 0.9 * output_fps_ + 0.1 / frame_seconds;
    if (const std::size_t shown = scene_.mixer().shown_style(); shown != cycle_shown_) {
      cycle_shown_ = shown;  // a switch showed from this frame on, whoever asked: its style's turn begins
      next_cycle_ = frames_out_ + cycle_every_;
      cycle_asked_ = false;
    }
    ++frames_out_;
    bool go_on = true;
    if (on_frame_) {
      FrameReport report{frames_out_ - 1, time.t, newest_, mapping_ ? &mapping_->shown(scene_.picture()) : &scene_.picture(),
                         std::nullopt, false,
                         near_stand_in_};
      if (desk_.performer_screen()) {
        const std::array<render::Preview, 4> previews = desk_.previews();
        report.layer_a = previews[1].picture;
        report.layer_b = previews[2].picture;
      }
      if (views_) report.outputs = &views_->shown();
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
    controls_.log_stand_ins(t, 0, engine_);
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
  // --mapping: the last pass before the outputs, read again when its file changes.
  void map_through(OutputMapping& mapping) { mapping_ = &mapping; }
  // --output: the other outputs, each its view, after the show's own.
  void show_views(ViewOutputs& views) {
    if (!views.empty()) views_ = &views;
  }
  std::int64_t frames_out() const { return frames_out_; }
  std::int64_t missed_deadlines() const { return pacer_.missed(); }
  Failure& failure() { return failure_; }

 private:
  // --cycle-styles: the next style, through the door key N goes through (an
  // empty target: the one after the style shown), so it is prepared while
  // the style shown plays on and switches as N's does. Asked for
  // cycle_every_ output frames after the style shown began (the first:
  // after frame 0), whatever the wall clock: the run's output rate turns
  // the seconds into frames. Not ready a period later, it is asked for
  // again (the engine goes on preparing it), not said again.
  void cycle_style() {
    next_cycle_ += cycle_every_;
    controls_.act(controllers::ActionKind::style, -1.0, "");
    if (std::exchange(cycle_asked_, true)) return;
    const auto& catalog = live::style_catalog();
    const std::string_view next = catalog[(engine_.active_style() + 1) % catalog.size()].name;
    char line[128];  // said without allocating: it comes mid-show
    std::snprintf(line, sizeof line, "style cycle: on to %.*s at output frame %lld (every %g s; N: the next now)",
                  static_cast<int>(next.size()), next.data(), static_cast<long long>(frames_out_),
                  options_.cycle_styles);
    live::log_info(line);
  }

  // A few times a second: shaders and files reloaded, what the recorders
  // and the inputs said since.
  void check_in() {
    if (!options_.shader_dir.empty()) scene_.gpu().tools.shaders.reload();
    if (audio_) audio_->check_in();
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
  LiveAudio* audio_;  // --audio-in (null: none)
  FramePacer pacer_;
  Watchdog watchdog_;
  capture::InputRecorder* input_recorder_ = nullptr;  // a supervisor's sign of life (and systemd's, under NOTIFY_SOCKET)
  double elapsed_ = 0.0;
  double last_t_ = 0.0;  // the last sliced t: stamps file events between frames
  bool near_stand_in_ = false;  // t of the frame being made lies on or next to a stand-in
  std::int64_t newest_ = -1, frames_out_ = 0, frames_seen_ = -1, outages_logged_ = 0, recording_gaps_ = 0;
  int quality_level_ = 0;  // the last decision logged
  Clock::time_point next_check_ = Clock::now(), last_input_ = Clock::now(), last_presented_ = Clock::now();
  OutputMapping* mapping_ = nullptr;
  ViewOutputs* views_ = nullptr;
  double output_fps_ = 0.0;
  std::int64_t cycle_every_ = 0, next_cycle_ = 0;  // --cycle-styles in output frames (0: off); the next one due
  std::size_t cycle_shown_ = 0;  // layer a's style shown in the last frame presented
  bool cycle_asked_ = false;     // the next style asked for, not shown yet
  bool drew_frozen_ = false;  // whether the last frame drawn showed a frozen time
  bool quiet_said_ = false;   // this spell without input frames was said
  Failure failure_;
};

// Controls in live: a broken bindings file or a busy port is said once; the show goes on without it.
Failure start_live_devices(const SessionOptions& options, Controls& controls);
Failure configure_live_controls(const SessionOptions& options, Controls& controls) {
  if (Failure failure = start_live_devices(options, controls)) return failure;
  return Failure::of(FailureKind::bad_input, prepare_controls(options, controls));
}

Failure start_live_devices(const SessionOptions& options, Controls& controls) {
  if (!options.record_controls.empty())
    if (std::string error = controls.record(options.record_controls); !error.empty()) return Failure::bad_input(error);
  if (!options.bindings_file.empty())
    if (std::string error = controls.load_bindings(options.bindings_file, true); !error.empty())
      live::log_error(error + " (running without bindings)");
  if (options.osc_port >= 0)
    if (std::string error = controls.start_osc(options.osc_bind, options.osc_port); !error.empty())
      live::log_error(error + " (running without OSC)");
  for (const std::string& target : options.osc_feedback)
    if (std::string error = controls.add_osc_feedback(target); !error.empty()) return Failure::bad_input(error);
  for (const std::string& target : options.osc_forward)
    if (std::string error = controls.add_osc_forward(target); !error.empty()) return Failure::bad_input(error);
  if (!(options.oscquery_port >= -1 && options.oscquery_port <= 65535))
    return Failure::bad_input("--oscquery-port " + std::to_string(options.oscquery_port) + ": must be 0..65535 (or -1: none)");
  if (options.oscquery_port >= 0 && controls.osc())  // it describes the OSC server: none without one
    if (std::string error = controls.start_oscquery(options.oscquery_port); !error.empty())
      live::log_error(error + " (running without OSCQuery)");
  if (options.midi)
    if (std::string error = controls.start_midi(options.midi_api, options.midi_port, options.midi_connect); !error.empty())
      live::log_warning(error + " (running without MIDI)");
  if (options.hid) controls.start_hid();
  if (options.link) {
    const char* offline = std::getenv("CUBISM_LINK_OFFLINE");
    controls.start_link(options.link_discovery && !(offline && *offline && std::string_view(offline) != "0"));
  }
  return {};
}

// Live's GL context: its window (or none, headless) and where the
// performer's panel goes (--control-monitor: a screen of its own, the
// output the picture only; else over the picture). Every style slices at
// any real t, so the window runs at the display's refresh (not the input's
// rate) unless --fps says otherwise: `p.fps` becomes it.
struct LiveWindow {
  OpenedContext opened;
  render::ControlScreen screen;
  Failure failure;  // why there is no context
};
LiveWindow open_live_window(const SessionOptions& options, Prepared& p, std::string title) {
  LiveWindow made;
  render::WindowOptions window_options;
  window_options.width = p.width;
  window_options.height = p.height;
  window_options.fullscreen = options.fullscreen;
  window_options.monitor = options.monitor;
  window_options.title = std::move(title);
  std::string screen_error;
  if (options.window)
    made.screen = render::choose_control_screen(options.control_monitor, options.monitor, screen_error);
  if (!screen_error.empty()) {
    made.failure = Failure::bad_input(screen_error);
    return made;
  }
  window_options.gui = made.screen.kind == render::ControlScreen::Kind::overlay;
  made.opened = open_context(options.window, window_options);
  if (!made.opened.context) {
    made.failure = std::move(made.opened.failure);
    return made;
  }
  if (made.opened.window && options.fps <= 0 && made.opened.window->refresh_rate() > 0)
    p.fps = made.opened.window->refresh_rate();
  return made;
}

// The outputs live asks for: bad input when they cannot be had.
Failure open_live_outputs(const SessionOptions& options, const Prepared& p, render::WindowContext* window,
                          ShowOutputs& outputs) {
  if (window) outputs.show_in(*window);
  if (!options.v4l2_out.empty())
    outputs.loop_back(options.v4l2_out, options.v4l2_device ? options.v4l2_device() : nullptr);
  if (!options.record_output.empty()) outputs.record(options.record_output);
  if (!options.stream_out.empty()) outputs.stream(options.stream_out);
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

// `live` with an input bank (app/input_bank.hpp): every input's scene opened
// and started, one GPU side each, the shown ones presented at the output
// rate. Input 0's scene holds the performer's controls and decides the
// output's size and rate.
SessionResult run_live_bank(const SessionOptions& options, const FrameCallback& on_frame,
                            const ControlsCallback& on_controls) {
  // What a bank does not do yet is refused, not left undone.
  for (auto [given, name] : {std::pair{!options.record_input.empty(), "--record-input"}, {!options.input2.empty(), "--input2"},
                             {options.cycle_styles > 0.0, "--cycle-styles"}})
    if (given) return result_of(Failure::bad_input(std::string(name) + ": not with more than one input (--input given again, --deck)"));
  Deck deck;
  if (std::string error = bank_inputs(options, deck); !error.empty()) return result_of(Failure::bad_input(error));
  SessionOptions base = options;
  std::vector<std::string> bank_sets;
  split_bank_sets(base, bank_sets);
  // A file of the bank plays round (its scene's transport says, default yes): the show goes on whichever is shown.
  SharedInputs shared;  // outlives the scenes: its hubs are theirs
  std::vector<InputBank::Input> inputs;
  BankParamIds ids;
  const ConfigureControls devices = [&](Prepared& p, Controls& controls) -> Failure {
    ids = find_bank_params(p.params);
    if (std::string error = apply_bank_sets(bank_sets, options.quantize, p.params); !error.empty())
      return Failure::bad_input(error);
    controls.quantize_by(ids.quantize);
    return start_live_devices(options, controls);
  };
  if (Failure failure = make_bank_inputs(deck, base, true, options.transport, shared, devices, inputs))
    return result_of(failure);
  // Made before the GPU sides (which are detached before the scenes go).
  InputBank bank(std::move(inputs), deck, ids);
  Scene& master = bank.master();
  Prepared& p = master.prepared();
  if (on_controls) on_controls(master.controls());
  OutputMapping mapping;
  if (Failure failure = mapping.open(options.mapping_file)) return result_of(failure);
  if (Failure failure = ViewOutputs::check(options.outputs, true)) return result_of(failure);

  LiveWindow live_window = open_live_window(options, p, "Cubism: " + std::to_string(bank.size()) + " inputs");
  if (!live_window.opened.context) return result_of(live_window.failure);
  OpenedContext& opened = live_window.opened;
  const render::ControlScreen& screen = live_window.screen;
  GpuTools tools(options.shader_dir);
  std::vector<std::unique_ptr<AttachedGpu>> gpus;
  for (std::size_t i = 0; i < bank.size(); ++i) {
    InputBank::Input& input = bank.input(i);
    Prepared& own = input.scene->prepared();
    own.fps = p.fps;
    render::FrameRing ring;
    if (Failure failure = fits_gl_limits(own, input.scene->engine().cube().capacity(), ring)) return result_of(failure);
    gpus.push_back(std::make_unique<AttachedGpu>(*input.scene, std::make_unique<Gpu>(tools, p.picture_width, p.picture_height, std::move(ring))));
    input.scene->warm_up();
    input.time = std::make_unique<LiveTime>(options.lookahead, options.past, own.info.fps);
  }
  mapping.attach(tools, p.picture_width, p.picture_height);
  ShowOutputs outputs(render::OutputPolicy::live);
  if (Failure failure = open_live_outputs(options, p, opened.window, outputs)) return result_of(failure);
  ViewOutputs views;
  if (Failure failure = views.open(options.outputs, true)) return result_of(failure);
  if (Failure failure = views.begin(tools, opened.window, p.picture_width, p.picture_height, p.fps, render::OutputPolicy::live))
    return result_of(failure);
  if (!options.outage_still.empty()) {  // every input fades to it while its own frames do not come
    capture::PixelBuffer still;
    if (std::string failed = render::read_image(options.outage_still, p.picture_width, p.picture_height, still); !failed.empty())
      return result_of(Failure::bad_input("--outage-still " + failed));
    for (std::size_t i = 0; i < bank.size(); ++i) bank.input(i).scene->mixer().set_still(still);
  }

  SessionResult result;
  result.stats.renderer = opened.context->describe();
  std::string names;
  for (std::size_t i = 0; i < bank.size(); ++i) names += (i ? ", " : "") + std::to_string(i) + " " + bank.input(i).name;
  live::log_info("live: " + std::to_string(bank.size()) + " inputs (" + names + "), output " + std::to_string(p.width) +
                 "x" + std::to_string(p.height) + " at " + std::to_string(static_cast<int>(std::lround(p.fps))) +
                 " fps, look-ahead " + std::to_string(options.lookahead) + " frames, " + result.stats.renderer);

  LiveDesk desk(master, bank.master_time(), opened.window, outputs.window(), options);
  if (Failure failure = desk.open_control_screen(screen)) return result_of(failure);
  desk.edit_mapping(mapping);  // M: the mapping editor
  bank.preview_cued(desk.performer_screen() != nullptr);
  FramePacer pacer(p.fps);
  Watchdog watchdog(options.heartbeat);
  // The sound is the performer's: input 0's controls hear it, and its tempo follows it.
  const std::unique_ptr<LiveAudio> audio = LiveAudio::start(options);
  for (std::size_t i = 0; i < bank.size(); ++i)
    bank.input(i).scene->engine().adapt_quality(options.quality == "fixed" ? live::QualityMode::fixed
                                                                            : live::QualityMode::automatic);
  const Clock::time_point start = Clock::now();
  bank.start();
  std::int64_t frames_out = 0;
  double output_fps = 0.0;
  FrameFailures failures;
  Clock::time_point next_check = Clock::now(), last_presented = Clock::now();
  for (std::int64_t k = 0; options.frames < 0 || frames_out < options.frames; ++k) {
    try {
      if (!desk.poll()) break;
      // The performer's screen closed (or its monitor went): no previews to draw for any longer.
      if (bank.previewing() && !desk.performer_screen()) bank.preview_cued(false);
      const double elapsed = pacer.wait();
      if (audio) audio->take(master.controls(), steady_now_ns());  // before the frame's controls and its beat
      if (Clock::now() >= next_check) {  // a few times a second: shaders, watched files, what the audio input said
        if (!options.shader_dir.empty()) tools.shaders.reload();
        if (audio) audio->check_in();
        master.controls().poll_files(bank.log_t());
        next_check = Clock::now() + std::chrono::milliseconds(250);
        mapping.reload_if_changed();
        views.check_in();
      }
      const bool has_time = bank.advance(elapsed);
      desk.update_messages(!has_time);
      if (!has_time) {
        outputs.hold(bank.picture());
        continue;
      }
      const std::int64_t now_ns = steady_now_ns();
      const double beats = master.controls().router().tempo().beats_at(now_ns);
      bank.take_controls(now_ns, beats);
      const render::AudioLevels levels = audio ? audio->levels(now_ns) : render::AudioLevels{};  // none: "none"
      desk.showing(bank.log_t(), beats, {frames_out, output_fps, options.lookahead, levels});
      views.ask_layers_of(bank.input(bank.shown()).scene->mixer());
      const bool drawn = bank.draw(now_ns, beats);
      desk.show_picture(&bank.picture());  // the performer's previews: at the next poll
      desk.show_cued(bank.cued_picture());
      desk.show_layers(bank.input(bank.shown()).scene.get(), bank.b_picture());
      if (!drawn) {
        outputs.hold(bank.picture());
        continue;
      }
      if (desk.take_snapshot_request()) outputs.snapshot_next(frames_out);
      if (Failure failed = outputs.present(mapping.apply(bank.picture()))) live::log_error(failed.message + " (the show goes on)");
      if (!views.empty()) {  // the layers: the shown input's (layer b's own input, where it has one)
        Scene& layers = *bank.input(bank.shown()).scene;
        const render::RenderTarget* b = bank.b_picture() ? bank.b_picture() : ViewOutputs::layer_b_of(layers.mixer());
        if (Failure failed = views.present(bank.picture(), ViewOutputs::layer_a_of(layers.mixer(), layers.picture()), b))
          live::log_error(failed.message + " (the show goes on)");
      }
      master.controls().presented(bank.log_t(), now_ns);
      watchdog.presented(frames_out + 1);
      if (std::string failed = watchdog.take_error(); !failed.empty()) live::log_error(failed);
      const double frame_seconds = std::chrono::duration<double>(Clock::now() - last_presented).count();
      last_presented = Clock::now();
      if (frame_seconds > 0) output_fps = output_fps == 0.0 ? 1.0 / frame_seconds : 0.9 * output_fps + 0.1 / frame_seconds;
      ++frames_out;
      if (on_frame) {
        InputBank::Input& shown = bank.input(bank.shown());
        FrameReport report{frames_out - 1, shown.t.value_or(0.0), shown.newest, &mapping.shown(bank.picture()), std::nullopt, false,
                           near_stand_in(shown.scene->engine().cube(), shown.t.value_or(0.0))};
        report.input = static_cast<int>(bank.shown());
        report.input_fade = bank.fade();
        report.cued = bank.cued_picture();
        if (!views.empty()) report.outputs = &views.shown();
        if (desk.performer_screen()) {
          const std::array<render::Preview, 4> previews = desk.previews();
          report.layer_a = previews[1].picture;
          report.layer_b = previews[2].picture;
        }
        on_frame(report);
        if (report.freeze) bank.master_time().freeze(*report.freeze);
        if (report.quit) break;
      }
    } catch (const std::exception& e) {  // the last good picture holds (as run_frames says it)
      failures.say(e);
    }
  }
  for (std::size_t i = 0; i < bank.size(); ++i) bank.input(i).scene->engine().stop();
  if (audio) result.stats.audio = audio->finish();
  master.controls().finish();
  if (Failure finished = outputs.finish()) live::log_error(finished.message);
  if (Failure finished = views.finish()) live::log_error(finished.message);

  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  SessionStats& stats = result.stats;
  stats.frames_out = frames_out;
  stats.end_to_end_fps = wall > 0 ? static_cast<double>(frames_out) / wall : 0.0;
  stats.caught_up = bank.master_time().caught_up();
  stats.held = bank.master_time().held();
  stats.missed_deadlines = pacer.missed();
  stats.input_switches = bank.switches();
  stats.input_switch_held = bank.held_frames();
  collect_output_stats(outputs, stats);
  collect_scene_stats(master, options, stats);
  for (std::size_t i = 1; i < bank.size(); ++i) {  // frames in and dropped: every input's
    const live::Engine& engine = bank.input(i).scene->engine();
    stats.frames_in += engine.frames_in();
    stats.dropped += engine.dropped();
    stats.stood_in += engine.frames_stood_in();
  }
  if (!options.stats_file.empty())
    if (std::string error = write_stats(stats, options.stats_file); !error.empty()) return {1, error, stats};
  return {0, {}, stats};
}

}  // namespace

SessionResult run_live(const SessionOptions& options, const FrameCallback& on_frame,
                       const ControlsCallback& on_controls) {
  if (Failure failure = check_audio_options(options)) return result_of(failure);
  if (!options.more_inputs.empty() || !options.deck_file.empty()) return run_live_bank(options, on_frame, on_controls);
  // mix.quantize (the input bank's, app/input_bank.hpp) holds style switches and preset recalls to the beat.
  SessionOptions own = options;
  std::vector<std::string> bank_sets;
  split_bank_sets(own, bank_sets);
  SceneOrFailure made = make_scene(own, true, [&](Prepared& p, Controls& controls) -> Failure {
    if (std::string error = apply_bank_sets(bank_sets, options.quantize, p.params); !error.empty())
      return Failure::bad_input(error);
    controls.quantize_by(find_bank_params(p.params).quantize);
    return configure_live_controls(options, controls);
  });
  if (made.failure) return result_of(made.failure);
  Scene& scene = *made.scene;
  Prepared& p = scene.prepared();
  if (on_controls) on_controls(scene.controls());
  OutputMapping mapping;
  if (Failure failure = mapping.open(options.mapping_file)) return result_of(failure);
  if (Failure failure = ViewOutputs::check(options.outputs, true)) return result_of(failure);

  LiveWindow live_window = open_live_window(options, p, "Cubism: " + options.style + " on " + options.input);
  if (!live_window.opened.context) return result_of(live_window.failure);
  OpenedContext& opened = live_window.opened;
  const render::ControlScreen& screen = live_window.screen;
  render::FrameRing ring;  // made by fits_gl_limits, kept by the Gpu
  if (Failure failure = fits_gl_limits(p, scene.engine().cube().capacity(), ring)) return result_of(failure);
  GpuTools tools(options.shader_dir);
  const AttachedGpu gpu(scene, std::make_unique<Gpu>(tools, p.picture_width, p.picture_height, std::move(ring)));
  scene.warm_up();  // every program drawn once: a style switch's first frame compiles nothing
  mapping.attach(tools, p.picture_width, p.picture_height);
  if (!options.atlas_file.empty())
    if (std::string error = tools.patterns.load_user_brush(options.atlas_file); !error.empty())
      return result_of(Failure::bad_input(error));
  ShowOutputs outputs(render::OutputPolicy::live);
  if (Failure failure = open_live_outputs(options, p, opened.window, outputs)) return result_of(failure);
  ViewOutputs views;
  if (Failure failure = views.open(options.outputs, true)) return result_of(failure);
  if (Failure failure = views.begin(tools, opened.window, p.picture_width, p.picture_height, p.fps, render::OutputPolicy::live))
    return result_of(failure);
  if (!options.outage_still.empty()) {
    capture::PixelBuffer still;
    if (std::string failed = render::read_image(options.outage_still, p.picture_width, p.picture_height, still); !failed.empty())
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
  if (Failure failure = desk.open_control_screen(screen)) return result_of(failure);
  desk.edit_mapping(mapping);  // M: the mapping editor
  const std::unique_ptr<LiveAudio> audio = LiveAudio::start(options);
  LiveDriver driver(options, scene, outputs, desk, time, on_frame, audio.get());
  driver.watch_recorder(input_recorder.get());
  driver.map_through(mapping);
  driver.show_views(views);
  const Clock::time_point start = Clock::now();
  scene.engine().adapt_quality(options.quality == "fixed" ? live::QualityMode::fixed : live::QualityMode::automatic);
  scene.start();
  Failure failure = run_frames(scene, driver, true);
  scene.engine().stop();
  if (audio) result.stats.audio = audio->finish();
  driver.log_engine_decisions(driver.last_t());  // made after the last frame: for frames it never showed
  scene.controls().finish();
  if (Failure finished = outputs.finish()) live::log_error(finished.message);
  if (Failure finished = views.finish()) live::log_error(finished.message);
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
  collect_output_stats(outputs, result.stats);
  return finished_run(scene, options, std::move(result.stats));
}

}  // namespace cubism::app
