// The installation's loop: the playlist's turns, the crossfades, the
// schedule's fade, the watch, the restarts. See installation.hpp.
#include "app/installation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <condition_variable>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "app/controls.hpp"
#include "app/output_health.hpp"
#include "app/pipeline.hpp"
#include "app/watchdog.hpp"
#include "capture/shared_source.hpp"
#include "controllers/keyboard.hpp"
#include "live/clock.hpp"
#include "live/log.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/output.hpp"
#include "render/output_recorder.hpp"
#include "render/v4l2_output.hpp"
#include "capture/v4l2_source.hpp"

namespace cubism::app {

namespace {

using Clock = std::chrono::steady_clock;

// The GL side of scenes gone, kept for the next ones: a scene's first frame
// would otherwise allocate its frame ring (tens of megabytes at 640x480),
// more than a frame has. A playlist comes round to the same sizes.
class GpuPool {
 public:
  GpuPool(GpuTools& tools, int width, int height) : tools_(tools), width_(width), height_(height) {}

  // One whose ring fits frames of width x height, `layers` deep, if there is; else a new one.
  std::unique_ptr<Gpu> take(int width, int height, int layers) {
    for (auto it = kept_.begin(); it != kept_.end(); ++it) {
      const render::FrameRing& ring = (*it)->ring;
      if (ring.width() == width && ring.height() == height && ring.layers() == layers) {
        std::unique_ptr<Gpu> gpu = std::move(*it);
        kept_.erase(it);
        gpu->reset();
        return gpu;
      }
    }
    return std::make_unique<Gpu>(tools_, width_, height_);
  }
  void give(std::unique_ptr<Gpu> gpu) {
    if (gpu->ring.texture() == 0) return;  // never drew: nothing worth keeping
    if (kept_.size() >= kKept) kept_.erase(kept_.begin());  // the oldest goes
    kept_.push_back(std::move(gpu));
  }

