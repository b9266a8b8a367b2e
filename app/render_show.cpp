// `render`: one scene stepped frame by frame on the render clock, to a file.
// Output frame k shows t = k * f_in / F (or the t a replayed live session
// presented); before slicing t the engine has ingested exactly the frames up
// to min(floor(t) + L, last). The next frame's ingest runs on a thread of its
// own while this frame is drawn and written.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "app/background_task.hpp"
#include "app/controls.hpp"
#include "app/frame_loop.hpp"
#include "app/input_bank.hpp"
#include "app/output_mapping.hpp"
#include "app/view_outputs.hpp"
#include "app/progress_bar.hpp"
#include "app/session.hpp"
#include "app/session_stats.hpp"
#include "app/show_outputs.hpp"
#include "controllers/bindings.hpp"
#include "audio/audio_analysis.hpp"
#include "audio/audio_file.hpp"
#include "live/clock.hpp"
#include "live/log.hpp"

namespace cubism::app {

namespace {

using Clock = std::chrono::steady_clock;

// The longest sound `render --audio` reads: it is decoded whole into memory
// up front (mono float: an hour at 48 kHz is 660 MiB).
constexpr double kMostAudioSeconds = 3600.0;

// `render --audio FILE`: the sound read whole at its own rate (a recording
// of live's --record-audio gives back the very samples live analysed), then
// analysed 512 samples at a time at the render clock. Before the frame that
// shows t (seconds = t / the input's fps, the clock the render's LFOs and
// fades run on), every block whose end falls at or before that time is
// analysed and heard by the controls, in order; past the sound's end the
// blocks are silence. Nothing is allocated after load().
class RenderAudio {
 public:
  // "" or one line naming the file and what is wrong with it.
  std::string load(const std::string& path) {
    std::string error;
    clip_ = audio::read_audio_file(path, error, 0, kMostAudioSeconds);
    if (!error.empty()) return "--audio " + error;
    audio::AnalysisOptions options;
    options.sample_rate = clip_.sample_rate;
    analysis_ = std::make_unique<audio::AudioAnalysis>(options);
    path_ = path;
    return "";
  }
  bool loaded() const { return analysis_ != nullptr; }

  // Hears every block ending at or before `seconds`.
  void hear_until(double seconds, Controls& controls) {
    if (!analysis_) return;
    const auto through = static_cast<std::int64_t>(std::floor(seconds * clip_.sample_rate + 1e-6));
    constexpr std::int64_t hop = audio::AudioAnalysis::kHop;
    const auto size = static_cast<std::int64_t>(clip_.samples.size());
    while ((next_block_ + 1) * hop <= through) {
      const std::int64_t start = next_block_ * hop;
      const std::int64_t have = std::clamp<std::int64_t>(size - start, 0, hop);
      std::fill(std::copy_n(clip_.samples.begin() + std::min(start, size), have, block_.begin()), block_.end(), 0.0f);
      const audio::AudioFeatures& heard = analysis_->process(block_.data());
      controls.hear(heard);
      ++next_block_;
    }
  }

  // The stats' `audio` object.
  void fill(SessionStats& stats) const {
    if (!analysis_) return;
    const audio::AudioFeatures& last = analysis_->latest();
    SessionStats::Audio& heard = stats.audio.emplace();
    heard.onsets = last.onsets;
    heard.beats = last.beats;
    heard.bpm = last.bpm;
    heard.confidence = last.confidence;
    heard.blocks = static_cast<std::uint64_t>(next_block_);
    heard.device = path_;
  }

 private:
  audio::AudioClip clip_;
  std::string path_;
  std::unique_ptr<audio::AudioAnalysis> analysis_;
  std::array<float, audio::AudioAnalysis::kHop> block_{};
  std::int64_t next_block_ = 0;  // the next block to analyse
};

// render --stream-out: frame k goes out no sooner than k / fps after
// `start` (once the stream is open), so a receiver sees the render at its
// rate; a render late behind it goes on at once (no burst held back).
void pace_stream(Clock::time_point start, std::int64_t k, double fps) {
  std::this_thread::sleep_until(
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(static_cast<double>(k) / fps)));
}

class RenderDriver final : public ShowDriver {
 public:
  RenderDriver(const SessionOptions& options, Scene& scene, ShowOutputs& outputs, const FrameCallback& on_frame,
               RenderAudio& audio, OutputMapping& mapping)
      : mapping_(mapping),
        options_(options),
        scene_(scene),
        engine_(scene.engine()),
        controls_(scene.controls()),
        outputs_(outputs),
        on_frame_(on_frame),
        audio_(audio),
        clock_(scene.prepared().info.fps, scene.prepared().fps, options.lookahead),
        progress_(options.progress, expected_frames(options, scene.prepared())) {}

