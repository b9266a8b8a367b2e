// The two frame loops: live (threads, the live clock, a window) and render
// (stepped, the render clock, a file). What they share is in pipeline.hpp.
#include "app/session.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include <imgui.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "app/controls.hpp"
#include "app/progress_bar.hpp"
#include "app/watchdog.hpp"
#include "capture/frame_source.hpp"
#include "capture/input_recorder.hpp"
#include "capture/libcamera_source.hpp"
#include "capture/v4l2_source.hpp"
#include "controllers/keyboard.hpp"
#include "live/clock.hpp"
#include "live/edge_snap.hpp"
#include "live/engine.hpp"
#include "live/mix.hpp"
#include "live/frame_analyser.hpp"
#include "live/log.hpp"
#include "live/param_set.hpp"
#include "live/style.hpp"
#include "live/styles/shards.hpp"
#include "render/analysis_overlay.hpp"
#include "render/control_panel.hpp"
#include "render/frame_ring.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/output.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/compositor.hpp"
#include "render/output_recorder.hpp"
#include "render/v4l2_output.hpp"
#include "render/shader_library.hpp"
#include "render/shard_editor.hpp"

#include "app/pipeline.hpp"
namespace cubism::app {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}


void collect_stages(live::StageTimes& times, SessionStats& stats) {
  for (std::size_t i = 0; i < static_cast<std::size_t>(live::Stage::count); ++i) {
    const live::StageSummary summary = times.summary(static_cast<live::Stage>(i));
    stats.stages.push_back({std::string(live::kStageNames[i]), summary.median_ms, summary.p95_ms});
  }
}

SessionResult bad_input(std::string error) { return {2, std::move(error), {}}; }

// One task at a time on its own thread: render's next ingest, overlapping
// the current frame's draw and output (the two cores each get one).
class BackgroundTask {
 public:
  BackgroundTask() : thread_([this] { loop(); }) {}
  ~BackgroundTask() {
    wait();
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;

  void start(std::function<void()> task) {
    wait();
    {
      std::lock_guard lock(mutex_);
      task_ = std::move(task);
      busy_ = true;
    }
    wake_.notify_all();
  }
  void wait() {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return !busy_; });
  }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return busy_ || quit_; });
      if (quit_ && !busy_) return;
      lock.unlock();
      task_();
      lock.lock();
      busy_ = false;
      done_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::function<void()> task_;
  bool busy_ = false, quit_ = false;
  std::thread thread_;
};


}  // namespace

bool parse_size(const std::string& text, int& width, int& height) {
  const std::size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= text.size()) return false;
  auto digits = [](const std::string& s) { return !s.empty() && s.size() <= 5 && std::all_of(s.begin(), s.end(), ::isdigit); };
  const std::string w = text.substr(0, x), h = text.substr(x + 1);
  if (!digits(w) || !digits(h)) return false;
  width = std::stoi(w);
  height = std::stoi(h);
  return width >= 16 && height >= 16 && width <= 8192 && height <= 8192;
}

std::string first_camera() {
  auto system = capture::make_system_v4l2();
  if (const auto cameras = capture::list_v4l2_cameras(*system); !cameras.empty()) return cameras.front().uri;
  std::string error;
  if (!capture::list_libcamera_cameras(error).empty()) return "libcamera:0";
  return {};
}

std::string default_input() {
  const char* folder = std::getenv("CUBISM_RECORDINGS");
  const std::filesystem::path base = folder ? folder : CUBISM_RECORDINGS_DIR;
  for (const char* name : {"street-640x480.mp4", "ball-320x240.mp4", "testsrc-320x240.mp4"})
    if (std::filesystem::exists(base / name)) return (base / name).string();
  return "synth:ball";
}