 private:
  static constexpr std::size_t kKept = 4;
  GpuTools& tools_;
  int width_, height_;
  std::vector<std::unique_ptr<Gpu>> kept_;
};

// The live inputs the scenes share, paced: a camera (or a synthetic scene)
// is opened once, as a hub, for as long as any scene shows it, so two
// scenes on it crossfade and a turn does not reopen it. A file is not
// shared: each scene plays its own from the start.
class SharedInputs {
 public:
  static bool shared(const std::string& uri) {
    return uri.rfind("v4l2:", 0) == 0 || uri.rfind("libcamera:", 0) == 0 || uri.rfind("synth:", 0) == 0;
  }
  // Any thread: a view of `uri` (its hub opened if none runs, or if
  // `fresh`: a scene restarted for its input opens it anew); nullptr and
  // `error` if it cannot open.
  std::unique_ptr<capture::FrameSource> view(const std::string& uri, const capture::CameraRequest& camera, bool fresh,
                                             std::string& error) {
    std::lock_guard lock(mutex_);
    std::shared_ptr<capture::SourceHub> hub = fresh ? nullptr : hubs_[uri].lock();
    if (!hub) {
      capture::SourceOptions options;
      options.paced = true;
      options.loop = true;
      options.camera = camera;
      std::unique_ptr<capture::FrameSource> source = capture::make_source(uri, options, error);
      if (!source) return nullptr;
      if (error = source->open(); !error.empty()) return nullptr;
      if (const std::string warning = source->describe().warning; !warning.empty()) live::log_warning(warning);
      hub = capture::SourceHub::start(std::move(source));
      hubs_[uri] = hub;
    }
    return hub->view();
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::weak_ptr<capture::SourceHub>> hubs_;  // one entry a URI ever shown
};

// One scene running: its input, styles, controls (its preset and `set`),
// engine, cube on the GPU and picture. Made when its turn nears, dropped
// when its turn (and the crossfade out of it) ends or it is restarted.
class Scene {
 public:
  // `fresh_input`: a shared input is opened anew, not joined (a restart).
  Scene(const SceneConfig& config, const InstallConfig& install, bool paced, SharedInputs& inputs, bool fresh_input)
      : config_(config), install_(install), paced_(paced), inputs_(inputs), fresh_input_(fresh_input) {}
  ~Scene() {
    if (opening_.valid()) opening_.wait();
    if (engine_) engine_->stop();
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Begins opening the input and building the styles and the engine:
  // paced, on a thread of its own (a file or a camera takes tens of
  // milliseconds to open, more than a frame has), its engine started
  // there so its look-ahead fills; unpaced, here and now.
  void open() {
    if (paced_) opening_ = std::async(std::launch::async, [this] { return open_input_said(); });
    else error_ = open_input_said();
  }

  // GL thread: whether the scene is open, its GL side built (here, the
  // first time). False while it opens, or if opening failed (failure()).
  bool ready(GpuPool& pool) {
    if (mixer_) return true;
    if (opening_.valid()) {
      if (opening_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
      error_ = opening_.get();
    }
    if (!error_.empty()) return false;
    gpu_ = pool.take(p_->info.width, p_->info.height, static_cast<int>(engine_->cube().capacity()));
    mixer_ = std::make_unique<Mixer>(*engine_, *gpu_, *p_);
    if (paced_) live_clock_.emplace(install_.lookahead, install_.past, p_->info.fps);
    else render_clock_.emplace(p_->info.fps, install_.fps, install_.lookahead);
    just_ready_ = true;
    return true;
  }

  // One output frame, `elapsed` seconds after the last: slices and draws
  // into picture() if the scene has a time to show. Returns whether it drew.
  bool advance(double elapsed) {
    std::optional<double> t;
    std::int64_t now_ns = 0;
    if (paced_) {
      gpu_->sync(*engine_, true);
      const std::int64_t last = engine_->ended() ? engine_->last_frame() : -1;
      t = live_clock_->next(engine_->cube().newest(), elapsed, last);
      now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    } else {
      const double at = render_clock_->time_of(k_++);
      engine_->step_until(render_clock_->ingest_target(at, engine_->last_frame()));
      if (!engine_->ended()) t = at;
      gpu_->sync(*engine_, false);
      now_ns = static_cast<std::int64_t>(at / p_->info.fps * 1e9);  // render's clock: t at the input's rate
    }
    if (!t || engine_->cube().newest() < 0) return false;
    controls_->before_slice(*t, now_ns);
    p_->params.apply_posted();
    p_->params.snapshot(snapshot_);
    engine_->publish_params(snapshot_);
    mixer_->update(now_ns, snapshot_);
    mixer_->slice(*t, controls_->router().tempo().beats_at(now_ns), snapshot_, engine_->times(), drawn_);
    mixer_->draw();
    return true;
  }

  // True once, the first time after ready() has become true.
  bool take_just_ready() { return std::exchange(just_ready_, false); }

  // Paced, before its turn: uploads the frames that arrived, so the first
  // frame it draws does not upload its whole look-ahead at once.
  void keep_up() {
    if (mixer_ && paced_) gpu_->sync(*engine_, true);
  }

  // GL thread: hands the GL side back to `pool`, so the rest may be destroyed on any thread.
  void release_gl(GpuPool& pool) {
    mixer_.reset();
    if (gpu_) pool.give(std::move(gpu_));
  }

  // The picture drawn last; nullptr until ready().
  render::RenderTarget* picture() { return gpu_ ? &gpu_->target : nullptr; }
  // Why the scene could not open, or why its input stopped (a file loops,
  // so any end is a failure); empty while it opens or runs.
  std::string failure() const {
    if (opening_.valid()) return {};
    if (!error_.empty()) return error_;
    if (!engine_->ended()) return {};
    return engine_->error().empty() ? "the input ended" : engine_->error();
  }
  std::int64_t frames_in() const { return engine_->frames_in(); }
  // The newest input frame, as the watch reads it.
  PictureSummary input_summary() const {
    const capture::Frame frame = engine_->cube().frame(engine_->cube().newest());
    if (!frame.valid()) return {};
    return summarise_picture(frame.pixels->rgb);
  }
  bool master_on() const { return p_->mix_ids.master < 0 || snapshot_.real(p_->mix_ids.master) > 0.0f; }

 private:
  // open_input, whatever it throws turned into what it says.
  std::string open_input_said() {
    try {
      return open_input();
    } catch (const std::exception& e) {
      return std::string("cannot open: ") + e.what();
    }
  }

  // Any thread: everything but the GL side. "" or why the scene cannot open.
  std::string open_input() {
    const Clock::time_point began = Clock::now();
    SessionOptions options;
    options.input = config_.input;
    options.style = config_.style;
    options.style_b = config_.style_b;
    options.lookahead = install_.lookahead;
    options.past = install_.past;
    options.width = install_.width;
    options.height = install_.height;
    options.fps = install_.fps;
    options.seed = install_.seed;
    options.shards_file = config_.shards;
    options.presets_folder = install_.presets_folder;
    options.preset = config_.preset;
    options.loop = true;  // a file plays round for as long as its turn lasts
    options.camera_size = config_.camera_size;
    options.camera_fps = config_.camera_fps;
    std::unique_ptr<capture::FrameSource> shared;
    if (paced_ && SharedInputs::shared(config_.input)) {
      std::string error;
      capture::CameraRequest camera;
      parse_size(config_.camera_size, camera.width, camera.height);  // checked with the config
      camera.fps = config_.camera_fps;
      if (shared = inputs_.view(config_.input, camera, fresh_input_, error); !shared) return error;
    }
    p_ = std::make_unique<Prepared>();
    if (std::string error = prepare(options, paced_, *p_, std::move(shared)); !error.empty()) return error;
    controls_ = std::make_unique<Controls>(p_->params, 16);  // no devices: presets and LFOs only
    if (std::string error = prepare_controls(options, *controls_); !error.empty()) return error;
    // The preset first, then the scene's own `set` over it (checked with the config).
    for (const std::string& assignment : config_.sets) p_->params.set_text(assignment);
    engine_ = std::make_unique<live::Engine>(std::move(p_->source), p_->style_pointers, p_->style_index, p_->params,
                                             engine_options_for(options, *p_));
    prepare_engine(*engine_, *p_);
    if (paced_) engine_->start();
    live::log_debug(config_.name + ": " + config_.input + " opened in " +
                    std::to_string(std::chrono::duration<double, std::milli>(Clock::now() - began).count()) + " ms");
    return {};
  }

  const SceneConfig& config_;
  const InstallConfig& install_;
  bool paced_;
  SharedInputs& inputs_;
  bool fresh_input_;
  std::string error_;  // why opening failed
  bool just_ready_ = false;
  std::unique_ptr<Prepared> p_;
  std::unique_ptr<Controls> controls_;
  std::unique_ptr<live::Engine> engine_;
  std::unique_ptr<Gpu> gpu_;
  std::unique_ptr<Mixer> mixer_;
  std::optional<live::LiveClock> live_clock_;
  std::optional<live::RenderClock> render_clock_;
  std::int64_t k_ = 0;
  live::ParamSnapshot snapshot_;
  DrawnCounts drawn_;
  std::future<std::string> opening_;  // paced: the thread opening the scene, until ready() takes its word
};

// Destroys the scenes handed to it on a thread of its own: stopping a
// scene's engine waits for its capture thread (up to a frame of its input),
// and freeing its styles and cube takes more, which the frame loop cannot
// spare. The scenes come without their GL side (Scene::release_gl).
class SceneReaper {
 public:
  SceneReaper() : thread_([this] { run(); }) {}
  ~SceneReaper() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  SceneReaper(const SceneReaper&) = delete;
  SceneReaper& operator=(const SceneReaper&) = delete;

  // Scenes handed over and not yet destroyed.
  std::size_t waiting() {
    std::lock_guard lock(mutex_);
    return scenes_.size() + (busy_ ? 1 : 0);
  }

  void take(std::unique_ptr<Scene> scene) {
    {
      std::lock_guard lock(mutex_);
      scenes_.push_back(std::move(scene));
    }
    wake_.notify_one();
  }

 private:
  void run() {
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return quit_ || !scenes_.empty(); });
      if (scenes_.empty()) return;  // quit, and nothing left
      std::unique_ptr<Scene> scene = std::move(scenes_.back());
      scenes_.pop_back();
      busy_ = true;
      lock.unlock();
      scene.reset();
      lock.lock();
      busy_ = false;
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<std::unique_ptr<Scene>> scenes_;
  bool quit_ = false, busy_ = false;
  std::thread thread_;
};

// How soon a scene that failed is tried again: at once the first time, then
// after `first_delay`, twice that, ... up to a minute, so a scene that keeps
// failing (a broken file, a camera that errs at once) neither floods the
// log nor starves the loop. A scene that ran a minute before failing is
// tried again at once.
class RetryPacing {
 public:
  explicit RetryPacing(double first_delay) : first_delay_(first_delay) {}
  void started(double now) { started_at_ = now; }
  // A scene failed at `now`: the time to try it again.
  double after_failure(double now) {
    if (now - started_at_ >= kSettled) delay_ = 0.0;
    const double at = now + delay_;
    delay_ = delay_ == 0.0 ? first_delay_ : std::max(first_delay_, std::min(delay_ * 2.0, kLongest));
    return at;
  }