  // --stream-out: frame k goes out no sooner than k / fps after the first, so a
  // receiver sees the render at its rate (a file alone: as fast as it renders).
  bool before_frame(std::int64_t k) override {
    if (!options_.stream_out.empty()) pace_stream(start_, k, scene_.prepared().fps);
    return true;
  }

  FrameTime time_of(std::int64_t k) override {
    const std::optional<double> wanted = time_wanted(k);
    if (!wanted) return {};
    double t = *wanted;
    if (std::exchange(ingest_started_, false)) next_ingest_.wait();
    else engine_.step_until(clock_.ingest_target(t, engine_.last_frame()));
    if (engine_.ended()) {
      const std::int64_t last = engine_.last_frame();
      if (last < 0) {
        failure_ = Failure::failed(engine_.error().empty() ? options_.input + ": no frames" : engine_.error());
        return {};
      }
      if (t > static_cast<double>(last)) {
        if (previous_t_ >= static_cast<double>(last)) return {};
        t = static_cast<double>(last);  // the last output frame shows the last input frame
      }
    }
    // The render clock stands in for the steady clock (t in the input's
    // frames, at its rate), so fades and LFOs take their seconds and move
    // the same way on every render.
    const double seconds = t / scene_.prepared().info.fps;
    audio_.hear_until(seconds, controls_);  // before this frame's controls are applied
    const auto now_ns = static_cast<std::int64_t>(seconds * 1e9);
    return {FrameTime::Kind::show, t, now_ns, controls_.router().tempo().beats_at(now_ns)};
  }

  // The ingest for frame k + 1 runs while frame k is drawn and written. It
  // sees the parameters published for frame k, exactly as a sequential run
  // (which ingests k + 1's frames before k + 1's controls are applied).
  void sliced(std::int64_t k, const FrameTime& time) override {
    newest_sliced_ = engine_.cube().newest();
    sliced_near_stand_in_ = near_stand_in(engine_.cube(), time.t);  // before the next ingest moves the cube on
    // With the analysis drawn over the picture, the next ingest waits for
    // the draw: a step of several frames into a small cube may rewrite the
    // slot the overlay reads.
    if (!options_.show.empty()) return;
    start_next_ingest(k, time);
  }

  Failure present(std::int64_t k, const FrameTime& time) override {
    if (!options_.show.empty()) start_next_ingest(k, time);
    live::ScopedStage timer(engine_.times(), live::Stage::output);
    presented_ = &mapping_.apply(scene_.picture());
    if (Failure failed = outputs_.present(*presented_)) return failed;
    if (!views_) return {};
    render::RenderTarget& picture = scene_.picture();
    return views_->present(picture, ViewOutputs::layer_a_of(scene_.mixer(), picture), ViewOutputs::layer_b_of(scene_.mixer()));
  }

  bool presented(std::int64_t k, const FrameTime& time) override {
    ++frames_out_;
    previous_t_ = time.t;
    if (on_frame_) {
      FrameReport report{k, time.t, newest_sliced_, presented_, std::nullopt, false,
                         sliced_near_stand_in_};
      if (views_) report.outputs = &views_->shown();
      on_frame_(report);
      if (report.quit) return false;
    }
    progress_.update(frames_out_, std::chrono::duration<double>(Clock::now() - start_).count());
    return !(engine_.ended() && time.t >= static_cast<double>(engine_.last_frame()));
  }

  // After the last frame: no ingest runs past here.
  void finish() {
    try {
      next_ingest_.wait();
    } catch (const std::exception& e) {
      if (!failure_) failure_ = Failure::failed(std::string("ingest: ") + e.what());
    }
    progress_.finish();
  }