std::string write_stats(const SessionStats& stats, const std::string& path) {
  nlohmann::json json;
  json["frames_in"] = stats.frames_in;
  json["camera_outages"] = stats.camera_outages;
  json["missed_deadlines"] = stats.missed_deadlines;
  json["v4l2_out_written"] = stats.v4l2_out_written;
  json["v4l2_out_dropped"] = stats.v4l2_out_dropped;
  json["output_recorded"] = stats.output_recorded;
  json["output_record_dropped"] = stats.output_record_dropped;
  json["frames_out"] = stats.frames_out;
  json["dropped"] = stats.dropped;
  json["lookahead_frames"] = stats.lookahead_frames;
  json["render_fps"] = stats.render_fps;
  json["end_to_end_fps"] = stats.end_to_end_fps;
  json["caught_up"] = stats.caught_up;
  json["held"] = stats.held;
  json["renderer"] = stats.renderer;
  json["drawn"] = {{"median", stats.drawn_median}, {"max", stats.drawn_max}};
  if (stats.recorded_frames > 0 || stats.recording_dropped > 0)
    json["recording"] = {{"frames", stats.recorded_frames}, {"dropped", stats.recording_dropped}};
  json["size"] = {stats.width, stats.height};
  json["controls"] = {{"events", stats.control_events},
                      {"bad", stats.control_bad},
                      {"coalesced", stats.control_coalesced},
                      {"dropped", stats.control_dropped}};
  if (stats.control_latency_samples > 0)
    json["control_latency_ms"] = {{"median_ms", stats.control_latency_median_ms},
                                  {"p95_ms", stats.control_latency_p95_ms},
                                  {"samples", stats.control_latency_samples}};
  for (const StageStats& stage : stats.stages)
    json["stages"][stage.name] = {{"median_ms", stage.median_ms}, {"p95_ms", stage.p95_ms}};
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial);
    if (!out) return "cannot write stats to " + path;
    out << json.dump(2) << '\n';
    if (!out) return "cannot write stats to " + path;
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  return ec ? "cannot write stats to " + path + ": " + ec.message() : std::string();
}

void collect_controls(const Controls& controls, SessionStats& stats) {
  const Controls::Latency latency = controls.latency();
  stats.control_latency_samples = latency.samples;
  stats.control_latency_median_ms = latency.median_ms;
  stats.control_latency_p95_ms = latency.p95_ms;
}

void collect_counters(Controls& controls, SessionStats& stats) {
  const controllers::ControlCounters& c = controls.router().counters();
  stats.control_events = c.midi + c.osc + c.hid;
  stats.control_bad = c.bad;
  stats.control_coalesced = c.coalesced;
  stats.control_dropped = controls.inbox().dropped();
}

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