 private:
  static constexpr double kSettled = 60.0, kLongest = 60.0;
  double first_delay_;
  double delay_ = 0.0;
  double started_at_ = 0.0;
};

std::tm system_local_time() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  return local;
}

}  // namespace

InstallResult run_installation(const InstallOptions& options, const std::function<void(InstallFrame&)>& on_frame) {
  const InstallConfig& config = options.config;
  InstallResult result;
  if (config.scenes.empty()) return {2, "the installation has no scenes", 0, 0, 0, 0};
  live::log_timestamps(true);
  if (!config.log_file.empty())
    if (std::string error = live::log_to_file(config.log_file, config.log_max_bytes, config.log_keep); !error.empty())
      return {2, error, 0, 0, 0, 0};
  struct LogFileOff {
    ~LogFileOff() {
      live::log_to_file("", 0, 0);
      live::log_timestamps(false);
    }
  } log_file_off;

  render::WindowOptions window_options;
  window_options.width = config.width;
  window_options.height = config.height;
  window_options.fullscreen = config.fullscreen;
  window_options.monitor = config.monitor;
  window_options.title = "Cubism installation";
  OpenedContext opened = open_context(options.window, window_options);
  if (!opened.context) return {opened.status, opened.error, 0, 0, 0, 0};
  const std::unique_ptr<render::GlContext> context = std::move(opened.context);
  render::WindowContext* window = opened.window;
  GpuTools tools(options.shader_dir);
  // `shown`: the scenes' picture, held while none draws; `faded`: it under the schedule's fade.
  render::RenderTarget shown(config.width, config.height), faded(config.width, config.height);
  shown.clear();
  // What the watch reads of a scene's picture: it, scaled down to 160 wide.
  render::RenderTarget watched(160, std::max(16, config.height * 160 / config.width));
  std::unique_ptr<render::Output> output;
  if (window) output = std::make_unique<render::WindowOutput>(*window);
  else output = std::make_unique<render::NullOutput>();
  Watchdog watchdog(config.heartbeat);
  // Also to a v4l2loopback device, and recorded, as `live --v4l2-out` and `--record-output`.
  std::unique_ptr<render::V4l2Output> loopback;
  if (!config.v4l2_out.empty()) {
    loopback = std::make_unique<render::V4l2Output>(config.v4l2_out, capture::make_system_v4l2());
    if (std::string failed = loopback->open(config.width, config.height); !failed.empty())
      return {2, failed, 0, 0, 0, 0};
  }
  std::unique_ptr<render::OutputRecorder> recorder;
  if (!config.record.empty()) {
    recorder = std::make_unique<render::OutputRecorder>();
    if (std::string failed = recorder->open(config.record, config.width, config.height, config.fps); !failed.empty())
      return {2, failed, 0, 0, 0, 0};
  }
  OutputHealth health({config.absent_seconds, config.stuck_seconds, config.black_seconds, config.silent_seconds});
  const auto local_time = options.local_time ? options.local_time : std::function<std::tm()>(system_local_time);

  constexpr std::size_t kMostUnclosed = 8;
  // The playlist in output frames.
  const int n = static_cast<int>(config.scenes.size());
  std::vector<std::int64_t> duration(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    duration[static_cast<std::size_t>(i)] =
        std::max<std::int64_t>(1, std::llround(config.scenes[static_cast<std::size_t>(i)].duration * config.fps));
  const std::int64_t shortest = *std::min_element(duration.begin(), duration.end());
  const std::int64_t crossfade = std::clamp<std::int64_t>(std::llround(config.crossfade * config.fps), 0, shortest - 1);
  // Paced, a scene opens a second before its turn: its look-ahead fills meanwhile.
  const std::int64_t preroll = options.paced ? std::llround(config.fps) : 0;
  live::log_warning("installation: " + std::to_string(n) + " scenes, " + std::to_string(config.width) + "x" +
                    std::to_string(config.height) + " at " + std::to_string(static_cast<int>(config.fps)) + " fps, " +
                    (config.loop ? "looped" : "once") + (config.schedule.empty() ? "" : ", on a schedule") + ", " +
                    context->describe());

  SharedInputs inputs;  // outlives the scenes: its hubs are theirs
  std::unique_ptr<Scene> current, incoming;
  int current_index = 0;
  std::int64_t playlist_k = 0;   // frames since the playlist (re)started
  std::int64_t current_end = 0;  // the playlist frame the next scene's turn begins
  bool playing = false;          // the playlist has started (the schedule is open, or closing)
  double now = 0.0;  // the installation's clock: the wall clock's seconds paced, the frames' unpaced
  // Each scene's retries: when a failed one is tried again, and how soon.
  std::vector<double> retry_at(static_cast<std::size_t>(n), -1.0);
  std::vector<RetryPacing> pacing(static_cast<std::size_t>(n), RetryPacing(config.absent_seconds));
  auto retry_due = [&](int index) { return now >= retry_at[static_cast<std::size_t>(index)]; };
  // The scene after scene i; -1 after the last without loop, or when a loop has only the one scene (it runs on).
  auto next_index = [&](int i) { return i + 1 < n ? i + 1 : (config.loop && n > 1 ? 0 : -1); };
  // "scene 2", or "scene 2 (street)" where the config names it.
  auto label = [&](int index) {
    const std::string number = "scene " + std::to_string(index + 1);
    const std::string& name = config.scenes[static_cast<std::size_t>(index)].name;
    return name == number ? number : number + " (" + name + ")";
  };
  // Starts scene `index`; a failure is logged and retried by the caller.
  auto open_scene = [&](int index, const char* why) -> std::unique_ptr<Scene> {
    const SceneConfig& scene = config.scenes[static_cast<std::size_t>(index)];
    // A turn's start is news at -v; a restart always is.
    live::log(why == std::string_view("restarted") ? live::LogLevel::warning : live::LogLevel::info,
              std::string(why) + " " + label(index) + ": " + scene.input + ", " + scene.style +
                  (scene.preset.empty() ? "" : ", preset " + scene.preset));
    // A restart opens a shared input anew: what failed may be the input.
    const bool fresh = why == std::string_view("restarted");
    auto made = std::make_unique<Scene>(scene, config, options.paced, inputs, fresh);
    made->open();
    pacing[static_cast<std::size_t>(index)].started(now);
    return made;  // (one that cannot open says so through failure(), and is restarted as a failed one)
  };

  GpuPool gpu_pool(tools, config.width, config.height);
  SceneReaper reaper;
  // The picture presented last: a scene's own (no copy a frame), or `shown`
  // holding the last one of a scene since dropped.
  render::RenderTarget* last_shown = &shown;
  // A scene about to go: if its picture is the one shown, `shown` holds a copy.
  auto hold_picture_of = [&](Scene& scene) {
    if (scene.picture() != last_shown) return;
    scene.picture()->copy_to(shown);
    last_shown = &shown;
  };
  auto drop = [&](std::unique_ptr<Scene>& scene) {
    if (!scene) return;
    hold_picture_of(*scene);
    scene->release_gl(gpu_pool);
    reaper.take(std::move(scene));
  };
  // The same, destroyed here and now (its input closed when this returns, unless another scene shares it).
  auto drop_now = [&](std::unique_ptr<Scene>& scene) {
    if (!scene) return;
    hold_picture_of(*scene);
    scene->release_gl(gpu_pool);
    scene.reset();
  };

  // A scene that failed (`why`): dropped, its picture held, and started again
  // at once or, if it keeps failing, when its retry is due.
  auto restart = [&](std::unique_ptr<Scene>& scene, int index, const std::string& why) {
    ++result.restarts;
    const double at = pacing[static_cast<std::size_t>(index)].after_failure(now);
    retry_at[static_cast<std::size_t>(index)] = at;
    char when[48] = "";
    if (at > now) std::snprintf(when, sizeof when, " in %.1f s", at - now);
    live::log_error(label(index) + ": " + why + ": restarting" + when);
    // A camera it shares is opened anew by the restart: this scene lets go of it first.
    if (SharedInputs::shared(config.scenes[static_cast<std::size_t>(index)].input)) drop_now(scene);
    else drop(scene);
    if (at <= now) scene = open_scene(index, "restarted");
  };

  bool open = schedule_open(config.schedule, local_time());
  float master = open ? 1.0f : 0.0f;
  const Clock::time_point start = Clock::now();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / config.fps));
  Clock::time_point next_deadline = start + period, previous = start, next_schedule_check = start;
  double next_look = 0.0;
  bool drew_since_look = false;
  std::int64_t input_seen = -1;
  // The watch begins again on a scene (started, restarted, its turn, first ready).
  auto watch_from = [&](double at) {
    health.reset(at);
    drew_since_look = false;
    input_seen = -1;
    next_look = at;
  };
  bool quit = false;