  std::int64_t frames_out() const { return frames_out_; }
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  Failure& failure() { return failure_; }

  // --output: the other outputs, each its view (for a view of a or b, the mixer draws the layers apart).
  void show_views(ViewOutputs& views) {
    if (views.empty()) return;
    views_ = &views;
    views.ask_layers_of(scene_.mixer());
  }

 private:
  OutputMapping& mapping_;  // --mapping: the last pass
  ViewOutputs* views_ = nullptr;
  render::RenderTarget* presented_ = nullptr;  // what the outputs got this frame (the mapped picture)
  static std::int64_t expected_frames(const SessionOptions& options, const Prepared& p) {
    if (options.frames >= 0 || p.info.frame_count <= 0) return options.frames;
    return static_cast<std::int64_t>(std::floor((p.info.frame_count - 1) * p.fps / p.info.fps + 1e-9)) + 1;
  }

  void start_next_ingest(std::int64_t k, const FrameTime& time) {
    const std::optional<double> next = time_wanted(k + 1);
    if (!next || (engine_.ended() && time.t >= static_cast<double>(engine_.last_frame()))) return;
    const std::int64_t target = clock_.ingest_target(*next, engine_.last_frame());
    next_ingest_.start([engine = &engine_, target] { engine->step_until(target); });
    ingest_started_ = true;
  }

  // A recorded live session is shown at the times it presented; otherwise t = k * f_in / F.
  std::optional<double> time_wanted(std::int64_t k) const {
    if (options_.frames >= 0 && k >= options_.frames) return std::nullopt;
    if (controls_.replays_frame_times()) return controls_.replay_frame_time(k);
    return clock_.time_of(k);
  }