SessionResult run_render(const SessionOptions& options, const FrameCallback& on_frame,
                         const ControlsCallback& on_controls) {
  auto prepared = std::make_unique<Prepared>();
  Prepared& p = *prepared;
  if (std::string error = prepare(options, false, p); !error.empty()) return bad_input(error);
  Controls controls(p.params);
  if (!options.bindings_file.empty())
    if (std::string error = controls.load_bindings(options.bindings_file, false); !error.empty()) return bad_input(error);
  if (!options.controls_file.empty())
    if (std::string error = controls.replay(options.controls_file); !error.empty()) return bad_input(error);
  if (std::string error = prepare_controls(options, controls); !error.empty()) return bad_input(error);
  if (on_controls) on_controls(controls);

  std::unique_ptr<render::Output> output;
  if (options.out.empty()) {
    output = std::make_unique<render::NullOutput>();
  } else {
    std::string error;
    output = render::make_file_output(options.out, error);
    if (!output) return bad_input(error);
  }
  std::string error;
  std::unique_ptr<render::GlContext> context = render::make_headless_context(error);
  if (!context) return {1, error, {}};
  GpuTools tools(options.shader_dir);
  Gpu gpu(tools, p.width, p.height);
  if (!options.atlas_file.empty())
    if (error = tools.patterns.load_user_brush(options.atlas_file); !error.empty()) return bad_input(error);
  if (error = output->begin(p.width, p.height, p.fps); !error.empty()) return bad_input(error);

  SessionResult result;
  result.stats.renderer = context->describe();
  result.stats.width = p.width;
  result.stats.height = p.height;
  result.stats.lookahead_frames = options.lookahead;

  live::Engine engine(std::move(p.source), p.style_pointers, p.style_index, p.params, engine_options_for(options, p));
  prepare_engine(engine, p);
  Mixer mixer(engine, gpu, p);
  const live::RenderClock clock(p.info.fps, p.fps, options.lookahead);
  live::ParamSnapshot snapshot;
  const bool show_analysis = options.show == "analysis";
  DrawnCounts drawn;
  const live::AnalysisParamIds analysis_ids = live::find_analysis_params(p.params);
  live::StageTimes& times = engine.times();

  std::int64_t expected = options.frames;
  if (expected < 0 && p.info.frame_count > 0)
    expected = static_cast<std::int64_t>(std::floor((p.info.frame_count - 1) * p.fps / p.info.fps + 1e-9)) + 1;
  ProgressBar progress(options.progress, expected);

  const Clock::time_point start = Clock::now();
  double render_seconds = 0.0;
  double previous_t = -1.0;
  // A recorded live session is shown at the times it presented; otherwise t = k * f_in / F.
  auto time_of = [&](std::int64_t k) -> std::optional<double> {
    if (options.frames >= 0 && k >= options.frames) return std::nullopt;
    if (controls.replays_frame_times() && !controls.replay_frame_time(k)) return std::nullopt;
    return controls.replay_frame_time(k).value_or(clock.time_of(k));
  };
  // The ingest for frame k + 1 runs while frame k is drawn and written. It
  // sees the parameters published for frame k, exactly as a sequential run
  // (which ingests k + 1's frames before k + 1's controls are applied).
  BackgroundTask next_ingest;
  bool ingest_started = false;
  for (std::int64_t k = 0;; ++k) {
    const std::optional<double> frame_time = time_of(k);
    if (!frame_time) break;
    double t = *frame_time;
    if (ingest_started) next_ingest.wait();
    else engine.step_until(clock.ingest_target(t, engine.last_frame()));
    ingest_started = false;
    if (engine.ended()) {
      const std::int64_t last = engine.last_frame();
      if (last < 0) {
        output->abort();
        return {1, engine.error().empty() ? options.input + ": no frames" : engine.error(), {}};  // no ingest is running
      }
      if (t > static_cast<double>(last)) {
        // The last output frame shows the last input frame.
        if (previous_t < static_cast<double>(last)) t = static_cast<double>(last);
        else break;
      }
    }
    gpu.sync(engine, false);
    // Replayed events stamped <= t; freeze has no meaning here. The render
    // clock stands in for the steady clock (t in the input's frames, at its
    // rate), so fades and LFOs take their seconds and move the same way on
    // every render.
    const std::int64_t render_now_ns = static_cast<std::int64_t>(t / p.info.fps * 1e9);
    const FrameActions actions = controls.before_slice(t, render_now_ns);
    if (const auto wanted = request_style_switch(actions, engine); wanted && wanted->first == 0)
      controls.set_style(std::string(live::style_catalog()[wanted->second].name));  // render: it shows at once
    p.params.apply_posted();
    p.params.snapshot(snapshot);
    engine.publish_params(snapshot);

    const Clock::time_point render_start = Clock::now();
    mixer.update(render_now_ns, snapshot);
    mixer.slice(t, controls.router().tempo().beats_at(render_now_ns), snapshot, times, drawn);
    const std::int64_t newest_sliced = engine.cube().newest();
    if (const std::optional<double> next = time_of(k + 1); next && !(engine.ended() && t >= engine.last_frame())) {
      const std::int64_t target = clock.ingest_target(*next, engine.last_frame());
      next_ingest.start([&engine, target] { engine.step_until(target); });
      ingest_started = true;
    }
    {
      live::ScopedStage timer(times, live::Stage::draw);
      mixer.draw();
      if (show_analysis) gpu.draw_overlay(engine.cube(), t, analysis_ids, snapshot);
      glFinish();
    }
    render_seconds += seconds_between(render_start, Clock::now());
    {
      live::ScopedStage timer(times, live::Stage::output);
      if (error = output->present(gpu.target); !error.empty()) {
        next_ingest.wait();
        output->abort();
        return {1, error, {}};
      }
    }
    ++result.stats.frames_out;
    previous_t = t;
    if (on_frame) {
      FrameReport report{k, t, newest_sliced, &gpu.target, std::nullopt, false};
      on_frame(report);
      if (report.quit) break;
    }
    progress.update(result.stats.frames_out, seconds_between(start, Clock::now()));
    if (engine.ended() && t >= static_cast<double>(engine.last_frame())) break;
  }
  next_ingest.wait();  // a frame after the last may have been ingested: nothing runs past here
  progress.finish();
  if (!engine.error().empty()) live::log_warning(options.input + ": " + engine.error() + " (stopped there)");
  if (std::string failed = engine.take_second_error(); !failed.empty())
    live::log_warning("--input2 " + options.input2 + ": " + failed + " (its last frames held)");
  if (error = output->finish(); !error.empty()) return {1, error, {}};

  const double wall = seconds_between(start, Clock::now());
  result.stats.frames_in = engine.frames_in();
  result.stats.camera_outages = engine.source_outages();
  result.stats.dropped = engine.dropped();
  result.stats.render_fps = render_seconds > 0 ? static_cast<double>(result.stats.frames_out) / render_seconds : 0.0;
  result.stats.end_to_end_fps = wall > 0 ? static_cast<double>(result.stats.frames_out) / wall : 0.0;
  collect_stages(times, result.stats);
  collect_counters(controls, result.stats);
  drawn.summarise(result.stats);
  if (!options.stats_file.empty())
    if (error = write_stats(result.stats, options.stats_file); !error.empty()) return {1, error, result.stats};
  return result;
}