  for (std::int64_t k = 0; !quit && (options.frames < 0 || k < options.frames); ++k) {
    if (window) {
      window->poll();
      for (int key : window->keys_pressed()) {
        const controllers::KeyAction action = controllers::action_for_key(key).action;
        if (action == controllers::KeyAction::quit) quit = true;
        if (action == controllers::KeyAction::toggle_fullscreen) window->set_fullscreen(!window->fullscreen());
      }
      if (window->should_close()) quit = true;
    }
    double elapsed = 1.0 / config.fps;
    if (options.paced) {
      std::this_thread::sleep_until(next_deadline);
      if (Clock::now() - next_deadline > period / 2) ++result.missed_deadlines;
      next_deadline = std::max(next_deadline + period, Clock::now() - period);
      elapsed = std::chrono::duration<double>(Clock::now() - previous).count();
      previous = Clock::now();
    }
    now = options.paced ? std::chrono::duration<double>(Clock::now() - start).count()
                        : static_cast<double>(k) / config.fps;
    if (!options.paced || Clock::now() >= next_schedule_check) {
      const bool was_open = open;
      open = schedule_open(config.schedule, local_time());
      if (open != was_open) live::log_warning(open ? "schedule: open, the show begins" : "schedule: closed, the show fades out");
      next_schedule_check = Clock::now() + std::chrono::seconds(1);
    }
    const float master_step = crossfade > 0 ? 1.0f / static_cast<float>(crossfade) : 1.0f;
    master = std::clamp(master + (open ? master_step : -master_step), 0.0f, 1.0f);

    if (open && !playing) {  // the playlist begins (again) from its first scene
      playing = true;
      playlist_k = 0;
      current_index = 0;
      current_end = duration[0];
      current = open_scene(0, "starting");
      ++result.scene_starts;
      watch_from(now);
    }
    if (!open && master <= 0.0f && playing) {  // closed and faded out: the scenes let go of their inputs
      playing = false;
      drop(current);
      drop(incoming);
      shown.clear();
    }

    // Scenes that cannot be closed (an input that hangs in the driver) pile
    // up: past a few, the installation stops for its supervisor to start
    // the process again (docs/cubism.service).
    if (reaper.waiting() > kMostUnclosed) {
      result.exit_code = 1;
      result.error = std::to_string(reaper.waiting()) + " scenes could not be closed (an input hangs): stopping";
      live::log_error(result.error);
      break;
    }
    InstallFrame report;
    report.k = k;
    if (playing) {
      // The turns: the next scene opens `preroll` frames before its turn and
      // fades in over `crossfade` frames from it; then it is the current one.
      const int upcoming = next_index(current_index);
      if (!config.loop && upcoming < 0 && playlist_k >= current_end) break;  // once through: the last turn is over
      if (upcoming >= 0 && !incoming && playlist_k >= current_end - preroll && retry_due(upcoming)) {
        incoming = open_scene(upcoming, "opening");
      }
      if (upcoming >= 0 && playlist_k >= current_end + crossfade) {  // the turn passes to the next scene
        drop(current);
        current = std::move(incoming);
        current_index = upcoming;
        current_end += duration[static_cast<std::size_t>(upcoming)];
        ++result.scene_starts;
        watch_from(now);
        // (a scene that could not start is tried again below, when its retry is due)
      }
      const bool fading = upcoming >= 0 && playlist_k >= current_end && crossfade > 0;
      // A scene whose input failed, or that could not start, is started again.
      for (std::unique_ptr<Scene>* scene : {&current, &incoming}) {
        const int index = scene == &current ? current_index : upcoming;
        if (index < 0 || (scene == &incoming && !*scene)) continue;
        if (*scene) {
          if (std::string failed = (*scene)->failure(); !failed.empty()) {
            restart(*scene, index, failed);
            if (scene == &current) watch_from(now);
          }
        } else if (scene == &current && retry_due(index)) {
          *scene = open_scene(index, "restarted");
          watch_from(now);
        }
      }
      const bool drew_current = current && current->ready(gpu_pool) && current->advance(elapsed);
      const bool drew_incoming = fading && incoming && incoming->ready(gpu_pool) && incoming->advance(elapsed);
      if (!fading && incoming && incoming->ready(gpu_pool)) incoming->keep_up();
      const float fade = fading ? static_cast<float>(playlist_k - current_end + 1) / static_cast<float>(crossfade + 1)
                                : 0.0f;
      if (drew_current && drew_incoming) tools.compositor.lay_over(*incoming->picture(), fade, *current->picture());
      if (drew_current) last_shown = current->picture();
      else if (drew_incoming) last_shown = incoming->picture();  // the outgoing one is gone: the incoming alone
      drew_since_look = drew_since_look || drew_current;
      report.scene = current_index;
      report.incoming = fading ? upcoming : -1;
      report.fade = fading && drew_incoming ? fade : 0.0f;

      // The watch, a few times a second, on the scene whose turn it is (not while it fades).
      // A scene still opening counts as one without a picture: an open that
      // hangs is restarted as an absent scene. Once open, its look-ahead
      // gets a fresh absent_seconds to fill.
      if (current && current->ready(gpu_pool) && current->take_just_ready()) watch_from(now);
      if (current && !fading && now >= next_look) {
        next_look = now + 0.25;
        const bool open_now = current->ready(gpu_pool);
        HealthSample sample;
        sample.now = now;
        sample.has_picture = open_now && drew_since_look;
        drew_since_look = false;
        const std::int64_t frames_in = open_now ? current->frames_in() : input_seen;
        sample.input_arrived = frames_in != input_seen;
        input_seen = frames_in;
        if (sample.has_picture) {
          // Read back small: the output's read back whole would stall the frame loop.
          current->picture()->copy_to(watched);
          const PictureSummary picture = summarise_picture(watched.read_back().rgb, 1);
          const PictureSummary input = current->input_summary();
          sample.picture_checksum = picture.checksum;
          sample.picture_luma = picture.luma;
          sample.input_checksum = input.checksum;
          sample.input_luma = input.luma;
          sample.master_on = current->master_on();
        }
        if (const HealthVerdict verdict = health.look(sample); verdict != HealthVerdict::fine) {
          restart(current, current_index, health.describe(verdict));
          watch_from(now);
        }
      }
      ++playlist_k;
    }
    render::RenderTarget* picture = last_shown;
    if (master < 1.0f) {
      faded.clear();
      tools.compositor.lay_over(*last_shown, master, faded);
      picture = &faded;
    }
    output->present(*picture);
    if (recorder) recorder->offer(picture->read_back());  // never waits: dropped and counted
    if (loopback) loopback->write(picture->read_back());
    if (!window && options.paced) glFinish();  // headless, paced: the frame is done when presented; unpaced, the GL queue runs on
    watchdog.presented(result.frames_out + 1);
    if (std::string failed = watchdog.take_error(); !failed.empty()) live::log_error(failed);
    ++result.frames_out;
    report.master = master;
    report.picture = picture;
    if (on_frame) {
      on_frame(report);
      if (report.quit) quit = true;
    }
  }
  if (recorder) {
    const std::int64_t dropped = recorder->dropped();
    if (std::string failed = recorder->finish(); !failed.empty()) live::log_error(failed);
    result.recorded = recorder->written();
    result.record_dropped = dropped;
    live::log_warning("recorded " + std::to_string(recorder->written()) + " frames to " + config.record + " (" +
                      std::to_string(dropped) + " dropped)");
  }
  if (loopback) {
    result.v4l2_written = loopback->written();
    result.v4l2_dropped = loopback->dropped();
  }
  if (loopback)
    live::log_warning("wrote " + std::to_string(loopback->written()) + " frames to " + config.v4l2_out + " (" +
                      std::to_string(loopback->dropped()) + " dropped)");
  live::log_warning("installation: stopped after " + std::to_string(result.frames_out) + " frames, " +
                    std::to_string(result.scene_starts) + " scene turns, " + std::to_string(result.restarts) +
                    " restarts, " + std::to_string(result.missed_deadlines) + " missed deadlines");
  return result;
}

}  // namespace cubism::app