  const SessionOptions& options_;
  Scene& scene_;
  live::Engine& engine_;
  Controls& controls_;
  ShowOutputs& outputs_;
  const FrameCallback& on_frame_;
  RenderAudio& audio_;
  const live::RenderClock clock_;
  ProgressBar progress_;
  BackgroundTask next_ingest_;
  bool ingest_started_ = false;
  double previous_t_ = -1.0;
  std::int64_t newest_sliced_ = -1, frames_out_ = 0;
  bool sliced_near_stand_in_ = false;  // t of the frame sliced last lay on or next to a stand-in
  Clock::time_point start_ = Clock::now();
  Failure failure_;
};

// Given both --controls and --audio, the log wins for what it holds: an
// audio binding whose parameter the log's param lines already drive from
// that source ("cause": "audio.low"), or a trigger bound to an action where
// the log holds action lines that source caused, is left out (said at -v);
// the log's lines apply as recorded. The other audio bindings follow --audio.
void let_the_log_win(const SessionOptions& options, Controls& controls) {
  const controllers::ControlReplay* replay = controls.replayed();
  if (!replay || options.audio_file.empty()) return;
  controllers::Bindings kept;
  std::string left_out;
  for (const controllers::Binding& binding : controls.router().bindings().list) {
    bool held = false;
    if (binding.audio && !binding.param.empty()) {
      const std::optional<live::ParamId> id = controls.params().find(binding.param);
      held = id && replay->holds_audio(*binding.audio, *id);
    } else if (binding.audio && binding.action != controllers::ActionKind::none) {
      held = replay->holds_audio_actions(*binding.audio);
    }
    if (!held) {
      kept.list.push_back(binding);
      continue;
    }
    left_out += (left_out.empty() ? "" : ", ") + std::string("audio.") + std::string(controllers::to_string(*binding.audio)) +
                " -> " + (binding.param.empty() ? std::string(controllers::to_string(binding.action)) : binding.param) +
                " (line " + std::to_string(binding.line) + ")";
  }
  if (left_out.empty()) return;
  controls.set_bindings(kept);
  live::log_info(options.controls_file + " holds what these audio bindings of " + options.bindings_file +
                 " would drive, so the log's lines apply instead: " + left_out);
}

// A render's controls, as the run's and a bank's input 0's: the bindings
// (not watched) and the control log replayed, the log winning over the
// audio bindings for what it holds.
Failure replay_controls(const SessionOptions& options, Controls& controls) {
  if (!options.bindings_file.empty())
    if (std::string error = controls.load_bindings(options.bindings_file, false); !error.empty())
      return Failure::bad_input(error);
  if (!options.controls_file.empty())
    if (std::string error = controls.replay(options.controls_file); !error.empty()) return Failure::bad_input(error);
  let_the_log_win(options, controls);
  return {};
}

// A replayed live run: its quality decisions made again at the same frames
// (unless --quality fixed), and the frames its input recording lacks stood
// in for by the frame before, so frame k of the render is frame k of the show.
void follow_live_run(const SessionOptions& options, Scene& scene) {
  const controllers::ControlReplay* replay = scene.controls().replayed();
  if (!replay) return;
  live::Engine& engine = scene.engine();
  const auto& decisions = replay->quality_decisions();
  if (!decisions.empty() && options.quality == "fixed") {
    live::log_warning(options.controls_file + ": its " + std::to_string(decisions.size()) +
                      " quality decisions are not followed (--quality fixed): the render differs from the show "
                      "from frame " + std::to_string(decisions.front().frame) + " on");
  } else if (!decisions.empty()) {
    std::vector<live::QualityDecision> followed;
    followed.reserve(decisions.size());
    for (const auto& d : decisions) followed.push_back({d.frame, d.level});
    engine.follow_quality(std::move(followed));
  }
  engine.follow_stand_ins(replay->stand_ins_of(0));  // from the clip: the frames live stood in for, again
  const auto& gaps = replay->recording_gaps();
  if (gaps.empty()) return;
  const bool first_lost = std::find(gaps.begin(), gaps.end(), 0) != gaps.end();
  live::log_warning(options.controls_file + ": " + std::to_string(gaps.size()) +
                    " frames of the show are missing from its input recording (the first: frame " +
                    std::to_string(gaps.front()) + ")" +
                    (first_lost ? "; frame 0 cannot be stood in for: from there the render shows frame k + 1 at k"
                                : "; each is shown as the frame before it, the frames after keep their place"));
  engine.fill_recording_gaps(gaps);
}

// `render` with an input bank (`--input` given again, `--deck`): every
// input's scene stepped frame for frame on its own render clock, as one
// scene is (input 0's t the replayed log's where it has frame lines), and
// the switches the control log holds taken at the frames it logged them,
// cut or crossfaded as they were (the fade's time is input 0's render
// clock). Input 0's scene replays the log and decides the output's size and
// rate. The ingest runs in the frame, not beside it.
SessionResult run_render_bank(const SessionOptions& options, const FrameCallback& on_frame,
                              const ControlsCallback& on_controls) {
  if (!options.input2.empty())
    return result_of(Failure::bad_input("--input2: not with more than one input (--input given again, --deck)"));
  RenderAudio audio;
  if (!options.audio_file.empty())
    if (std::string error = audio.load(options.audio_file); !error.empty()) return result_of(Failure::bad_input(error));
  Deck deck;
  if (std::string error = bank_inputs(options, deck); !error.empty()) return result_of(Failure::bad_input(error));
  SessionOptions base = options;
  std::vector<std::string> bank_sets;
  split_bank_sets(base, bank_sets);
  SharedInputs shared;  // outlives the scenes
  std::vector<InputBank::Input> inputs;
  BankParamIds ids;
  const ConfigureControls replayed = [&](Prepared& p, Controls& controls) -> Failure {
    ids = find_bank_params(p.params);
    if (std::string error = apply_bank_sets(bank_sets, options.quantize, p.params); !error.empty())
      return Failure::bad_input(error);
    if (Failure failure = replay_controls(options, controls)) return failure;
    // Input 0's transport lines (a live run played it through its transport): so does the render.
    if (const controllers::ControlReplay* replay = controls.replayed();
        replay && !p.transport && !replay->transport_decisions_of(0).empty()) {
      std::string error;
      capture::SourceOptions whole;  // decoded whole, unpaced, not looping (prepare opened it to loop)
      whole.paced = false;
      whole.loop = false;
      std::unique_ptr<capture::FrameSource> clip = capture::make_source(deck.scenes[0].config.input, whole, error);
      if (!clip) return Failure::bad_input(error);
      if (error = clip->open(); !error.empty()) return Failure::bad_input(error);
      if (error = use_transport(p, std::move(clip), false); !error.empty()) return Failure::bad_input(error);
    }
    if (std::string error = prepare_controls(options, controls); !error.empty()) return Failure::bad_input(error);
    return {};
  };
  // The bank's files loop as live plays them, through their transports as live played them.
  if (Failure failure = make_bank_inputs(deck, base, false, options.transport, shared, replayed, inputs))
    return result_of(failure);
  InputBank bank(std::move(inputs), deck, ids);  // made before the GPU sides (detached before the scenes go)
  Scene& master = bank.master();
  const Prepared& p = master.prepared();
  Controls& controls = master.controls();
  // A bank's files loop (as live plays them) unless their deck scene says not: such a render has no end of its own.
  if (options.frames < 0 && !controls.replays_frame_times() &&
      ((deck.scenes[0].transport.loop && p.info.frame_count > 0) || p.transport))
    return result_of(Failure::bad_input("input 0 (" + deck.scenes[0].config.name + ") " +
                                        (p.transport ? "plays through its clip transport, without end" : "loops, as a bank's files do") +
                                        ": give --frames, or a --controls log of a live run (its frame lines say how long)"));
  if (on_controls) on_controls(controls);
  OutputMapping mapping;
  if (Failure failure = mapping.open(options.mapping_file)) return result_of(failure);

  OpenedContext opened = open_context(false, {});
  if (!opened.context) return result_of(opened.failure);
  GpuTools tools(options.shader_dir);
  tools.renderer.set_alpha(options.alpha);  // --alpha: transparent where nothing is drawn, carried to the file
  tools.compositor.set_alpha(options.alpha);
  mapping.attach(tools, p.picture_width, p.picture_height, false);  // read once: no watcher
  std::vector<std::unique_ptr<AttachedGpu>> gpus;
  std::vector<live::RenderClock> clocks;
  for (std::size_t i = 0; i < bank.size(); ++i) {
    InputBank::Input& input = bank.input(i);
    Prepared& own = input.scene->prepared();
    own.fps = p.fps;
    render::FrameRing ring;
    if (Failure failure = fits_gl_limits(own, input.scene->engine().cube().capacity(), ring)) return result_of(failure);
    gpus.push_back(std::make_unique<AttachedGpu>(*input.scene, std::make_unique<Gpu>(tools, p.picture_width, p.picture_height, std::move(ring))));
    clocks.emplace_back(own.info.fps, p.fps, options.lookahead);
    // Takes the replayed freezes (take_controls hands them every input's time): a frozen input's t holds.
    input.time = std::make_unique<LiveTime>(options.lookahead, options.past, own.info.fps);
  }
  if (!options.atlas_file.empty())
    if (std::string error = tools.patterns.load_user_brush(options.atlas_file); !error.empty())
      return result_of(Failure::bad_input(error));
  ShowOutputs outputs(render::OutputPolicy::render);
  if (Failure failure = outputs.write_file(options.out, options.alpha)) return result_of(failure);
  if (!options.stream_out.empty()) outputs.stream(options.stream_out, options.stream_wait);
  if (Failure failure = outputs.begin(p.width, p.height, p.fps)) return result_of(failure);
  follow_live_run(options, master);
  if (const controllers::ControlReplay* replay = controls.replayed())
    for (std::size_t i = 1; i < bank.size(); ++i)  // the frames live stood in for, every input's
      bank.input(i).scene->engine().follow_stand_ins(replay->stand_ins_of(static_cast<std::int64_t>(i)));

  SessionResult result;
  result.stats.renderer = opened.context->describe();
  std::vector<std::optional<double>> times(bank.size());
  const Clock::time_point start = Clock::now();
  Failure failure;
  std::int64_t frames_out = 0;
  for (std::int64_t k = 0; options.frames < 0 || k < options.frames; ++k) {
    if (!options.stream_out.empty()) pace_stream(start, k, p.fps);
    // Input 0's t: the replayed session's, else its render clock's; the others' their own clocks'.
    const std::optional<double> wanted0 =
        controls.replays_frame_times() ? controls.replay_frame_time(k) : std::optional<double>(clocks[0].time_of(k));
    if (!wanted0) break;
    bool master_done = false;
    for (std::size_t i = 0; i < bank.size(); ++i) {
      live::Engine& engine = bank.input(i).scene->engine();
      // A freeze holds an input's t (input 0's, where the log has frame lines, is the log's); released, its clock's again.
      const bool held = bank.input(i).time->frozen() && times[i] && !(i == 0 && controls.replays_frame_times());
      double t = held ? *times[i] : i == 0 ? *wanted0 : clocks[i].time_of(k);
      engine.step_until(clocks[i].ingest_target(t, engine.last_frame()));
      times[i] = t;
      if (!engine.ended()) continue;
      const std::int64_t last = engine.last_frame();
      if (last < 0) {
        failure = Failure::failed("input " + std::to_string(i) + " (" + bank.input(i).name + "): " +
                                  (engine.error().empty() ? "no frames" : engine.error()));
        break;
      }
      if (t >= static_cast<double>(last)) {
        times[i] = static_cast<double>(last);  // its last frame holds
        if (i == 0) master_done = true;
      }
    }
    if (failure || !bank.advance_rendered(times)) break;
    const double seconds = *times[0] / bank.input(0).scene->prepared().info.fps;
    audio.hear_until(seconds, controls);  // input 0's render clock, before the frame's controls
    const auto now_ns = static_cast<std::int64_t>(seconds * 1e9);
    const double beats = controls.router().tempo().beats_at(now_ns);
    try {
      bank.take_logged_controls(now_ns, beats);
      if (!bank.draw(now_ns, beats)) break;
    } catch (const std::exception& e) {
      failure = Failure::failed("frame " + std::to_string(k) + ": " + e.what());
      break;
    }
    if (Failure presented = outputs.present(mapping.apply(bank.picture()))) {
      failure = std::move(presented);
      break;
    }
    ++frames_out;
    if (on_frame) {
      InputBank::Input& shown = bank.input(bank.shown());
      FrameReport report{k, shown.t.value_or(0.0), shown.newest,
                         &mapping.shown(bank.picture()), std::nullopt, false,
                         near_stand_in(shown.scene->engine().cube(), shown.t.value_or(0.0))};
      report.input = static_cast<int>(bank.shown());
      report.input_fade = bank.fade();
      on_frame(report);
      if (report.quit) break;
    }
    if (master_done) break;  // input 0 played to its end
  }
  if (failure) {
    outputs.abort();
    return result_of(failure);
  }
  if (Failure finished = outputs.finish()) return result_of(finished);
  collect_output_stats(outputs, result.stats);
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  result.stats.frames_out = frames_out;
  result.stats.end_to_end_fps = wall > 0 ? static_cast<double>(frames_out) / wall : 0.0;
  result.stats.input_switches = bank.switches();
  collect_scene_stats(master, options, result.stats);
  audio.fill(result.stats);
  for (std::size_t i = 1; i < bank.size(); ++i) {  // frames in and dropped: every input's
    const live::Engine& engine = bank.input(i).scene->engine();
    result.stats.frames_in += engine.frames_in();
    result.stats.dropped += engine.dropped();
  }
  if (!options.stats_file.empty())
    if (std::string error = write_stats(result.stats, options.stats_file); !error.empty())
      return {1, error, result.stats};
  return {0, {}, result.stats};
}

}  // namespace