SessionResult run_live(const SessionOptions& options, const FrameCallback& on_frame,
                       const ControlsCallback& on_controls) {
  auto prepared = std::make_unique<Prepared>();
  Prepared& p = *prepared;
  if (std::string error = prepare(options, true, p); !error.empty()) return bad_input(error);

  // Controls: a broken bindings file or a busy port is said once; the show goes on without it.
  Controls controls(p.params);
  if (!options.record_controls.empty())
    if (std::string error = controls.record(options.record_controls); !error.empty()) return bad_input(error);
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
  if (std::string error = prepare_controls(options, controls); !error.empty()) return bad_input(error);
  if (on_controls) on_controls(controls);

  std::string error;
  render::WindowOptions window_options;
  window_options.width = p.width;
  window_options.height = p.height;
  window_options.fullscreen = options.fullscreen;
  window_options.monitor = options.monitor;
  window_options.title = "Cubism: " + options.style + " on " + options.input;
  OpenedContext opened = open_context(options.window, window_options);
  if (!opened.context) return {opened.status, opened.error, {}};
  const std::unique_ptr<render::GlContext> context = std::move(opened.context);
  render::WindowContext* window = opened.window;
  // Every style slices at any real t, so the window runs at the display's
  // refresh (not the input's rate) unless --fps says otherwise.
  if (window && options.fps <= 0 && window->refresh_rate() > 0) p.fps = window->refresh_rate();
  GpuTools tools(options.shader_dir);
  Gpu gpu(tools, p.width, p.height);
  if (!options.atlas_file.empty())
    if (error = tools.patterns.load_user_brush(options.atlas_file); !error.empty()) return bad_input(error);
  std::unique_ptr<render::Output> output;
  render::WindowOutput* window_output = nullptr;
  if (window) {
    auto made = std::make_unique<render::WindowOutput>(*window);
    window_output = made.get();
    output = std::move(made);
  } else {
    output = std::make_unique<render::NullOutput>();
  }

  SessionResult result;
  result.stats.renderer = context->describe();
  result.stats.width = p.width;
  result.stats.height = p.height;
  result.stats.lookahead_frames = options.lookahead;
  live::log_info("live: " + options.input + " (" + std::to_string(p.info.width) + "x" +
                 std::to_string(p.info.height) + " at " + std::to_string(p.info.fps) + " fps), style " +
                 options.style + (p.has_b ? ", layer b " + options.style_b : std::string()) + ", output " +
                 std::to_string(static_cast<int>(std::lround(p.fps))) + " fps, look-ahead " +
                 std::to_string(options.lookahead) + " frames, " + result.stats.renderer);

  live::Engine engine(std::move(p.source), p.style_pointers, p.style_index, p.params, engine_options_for(options, p));
  prepare_engine(engine, p);
  Mixer mixer(engine, gpu, p);
  bool drew_frozen = false;  // whether the last frame drawn showed a frozen time
  if (!options.outage_still.empty()) {
    capture::PixelBuffer still;
    if (std::string failed = render::read_image(options.outage_still, p.width, p.height, still); !failed.empty())
      return bad_input("--outage-still " + failed);
    mixer.set_still(still);
  }
  std::int64_t frames_seen = -1;
  Clock::time_point last_input = Clock::now();
  bool snapshot_requested = false;
  Watchdog watchdog(options.heartbeat);  // a supervisor's sign of life (and systemd's, under NOTIFY_SOCKET)
  // --v4l2-out: what is shown, to a v4l2loopback device.
  std::unique_ptr<render::V4l2Output> loopback;
  if (!options.v4l2_out.empty()) {
    loopback = std::make_unique<render::V4l2Output>(options.v4l2_out, capture::make_system_v4l2());
    if (std::string failed = loopback->open(p.width, p.height); !failed.empty()) return bad_input(failed);
  }
  // --record-output: what is shown, on the encoder's own thread.
  std::unique_ptr<render::OutputRecorder> output_recorder;
  if (!options.record_output.empty()) {
    output_recorder = std::make_unique<render::OutputRecorder>();
    if (std::string failed = output_recorder->open(options.record_output, p.width, p.height, p.fps); !failed.empty())
      return bad_input(failed);
  }
  std::int64_t outages_logged = 0;
  // The frames that enter the cube, losslessly, with their capture times: `render --input` replays them.
  std::unique_ptr<capture::InputRecorder> recorder;
  if (!options.record_input.empty()) {
    recorder = std::make_unique<capture::InputRecorder>();
    if (std::string failed = recorder->open(options.record_input, p.info.width, p.info.height, p.info.fps);
        !failed.empty())
      return bad_input(failed);
    engine.record_to(recorder.get());
  }
  live::LiveClock clock(options.lookahead, options.past, p.info.fps);
  live::ParamSnapshot snapshot;
  live::SliceBatch batch;
  const bool show_analysis = options.show == "analysis";
  DrawnCounts drawn;
  const live::AnalysisParamIds analysis_ids = live::find_analysis_params(p.params);
  live::StageTimes& times = engine.times();
  std::vector<std::string> messages;
  messages.reserve(8);

  engine.start();
  const Clock::time_point start = Clock::now();
  Clock::time_point previous = start, next_reload_check = start;
  const auto frame_period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / p.fps));
  Clock::time_point next_deadline = start + frame_period;
  bool frozen = false, quit = false;
  Clock::time_point last_presented = start;
  double clock_t_for_log = 0.0;  // the last sliced t: stamps file events between frames

  // The on-screen messages change only with the freeze, the filling of the
  // look-ahead and shader builds; rebuilt then, not every frame.
  std::uint64_t shown_builds = ~std::uint64_t{0};
  bool shown_frozen = false, shown_filling = false;
  auto update_messages = [&](bool filling) {
    if (tools.shaders.builds() == shown_builds && frozen == shown_frozen && filling == shown_filling) return;
    shown_builds = tools.shaders.builds();
    shown_frozen = frozen;
    shown_filling = filling;
    messages.clear();
    for (const std::string& line : tools.shaders.errors()) messages.push_back("shader: " + line);
    if (frozen) messages.emplace_back("FROZEN (space releases)");
    if (filling) messages.emplace_back("filling the look-ahead ...");
    if (window_output) window_output->set_messages(messages);
  };

  // The panel: drawn over the window by the output, its requests handed to the one door next frame.
  std::unique_ptr<render::ControlPanel> panel;
  render::PanelStatus panel_status;
  render::PanelRequests panel_requests;
  panel_requests.changes.reserve(64);
  std::vector<std::string_view> style_names;
  for (const live::StyleEntry& entry : live::style_catalog()) style_names.push_back(entry.name);
  std::array<std::string_view, controllers::ControlRouter::kMonitorLines> monitor_lines{};
  const std::string key_hints = controllers::describe_key_bindings();
  double output_fps = 0.0;
  // The shard editor, over the picture while the shards style shows; its
  // edits go to the style (both on this thread).
  live::ShardsStyle* shards = nullptr;     // layer a's: the set the editor starts from
  live::ShardsStyle* shards_b = nullptr;   // layer b's gets the same edits
  for (const auto& style : p.styles)
    if (auto* s = dynamic_cast<live::ShardsStyle*>(style.get())) shards = s;
  for (const auto& style : p.styles_b)
    if (auto* s = dynamic_cast<live::ShardsStyle*>(style.get())) shards_b = s;
  std::unique_ptr<render::ShardEditor> shard_editor;
  double shown_t = 0.0, shown_beats = 0.0;
  // Stepping and scrubbing (keys , and ., the editor's timeline): a freeze at a chosen time.
  render::ShardEditor::Timeline timeline;
  std::optional<double> seek_to;
  bool play_on = false;
  auto step_from = [&](double frames) { return std::round(timeline.shown) + frames; };  // the clock clamps it
  if (window_output && shards) {
    shard_editor = std::make_unique<render::ShardEditor>(
        shards->shards(), options.shards_file.empty() ? std::filesystem::path("shards.json") : std::filesystem::path(options.shards_file));
    // Snap to edge: the strongest edge near a line in the frame shown now.
    shard_editor->set_edge_snapper([&](const live::LineKey& line) -> std::optional<live::LineKey> {
      const capture::Frame frame = engine.cube().frame(static_cast<std::int64_t>(std::llround(shown_t)));
      if (!frame.valid()) return std::nullopt;
      return live::snap_to_edge(*frame.pixels, line);
    });
  }
  if (window_output) {
    panel = std::make_unique<render::ControlPanel>(p.params);
    panel->set_visible(options.panel);
    window_output->set_overlay([&] {
      panel->draw(p.params, panel_status, panel_requests);
      if (shard_editor && style_names[engine.active_style()] == "shards") {
        int fw = 0, fh = 0;
        window->framebuffer_size(fw, fh);
        const render::Letterbox box = render::letterbox(fw, fh, gpu.target.width(), gpu.target.height());
        // ImGui's mouse is in window coordinates; the letterbox in framebuffer pixels.
        const ImVec2 scale = ImGui::GetIO().DisplayFramebufferScale;
        const float sx = scale.x > 0.0f ? scale.x : 1.0f, sy = scale.y > 0.0f ? scale.y : 1.0f;
        shard_editor->draw(shards->shards().local_time(shown_t, p.info.fps, shown_beats),
                           {static_cast<float>(box.x) / sx, static_cast<float>(fh - box.y - box.height) / sy,
                            static_cast<float>(box.width) / sx, static_cast<float>(box.height) / sy},
                           timeline);
        if (shard_editor->take_changed()) {
          shards->set_shards(shard_editor->set());
          if (shards_b) shards_b->set_shards(shard_editor->set());
        }
        if (const std::optional<double> seek = shard_editor->take_seek()) seek_to = seek;
        if (shard_editor->take_play()) play_on = true;
      }
    });
  }
  auto fill_panel_status = [&] {
    const controllers::ControlRouter& router = controls.router();
    panel_status.style = style_names[engine.active_style()];
    panel_status.styles = style_names;
    panel_status.presets = controls.presets().names();
    panel_status.lookahead = options.lookahead;
    panel_status.output_fps = output_fps;
    panel_status.input_fps = p.info.fps;
    panel_status.frames_in = engine.frames_in();
    panel_status.frames_out = result.stats.frames_out;
    panel_status.dropped = engine.dropped();
    panel_status.frozen = frozen;
    panel_status.fullscreen = window && window->fullscreen();
    panel_status.bpm = router.tempo().bpm();
    panel_status.beats = router.tempo().beats_at(steady_now_ns());
    panel_status.tempo_source = router.tempo().source() == controllers::Tempo::Source::midi_clock ? "MIDI clock"
                                : router.tempo().source() == controllers::Tempo::Source::tap     ? "tap"
                                                                                                  : "default";
    panel_status.learning = router.learning();
    std::size_t lines = 0;
    router.for_each_monitor_line([&](std::string_view line) { monitor_lines[lines++] = line; });
    panel_status.monitor = std::span<const std::string_view>(monitor_lines.data(), lines);
    const controllers::ControlCounters& c = router.counters();
    panel_status.midi_events = c.midi;
    panel_status.osc_events = c.osc;
    panel_status.hid_events = c.hid;
    panel_status.bad_events = c.bad;
    panel_status.coalesced = c.coalesced;
    panel_status.preset_message = controls.preset_message();
    panel_status.key_hints = key_hints;
  };
  // What the panel asked for last frame, through the one door.
  auto take_panel_requests = [&] {
    if (panel_requests.empty()) return;
    for (const auto& [id, value] : panel_requests.changes) controls.change(id, value);
    if (panel_requests.learn) controls.router().learn(*panel_requests.learn);
    if (panel_requests.cancel_learn) controls.router().cancel_learn();
    if (panel_requests.style) controls.act(controllers::ActionKind::style, -1.0, style_names[*panel_requests.style]);
    if (panel_requests.preset && *panel_requests.preset < controls.presets().names().size())
      controls.act(controllers::ActionKind::preset, panel_requests.preset_fade_seconds,
                   controls.presets().names()[*panel_requests.preset]);
    if (panel_requests.save_preset) controls.save_preset(std::string(*panel_requests.save_preset));
    if (panel_requests.lfo) {
      const auto& [id, lfo] = *panel_requests.lfo;
      std::optional<controllers::Lfo> set;
      if (lfo) set = controllers::Lfo{static_cast<controllers::LfoShape>(lfo->shape), lfo->depth, lfo->division};
      controls.router().set_lfo(id, set);
      panel->show_lfo(id, lfo);
    }
    if (panel_requests.tap) controls.act(controllers::ActionKind::tap);
    if (panel_requests.toggle_freeze) controls.act(controllers::ActionKind::freeze);
    if (panel_requests.toggle_fullscreen && window) window->set_fullscreen(!window->fullscreen());
    panel_requests.clear();
  };
  // A style switch is requested here and becomes real when the engine has
  // caught the new style up; the control log records it at the t it first shows.
  std::size_t shown_style = engine.active_style();
  std::int64_t style_cause = -1;

  while (!quit) {
    if (window) {
      window->poll();
      for (int key : window->keys_pressed()) {
        const controllers::KeyPress press = controllers::action_for_key(key);
        switch (press.action) {
          case controllers::KeyAction::quit: quit = true; break;
          case controllers::KeyAction::toggle_freeze: controls.act(controllers::ActionKind::freeze); break;
          case controllers::KeyAction::toggle_panel: if (panel) panel->toggle_visible(); break;
          case controllers::KeyAction::toggle_editor: if (shard_editor) shard_editor->toggle_visible(); break;
          case controllers::KeyAction::step_back: seek_to = step_from(-1.0); break;
          case controllers::KeyAction::snapshot: snapshot_requested = true; break;
          case controllers::KeyAction::step_forward: seek_to = step_from(1.0); break;
          case controllers::KeyAction::toggle_fullscreen: window->set_fullscreen(!window->fullscreen()); break;
          case controllers::KeyAction::tap: controls.act(controllers::ActionKind::tap); break;
          case controllers::KeyAction::next_style: controls.act(controllers::ActionKind::style, -1.0, ""); break;
          case controllers::KeyAction::recall_preset: {
            char name[8];
            std::snprintf(name, sizeof name, "#%d", press.index);
            controls.act(controllers::ActionKind::preset, -1.0, name);
            break;
          }
          case controllers::KeyAction::none: break;
        }
      }
      if (window->should_close()) quit = true;
      take_panel_requests();
      // Fullscreen, the cursor shows only while there is something to point at.
      window->want_cursor((panel && panel->visible()) || (shard_editor && shard_editor->visible()));
    }
    // The output rate paces the loop: headless, and in a window whose swap
    // does not wait for vsync (a virtual display), which would otherwise
    // present as fast as it can and starve the analysis of its core.
    std::this_thread::sleep_until(next_deadline);
    if (Clock::now() - next_deadline > frame_period / 2) ++result.stats.missed_deadlines;  // the last frame ran long
    next_deadline = std::max(next_deadline + frame_period, Clock::now() - frame_period);
    const Clock::time_point now = Clock::now();
    if (now >= next_reload_check) {
      if (!options.shader_dir.empty()) tools.shaders.reload();
      if (recorder) {
        if (std::string warning = recorder->take_warning(); !warning.empty()) live::log_warning(warning);
        if (std::string failed = engine.take_recording_error(); !failed.empty())
          live::log_error(failed + " (recording stopped; the show goes on)");
      }
      if (const std::int64_t outages = engine.source_outages(); outages > outages_logged) {
        live::log_warning(options.input + ": the camera was lost; the picture holds while it is looked for again (outage " +
                          std::to_string(outages) + ")");
        outages_logged = outages;
      }
      if (std::string failed = engine.take_second_error(); !failed.empty())
        live::log_error("--input2 " + options.input2 + ": " + failed + " (its last frames hold)");
      controls.poll_files(clock_t_for_log);
      next_reload_check = now + std::chrono::milliseconds(250);
    }
    if (seek_to) frozen = true;
    if (std::exchange(play_on, false)) frozen = false;
    clock.set_frozen(frozen);
    if (seek_to) clock.seek(*std::exchange(seek_to, std::nullopt));

    const std::int64_t newest = engine.cube().newest();
    gpu.sync(engine, true);
    const std::int64_t last = engine.ended() ? engine.last_frame() : -1;
    if (engine.ended() && last < 0) {
      error = engine.error().empty() ? options.input + ": no frames" : engine.error();
      break;
    }
    const std::optional<double> t = clock.next(newest, seconds_between(previous, now), last);
    previous = now;
    if (t) timeline = {*t, clock.earliest(newest), last >= 0 ? static_cast<double>(last) : clock.latest(newest), frozen};

    update_messages(!t);
    if (!t) {
      gpu.target.clear();
      if (window) output->present(gpu.target);
      continue;
    }

    // The controls of this frame: applied now, stamped with the t about to be sliced.
    const FrameActions actions = controls.before_slice(*t, steady_now_ns());
    clock_t_for_log = *t;
    if (actions.freeze) frozen = *actions.freeze;
    if (actions.toggle_freeze) frozen = !frozen;
    if (const auto wanted = request_style_switch(actions, engine); wanted && wanted->first == 0)
      style_cause = actions.style_cause;
    p.params.apply_posted();
    p.params.snapshot(snapshot);
    engine.publish_params(snapshot);
    const std::int64_t frame_ns = steady_now_ns();
    if (const std::int64_t seen = engine.frames_in(); seen != frames_seen) {
      frames_seen = seen;
      last_input = Clock::now();
    }
    mixer.input_quiet(Clock::now() - last_input > std::chrono::seconds(1) && !engine.ended(),
                      std::chrono::duration<double>(frame_period).count());
    if (drew_frozen && !clock.frozen()) mixer.release_freeze(frame_ns);  // before this frame replaces the held picture
    drew_frozen = clock.frozen();
    if (const std::optional<std::size_t> switched = mixer.update(frame_ns, snapshot)) {  // caught up: shown from this frame on
      shown_style = *switched;
      const std::string name(live::style_catalog()[shown_style].name);
      controls.style_switched(*t, name, style_cause);
      live::log_info("style: " + name);
    }
    shown_t = *t;
    shown_beats = controls.router().tempo().beats_at(frame_ns);
    mixer.slice(*t, shown_beats, snapshot, times, drawn);
    {
      live::ScopedStage timer(times, live::Stage::draw);
      mixer.draw();
      if (show_analysis) gpu.draw_overlay(engine.cube(), *t, analysis_ids, snapshot);
    }
    {
      live::ScopedStage timer(times, live::Stage::output);
      if (panel) fill_panel_status();
      output->present(gpu.target);
      if (!window) glFinish();  // headless: the frame's GL work is done here, as a window's swap waits for it
      if (output_recorder) output_recorder->offer(gpu.target.read_back());  // never waits: dropped and counted
      if (loopback) loopback->write(gpu.target.read_back());
      if (std::exchange(snapshot_requested, false)) {
        char name[64];
        const std::time_t now_time = std::time(nullptr);
        std::strftime(name, sizeof name, "cubism-snapshot-%Y%m%d-%H%M%S", std::localtime(&now_time));
        const std::string file = std::string(name) + "-" + std::to_string(result.stats.frames_out) + ".png";
        if (std::string failed = render::write_png(gpu.target.read_back(), file); !failed.empty()) live::log_error(failed);
        else live::log_warning("snapshot: " + file);
      }
    }
    controls.presented(*t, steady_now_ns());
    watchdog.presented(result.stats.frames_out + 1);
    if (std::string failed = watchdog.take_error(); !failed.empty()) live::log_error(failed);
    {
      const double frame_seconds = seconds_between(last_presented, Clock::now());
      last_presented = Clock::now();
      if (frame_seconds > 0) output_fps = output_fps == 0.0 ? 1.0 / frame_seconds : 0.9 * output_fps + 0.1 / frame_seconds;
    }
    ++result.stats.frames_out;
    if (on_frame) {
      FrameReport report{result.stats.frames_out - 1, *t, newest, &gpu.target, std::nullopt, false};
      on_frame(report);
      if (report.freeze) frozen = *report.freeze;
      if (report.quit) quit = true;
    }
    if (options.frames >= 0 && result.stats.frames_out >= options.frames) quit = true;
    if (last >= 0 && *t >= static_cast<double>(last)) quit = true;  // played to the end (no --loop)
  }
  engine.stop();
  controls.finish();
  if (loopback) {
    result.stats.v4l2_out_written = loopback->written();
    result.stats.v4l2_out_dropped = loopback->dropped();
  }
  if (output_recorder) {
    result.stats.output_record_dropped = output_recorder->dropped();
    if (std::string failed = output_recorder->finish(); !failed.empty()) live::log_error(failed);
    result.stats.output_recorded = output_recorder->written();
    live::log_info("recorded the output, " + std::to_string(result.stats.output_recorded) + " frames, to " +
                   options.record_output + " (" + std::to_string(result.stats.output_record_dropped) + " dropped)");
  }
  if (recorder) {
    if (std::string failed = engine.take_recording_error(); !failed.empty()) live::log_error(failed);
    const capture::RecorderStats recorded = recorder->stats();
    if (std::string failed = recorder->finish(); !failed.empty()) live::log_error(failed);
    else
      live::log_info("recorded " + std::to_string(recorded.written) + " frames to " + options.record_input +
                     (recorded.dropped ? " (" + std::to_string(recorded.dropped) + " dropped)" : ""));
    result.stats.recorded_frames = recorded.written;
    result.stats.recording_dropped = recorded.dropped;
  }
  if (!error.empty()) return {1, error, {}};

  const double wall = seconds_between(start, Clock::now());
  result.stats.frames_in = engine.frames_in();
  result.stats.camera_outages = engine.source_outages();
  result.stats.dropped = engine.dropped();
  result.stats.caught_up = clock.caught_up();
  result.stats.held = clock.held();
  result.stats.end_to_end_fps = wall > 0 ? static_cast<double>(result.stats.frames_out) / wall : 0.0;
  const live::StageSummary draw = times.summary(live::Stage::draw);
  const live::StageSummary slice = times.summary(live::Stage::slice);
  const double per_frame_ms = draw.median_ms + slice.median_ms;
  result.stats.render_fps = per_frame_ms > 0 ? 1000.0 / per_frame_ms : 0.0;
  collect_stages(times, result.stats);
  collect_controls(controls, result.stats);
  collect_counters(controls, result.stats);
  drawn.summarise(result.stats);
  if (!options.stats_file.empty())
    if (error = write_stats(result.stats, options.stats_file); !error.empty()) return {1, error, result.stats};
  return result;
}

}  // namespace cubism::app