SessionResult run_render(const SessionOptions& options, const FrameCallback& on_frame,
                         const ControlsCallback& on_controls) {
  if (!options.more_inputs.empty() || !options.deck_file.empty()) {
    if (!options.outputs.empty()) return result_of(Failure::bad_input("--output: not with more than one input in render (live takes it)"));
    return run_render_bank(options, on_frame, on_controls);
  }
  if (Failure failure = ViewOutputs::check(options.outputs, false)) return result_of(failure);
  RenderAudio audio;
  if (!options.audio_file.empty())
    if (std::string error = audio.load(options.audio_file); !error.empty()) return result_of(Failure::bad_input(error));
  SceneOrFailure made = make_scene(options, false, [&](Prepared& p, Controls& controls) -> Failure {
    if (Failure failure = replay_controls(options, controls)) return failure;
    // The live run played its input through the clip transport: so does the
    // render, by the log's decisions. A recording of that run's input holds
    // the frames in the order played already: it is shown as it is.
    if (const controllers::ControlReplay* replay = controls.replayed();
        replay && !replay->transport_decisions().empty() && !p.transport &&
        p.info.times != capture::FrameTimes::recorded) {
      if (replay->frame_times().empty() && options.frames < 0)
        return Failure::bad_input(options.controls_file + ": its transport lines play the clip without end and it "
                                  "has no frame lines: give --frames");
      if (std::string error = use_transport(p, std::move(p.source), false); !error.empty())
        return Failure::bad_input(error);
    }
    if (std::string error = prepare_controls(options, controls); !error.empty()) return Failure::bad_input(error);
    return {};
  });
  if (made.failure) return result_of(made.failure);
  Scene& scene = *made.scene;
  const Prepared& p = scene.prepared();
  if (on_controls) on_controls(scene.controls());
  OutputMapping mapping;
  if (Failure failure = mapping.open(options.mapping_file)) return result_of(failure);

  OpenedContext opened = open_context(false, {});
  if (!opened.context) return result_of(opened.failure);
  render::FrameRing ring;  // made by fits_gl_limits, kept by the Gpu
  if (Failure failure = fits_gl_limits(p, scene.engine().cube().capacity(), ring)) return result_of(failure);
  ShowOutputs outputs(render::OutputPolicy::render);
  if (Failure failure = outputs.write_file(options.out, options.alpha)) return result_of(failure);
  if (!options.stream_out.empty()) outputs.stream(options.stream_out, options.stream_wait);
  if (Failure failure = outputs.begin(p.width, p.height, p.fps)) return result_of(failure);
  GpuTools tools(options.shader_dir);
  tools.renderer.set_alpha(options.alpha);  // --alpha: transparent where nothing is drawn, carried to the file
  tools.compositor.set_alpha(options.alpha);
  const AttachedGpu gpu(scene, std::make_unique<Gpu>(tools, p.picture_width, p.picture_height, std::move(ring)));
  if (!options.atlas_file.empty())
    if (std::string error = tools.patterns.load_user_brush(options.atlas_file); !error.empty())
      return result_of(Failure::bad_input(error));

  mapping.attach(tools, p.picture_width, p.picture_height, false);  // read once: no watcher
  ViewOutputs views;
  if (Failure failure = views.open(options.outputs, false)) return result_of(failure);
  if (Failure failure = views.begin(tools, nullptr, p.picture_width, p.picture_height, p.fps, render::OutputPolicy::render)) {
    views.abort();
    return result_of(failure);
  }
  follow_live_run(options, scene);
  RenderDriver driver(options, scene, outputs, on_frame, audio, mapping);
  driver.show_views(views);
  Failure failure = run_frames(scene, driver, false);
  driver.finish();
  if (!failure) failure = std::move(driver.failure());
  if (failure) {
    outputs.abort();  // what was partly written goes
    views.abort();
    return result_of(failure);
  }
  live::Engine& engine = scene.engine();
  if (!engine.error().empty()) live::log_warning(options.input + ": " + engine.error() + " (stopped there)");
  if (std::string failed = engine.take_second_error(); !failed.empty())
    live::log_warning("--input2 " + options.input2 + ": " + failed + " (its last frames held)");
  if (Failure finished = outputs.finish()) return result_of(finished);
  if (Failure finished = views.finish()) return result_of(finished);

  SessionResult result;
  collect_output_stats(outputs, result.stats);
  result.stats.renderer = opened.context->describe();
  result.stats.frames_out = driver.frames_out();
  result.stats.recording_gaps = engine.recording_gaps_filled();
  result.stats.end_to_end_fps = driver.seconds() > 0 ? static_cast<double>(driver.frames_out()) / driver.seconds() : 0.0;
  audio.fill(result.stats);
  return finished_run(scene, options, std::move(result.stats));
}

}  // namespace cubism::app
