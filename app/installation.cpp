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
#include "app/output_mapping.hpp"
#include "app/frame_loop.hpp"
#include "app/pipeline.hpp"
#include "app/show_outputs.hpp"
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
  explicit GpuPool(GpuTools& tools) : tools_(tools) {}

  // One whose ring fits frames of width x height, `layers` deep, and whose
  // picture is picture_width x picture_height (the output fitted to the
  // input's aspect), if there is; else a new one.
  std::unique_ptr<Gpu> take(int width, int height, int layers, int picture_width, int picture_height) {
    for (auto it = kept_.begin(); it != kept_.end(); ++it) {
      const render::FrameRing& ring = (*it)->ring;
      if (ring.width() == width && ring.height() == height && ring.layers() == layers &&
          (*it)->target.width() == picture_width && (*it)->target.height() == picture_height) {
        std::unique_ptr<Gpu> gpu = std::move(*it);
        kept_.erase(it);
        gpu->reset();
        return gpu;
      }
    }
    return std::make_unique<Gpu>(tools_, picture_width, picture_height);
  }
  void give(std::unique_ptr<Gpu> gpu) {
    if (gpu->ring.texture() == 0) return;  // never drew: nothing worth keeping
    if (kept_.size() >= kKept) kept_.erase(kept_.begin());  // the oldest goes
    kept_.push_back(std::move(gpu));
  }

 private:
  static constexpr std::size_t kKept = 4;
  GpuTools& tools_;
  std::vector<std::unique_ptr<Gpu>> kept_;
};

// A scene's clock in an installation: paced, the live clock (the scene's
// engine runs on its threads); unpaced, render's, the scene stepped frame
// for frame with its input. It presents nothing itself: the installation
// lays the scenes' pictures over each other and presents that.
class TurnDriver final : public ShowDriver {
 public:
  TurnDriver(Scene& scene, const InstallConfig& install, bool paced)
      : scene_(scene), engine_(scene.engine()), paced_(paced) {
    const double input_fps = scene.prepared().info.fps;
    if (paced) live_clock_.emplace(install.lookahead, install.past, input_fps);
    else render_clock_.emplace(input_fps, install.fps, install.lookahead);
  }
  // The seconds since the frame before, for the live clock.
  void set_elapsed(double seconds) { elapsed_ = seconds; }

  bool before_frame(std::int64_t) override { return true; }
  FrameTime time_of(std::int64_t) override {
    std::optional<double> t;
    std::int64_t now_ns = 0;
    // Paced: the newest frame the styles took (live's clock); unpaced, the
    // same after the step (nothing else stores).
    const std::int64_t newest = paced_ ? engine_.newest_ingested() : engine_.cube().newest();
    if (paced_) {
      const std::int64_t last = engine_.ended() ? engine_.last_frame() : -1;
      t = live_clock_->next(newest, elapsed_, last);
      now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    } else {
      const double at = render_clock_->time_of(k_++);
      engine_.step_until(render_clock_->ingest_target(at, engine_.last_frame()));
      if (!engine_.ended()) t = at;
      now_ns = static_cast<std::int64_t>(at / scene_.prepared().info.fps * 1e9);  // render's clock: t at the input's rate
    }
    const std::int64_t upto = paced_ ? newest : engine_.cube().newest();
    if (!t || upto < 0) return {FrameTime::Kind::wait, 0.0, 0, 0.0, upto};
    return {FrameTime::Kind::show, *t, now_ns, scene_.controls().router().tempo().beats_at(now_ns), upto};
  }
  Failure present(std::int64_t, const FrameTime&) override { return {}; }
  bool presented(std::int64_t, const FrameTime&) override {
    drew_ = true;
    return true;
  }
  // Whether the frame run last drew a picture (else the scene had no time to show).
  bool take_drew() { return std::exchange(drew_, false); }

 private:
  Scene& scene_;
  live::Engine& engine_;
  bool paced_;
  std::optional<live::LiveClock> live_clock_;
  std::optional<live::RenderClock> render_clock_;
  double elapsed_ = 0.0;
  std::int64_t k_ = 0;
  bool drew_ = false;
};

// One scene of the playlist running: a Scene (its input, styles, controls
// (its preset and `set`), engine, cube on the GPU and picture), opened when
// its turn nears, dropped when its turn (and the crossfade out of it) ends
// or it is restarted.
class PlaylistScene {
 public:
  // `fresh_input`: a shared input is opened anew, not joined (a restart).
  PlaylistScene(const SceneConfig& config, const InstallConfig& install, bool paced, SharedInputs& inputs,
                bool fresh_input)
      : config_(config), install_(install), paced_(paced), inputs_(inputs), fresh_input_(fresh_input) {}
  ~PlaylistScene() {
    if (opening_.valid()) opening_.wait();
  }
  PlaylistScene(const PlaylistScene&) = delete;
  PlaylistScene& operator=(const PlaylistScene&) = delete;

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
    if (driver_) return true;
    if (opening_.valid()) {
      if (opening_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
      error_ = opening_.get();
    }
    if (!error_.empty()) return false;
    const Prepared& p = scene_->prepared();
    scene_->attach_gpu(pool.take(p.info.width, p.info.height, static_cast<int>(scene_->engine().cube().capacity()),
                                 p.picture_width, p.picture_height));
    driver_ = std::make_unique<TurnDriver>(*scene_, install_, paced_);
    just_ready_ = true;
    return true;
  }

  // One output frame, `elapsed` seconds after the last: the frame loop's
  // steps, into picture(), if the scene has a time to show. Returns whether it drew.
  bool advance(double elapsed) {
    driver_->set_elapsed(elapsed);
    Failure unused;
    run_frame(*scene_, *driver_, paced_, k_++, unused);
    return driver_->take_drew();
  }

  // True once, the first time after ready() has become true.
  bool take_just_ready() { return std::exchange(just_ready_, false); }

  // Paced, before its turn: uploads the frames that arrived, so the first
  // frame it draws does not upload its whole look-ahead at once.
  void keep_up() {
    if (driver_ && paced_) scene_->upload(true);
  }

  // GL thread: hands the GL side back to `pool`, so the rest may be destroyed on any thread.
  void release_gl(GpuPool& pool) {
    driver_.reset();
    if (scene_ && scene_->attached()) pool.give(scene_->detach_gpu());
  }

  // The picture drawn last; nullptr until ready().
  render::RenderTarget* picture() { return scene_ && scene_->attached() ? &scene_->picture() : nullptr; }
  // Why the scene could not open, or why its input stopped (a file loops,
  // so any end is a failure); empty while it opens or runs.
  std::string failure() const {
    if (opening_.valid()) return {};
    if (!error_.empty()) return error_;
    const live::Engine& engine = scene_->engine();
    if (!engine.ended()) return {};
    return engine.error().empty() ? "the input ended" : engine.error();
  }
  std::int64_t frames_in() const { return scene_->engine().frames_in(); }
  // The newest input frame, as the watch reads it.
  PictureSummary input_summary() const {
    const live::VideoCube& cube = scene_->engine().cube();
    const capture::Frame frame = cube.frame(cube.newest());
    if (!frame.valid()) return {};
    return summarise_picture(frame.pixels->rgb);
  }
  bool master_on() const {
    const Prepared& p = scene_->prepared();
    return p.mix_ids.master < 0 || scene_->snapshot().real(p.mix_ids.master) > 0.0f;
  }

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
    options.lookahead = install_.lookahead;
    options.past = install_.past;
    options.grow_past = false;  // unattended: its cubes hold what the config says (the controls' travel fits it)
    options.width = install_.width;
    options.height = install_.height;
    options.fit = install_.fit;  // its picture fitted to its input's aspect, shown in the middle of the output
    options.fps = install_.fps;
    options.seed = install_.seed;
    options.presets_folder = install_.presets_folder;
    options.loop = true;  // a file plays round for as long as its turn lasts
    SceneOrFailure made = make_configured_scene(config_, options, paced_, inputs_, fresh_input_);
    if (made.failure) return made.failure.message;
    scene_ = std::move(made.scene);
    for (const std::string& peer : install_.peers)  // [controls] peers: its control changes go there too
      if (std::string error = scene_->controls().add_osc_forward(peer, "controls.peers"); !error.empty()) return error;
    if (!install_.peers.empty()) scene_->controls().forward_styles_at_start();  // its turn: the peers switch to its style
    if (paced_) scene_->start();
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
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<TurnDriver> driver_;  // once ready: the scene's clock
  std::int64_t k_ = 0;
  std::future<std::string> opening_;  // paced: the thread opening the scene, until ready() takes its word
};

// Destroys the scenes handed to it on a thread of its own: stopping a
// scene's engine waits for its capture thread (up to a frame of its input),
// and freeing its styles and cube takes more, which the frame loop cannot
// spare. The scenes come without their GL side (PlaylistScene::release_gl).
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

  void take(std::unique_ptr<PlaylistScene> scene) {
    {
      std::lock_guard lock(mutex_);
      scenes_.push_back(std::move(scene));
    }
    wake_.notify_one();
  }

  // Whether the scene being closed has taken longer than `limit` (an input
  // that hangs in its driver), as against closes that are only slow (a
  // loaded machine).
  bool stuck(std::chrono::steady_clock::duration limit) {
    std::lock_guard lock(mutex_);
    return busy_ && std::chrono::steady_clock::now() - busy_since_ > limit;
  }

  // Waits until at most `count` scenes wait, or one close is stuck past
  // `limit`; true in the first case.
  bool wait_until_at_most(std::size_t count, std::chrono::steady_clock::duration limit) {
    std::unique_lock lock(mutex_);
    while (scenes_.size() + (busy_ ? 1 : 0) > count) {
      if (busy_ && std::chrono::steady_clock::now() - busy_since_ > limit) return false;
      closed_.wait_for(lock, std::chrono::milliseconds(100));
    }
    return true;
  }

 private:
  void run() {
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return quit_ || !scenes_.empty(); });
      if (scenes_.empty()) return;  // quit, and nothing left
      std::unique_ptr<PlaylistScene> scene = std::move(scenes_.back());
      scenes_.pop_back();
      busy_ = true;
      busy_since_ = std::chrono::steady_clock::now();
      lock.unlock();
      scene.reset();
      lock.lock();
      busy_ = false;
      closed_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, closed_;
  std::chrono::steady_clock::time_point busy_since_;
  std::vector<std::unique_ptr<PlaylistScene>> scenes_;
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

// The installation's run: its one GL context and outputs, the playlist's
// two scenes (the one whose turn it is and the one fading in), the schedule,
// the watch. Each frame is the steps of frame(), in order.
class Installation {
 public:
  Installation(const InstallOptions& options, const std::function<void(InstallFrame&)>& on_frame)
      : options_(options),
        config_(options.config),
        on_frame_(on_frame),
        health_({config_.absent_seconds, config_.stuck_seconds, config_.black_seconds, config_.silent_seconds}),
        local_time_(options.local_time ? options.local_time : std::function<std::tm()>(system_local_time)),
        pacer_(config_.fps),
        watchdog_(config_.heartbeat) {}

  // Before the first frame: the GL context, the pictures, the outputs, the
  // playlist in frames. A failure here is the installation's status.
  Failure open();
  // Every frame until the end (quit, once through, the frame count) or a failure.
  InstallResult run();

 private:
  int scene_count() const { return static_cast<int>(config_.scenes.size()); }
  const SceneConfig& scene_config(int index) const { return config_.scenes[static_cast<std::size_t>(index)]; }
  // The scene after scene i; -1 after the last without loop, or when a loop has only the one scene (it runs on).
  int next_index(int i) const { return i + 1 < scene_count() ? i + 1 : (config_.loop && scene_count() > 1 ? 0 : -1); }
  bool retry_due(int index) const { return now_ >= retry_at_[static_cast<std::size_t>(index)]; }
  // "scene 2", or "scene 2 (street)" where the config names it.
  std::string label(int index) const;

  // The steps of a frame. False: the show is over.
  bool frame(std::int64_t k);
  void poll_window();
  void follow_schedule();
  void take_turns();
  void restart_failed();
  void draw_scenes(InstallFrame& report);
  // `picture` itself where it is of the output's size, else `frame` with it in the middle.
  render::RenderTarget* framed(render::RenderTarget& picture, render::RenderTarget& frame) const;
  void watch();
  void present(std::int64_t k, InstallFrame& report);

  std::unique_ptr<PlaylistScene> open_scene(int index, const char* why);
  // A scene that failed (`why`): dropped, its picture held, and started again at once or when its retry is due.
  void restart(std::unique_ptr<PlaylistScene>& scene, int index, const std::string& why);
  // A scene about to go: if its picture is the one shown, `shown_` holds a copy.
  void hold_picture_of(PlaylistScene& scene);
  // Dropped: destroyed on the reaper's thread, or here and now (its input closed when this returns, unless shared).
  void drop(std::unique_ptr<PlaylistScene>& scene);
  void drop_now(std::unique_ptr<PlaylistScene>& scene);
  // The watch begins again on a scene (started, restarted, its turn, first ready).
  void watch_from(double at);

  static constexpr std::size_t kMostUnclosed = 8;
  static constexpr std::chrono::seconds kHangingClose{10};

  const InstallOptions& options_;
  const InstallConfig& config_;
  const std::function<void(InstallFrame&)>& on_frame_;
  InstallResult result_;
  OutputHealth health_;
  std::function<std::tm()> local_time_;
  FramePacer pacer_;
  Watchdog watchdog_;

  // GL thread, in this order: made first, destroyed last.
  std::unique_ptr<render::GlContext> context_;
  render::WindowContext* window_ = nullptr;
  std::unique_ptr<GpuTools> tools_;
  OutputMapping mapping_;  // [output] mapping: the last pass before the outputs (after tools_: its shaders)
  // `shown_`: the scenes' picture, held while none draws; `faded_`: it under the schedule's fade.
  std::unique_ptr<render::RenderTarget> shown_, faded_;
  // The current and the incoming scene's picture in the middle of the
  // output, where it is of another size (its input's aspect, fitted).
  std::unique_ptr<render::RenderTarget> current_framed_, incoming_framed_;
  ShowOutputs outputs_{render::OutputPolicy::live};
  render::WatchOutput* watch_output_ = nullptr;
  PictureSummary look_;          // the watch's latest picture of the current scene
  bool look_arrived_ = false;    // since the watch began on it
  std::unique_ptr<GpuPool> gpu_pool_;
  SharedInputs inputs_;  // outlives the scenes: its hubs are theirs
  std::unique_ptr<PlaylistScene> current_, incoming_;
  SceneReaper reaper_;   // destroyed first: the scenes handed to it go before the rest

  // The playlist in output frames.
  std::vector<std::int64_t> duration_;
  std::int64_t crossfade_ = 0, preroll_ = 0;
  int current_index_ = 0, upcoming_ = -1;
  std::int64_t playlist_k_ = 0;   // frames since the playlist (re)started
  std::int64_t current_end_ = 0;  // the playlist frame the next scene's turn begins
  bool playing_ = false;          // the playlist has started (the schedule is open, or closing)
  bool fading_ = false;           // the incoming scene fades in this frame
  bool open_ = false;             // the schedule is open
  float master_ = 1.0f;
  bool quit_ = false;
  double now_ = 0.0, elapsed_ = 0.0;  // the installation's clock: the wall clock's seconds paced, the frames' unpaced
  // Each scene's retries: when a failed one is tried again, and how soon.
  std::vector<double> retry_at_;
  std::vector<RetryPacing> retry_pacing_;
  render::RenderTarget* last_shown_ = nullptr;  // a scene's own picture (no copy a frame), or shown_
  Clock::time_point start_ = Clock::now(), next_schedule_check_ = Clock::now();
  double next_look_ = 0.0;
  bool drew_since_look_ = false;
  std::int64_t input_seen_ = -1;
};

std::string Installation::label(int index) const {
  const std::string number = "scene " + std::to_string(index + 1);
  const std::string& name = scene_config(index).name;
  return name == number ? number : number + " (" + name + ")";
}

Failure Installation::open() {
  if (Failure failure = mapping_.open(config_.mapping, "output.mapping")) return failure;
  render::WindowOptions window_options;
  window_options.width = config_.width;
  window_options.height = config_.height;
  window_options.fullscreen = config_.fullscreen;
  window_options.monitor = config_.monitor;
  window_options.title = "Cubism installation";
  OpenedContext opened = open_context(options_.window, window_options);
  if (!opened.context) return opened.failure;
  context_ = std::move(opened.context);
  window_ = opened.window;
  tools_ = std::make_unique<GpuTools>(options_.shader_dir);
  mapping_.attach(*tools_, config_.width, config_.height);
  shown_ = std::make_unique<render::RenderTarget>(config_.width, config_.height);
  faded_ = std::make_unique<render::RenderTarget>(config_.width, config_.height);
  shown_->clear();
  last_shown_ = shown_.get();
  gpu_pool_ = std::make_unique<GpuPool>(*tools_);
  // A scene of another aspect than the output's is drawn at its own (fitted) size and placed in one of these.
  current_framed_ = std::make_unique<render::RenderTarget>(config_.width, config_.height);
  incoming_framed_ = std::make_unique<render::RenderTarget>(config_.width, config_.height);
  if (window_) outputs_.show_in(*window_);
  // Also to a v4l2loopback device, and recorded, as `live --v4l2-out` and `--record-output`.
  if (!config_.v4l2_out.empty()) outputs_.loop_back(config_.v4l2_out);
  if (!config_.record.empty()) outputs_.record(config_.record);
  if (!config_.stream.empty()) outputs_.stream(config_.stream);  // and sent, as `live --stream-out`
  // The watch reads the current scene's picture small, four times a second,
  // without waiting for it: the picture arrives a frame or two later.
  watch_output_ = &outputs_.watch(160, 4.0, [this](std::int64_t, const capture::PixelBuffer& picture) {
    look_ = summarise_picture(picture.rgb, 1);
    look_arrived_ = true;
  });
  if (Failure failure = outputs_.begin(config_.width, config_.height, config_.fps)) return failure;

  const int n = scene_count();
  for (int i = 0; i < n; ++i)
    duration_.push_back(std::max<std::int64_t>(1, std::llround(scene_config(i).duration * config_.fps)));
  const std::int64_t shortest = *std::min_element(duration_.begin(), duration_.end());
  crossfade_ = std::clamp<std::int64_t>(std::llround(config_.crossfade * config_.fps), 0, shortest - 1);
  // Paced, a scene opens a second before its turn: its look-ahead fills meanwhile.
  preroll_ = options_.paced ? std::llround(config_.fps) : 0;
  retry_at_.assign(static_cast<std::size_t>(n), -1.0);
  retry_pacing_.assign(static_cast<std::size_t>(n), RetryPacing(config_.absent_seconds));
  const std::tm local = local_time_();
  open_ = schedule_open(config_.schedule, local);
  master_ = open_ ? 1.0f : 0.0f;
  // Started outside its hours, the show is black until they begin: the line says until when.
  const std::string schedule =
      config_.schedule.empty() ? "" : ", on a schedule (" + describe_schedule(config_.schedule, local) + ")";
  live::log_warning("installation: " + std::to_string(n) + " scenes, " + std::to_string(config_.width) + "x" +
                    std::to_string(config_.height) + " at " + std::to_string(static_cast<int>(config_.fps)) + " fps, " +
                    (config_.loop ? "looped" : "once") + schedule + ", " + context_->describe());
  start_ = next_schedule_check_ = Clock::now();
  return {};
}

InstallResult Installation::run() {
  std::int64_t unsaid = 0;
  Clock::time_point next_said{};
  for (std::int64_t k = 0; !quit_ && (options_.frames < 0 || k < options_.frames); ++k) {
    try {
      if (!frame(k)) break;
    } catch (const std::exception& e) {  // one clear line, at most a second; the last picture holds
      if (Clock::now() >= next_said) {
        live::log_error("frame " + std::to_string(k) + ": " + e.what() + " (the show goes on" +
                        (unsaid > 0 ? "; " + std::to_string(unsaid) + " more since)" : ")"));
        next_said = Clock::now() + std::chrono::seconds(1);
        unsaid = 0;
      } else {
        ++unsaid;
      }
    }
  }
  outputs_.finish();
  const OutputCounts counts = outputs_.counts();
  result_.recorded = counts.recorded;
  result_.record_dropped = counts.record_dropped;
  result_.v4l2_written = counts.v4l2_written;
  result_.v4l2_dropped = counts.v4l2_dropped;
  result_.missed_deadlines = pacer_.missed();
  live::log_warning("installation: stopped after " + std::to_string(result_.frames_out) + " frames, " +
                    std::to_string(result_.scene_starts) + " scene turns, " + std::to_string(result_.restarts) +
                    " restarts, " + std::to_string(result_.missed_deadlines) + " missed deadlines");
  return result_;
}

bool Installation::frame(std::int64_t k) {
  poll_window();
  elapsed_ = options_.paced ? pacer_.wait() : 1.0 / config_.fps;
  now_ = options_.paced ? std::chrono::duration<double>(Clock::now() - start_).count()
                        : static_cast<double>(k) / config_.fps;
  follow_schedule();
  // Scenes that cannot be closed (an input that hangs in the driver) pile
  // up: past a few, with one close taking longer than kHangingClose, the
  // installation stops for its supervisor to start the process again
  // (docs/cubism.service). Closes that are only slow (a loaded machine) are
  // waited for when unpaced (so they cannot pile up without end); paced,
  // the show goes on while they finish.
  const bool piled_up = reaper_.waiting() > kMostUnclosed;
  const bool hangs = piled_up && (options_.paced ? reaper_.stuck(kHangingClose)
                                                 : !reaper_.wait_until_at_most(kMostUnclosed, kHangingClose));
  if (hangs) {
    result_.exit_code = 1;
    result_.error = std::to_string(reaper_.waiting()) + " scenes could not be closed (an input hangs): stopping";
    live::log_error(result_.error);
    return false;
  }
  InstallFrame report;
  report.k = k;
  if (playing_) {
    upcoming_ = next_index(current_index_);
    if (!config_.loop && upcoming_ < 0 && playlist_k_ >= current_end_) return false;  // once through: the last turn is over
    take_turns();
    restart_failed();
    draw_scenes(report);
    watch();
    ++playlist_k_;
  }
  present(k, report);
  return true;
}

void Installation::poll_window() {
  if (!window_) return;
  window_->poll();
  for (int key : window_->keys_pressed()) {
    const controllers::KeyAction action = controllers::action_for_key(key).action;
    if (action == controllers::KeyAction::quit) quit_ = true;
    if (action == controllers::KeyAction::toggle_fullscreen) window_->set_fullscreen(!window_->fullscreen());
  }
  if (window_->should_close()) quit_ = true;
}

// The schedule's window, its fade, and the playlist begun or closed with it.
void Installation::follow_schedule() {
  if (!options_.paced || Clock::now() >= next_schedule_check_) {
    const bool was_open = open_;
    const std::tm local = local_time_();
    open_ = schedule_open(config_.schedule, local);
    // Each change says when the next one comes ("closed until 2026-12-26 10:00").
    if (open_ != was_open)
      live::log_warning("schedule: " + describe_schedule(config_.schedule, local) +
                        (open_ ? ": the show begins" : ": the show fades out"));
    next_schedule_check_ = Clock::now() + std::chrono::seconds(1);
  }
  const float master_step = crossfade_ > 0 ? 1.0f / static_cast<float>(crossfade_) : 1.0f;
  master_ = std::clamp(master_ + (open_ ? master_step : -master_step), 0.0f, 1.0f);
  if (open_ && !playing_) {  // the playlist begins (again) from its first scene
    playing_ = true;
    playlist_k_ = 0;
    current_index_ = 0;
    current_end_ = duration_[0];
    current_ = open_scene(0, "starting");
    ++result_.scene_starts;
    watch_from(now_);
  }
  if (!open_ && master_ <= 0.0f && playing_) {  // closed and faded out: the scenes let go of their inputs
    playing_ = false;
    drop(current_);
    drop(incoming_);
    shown_->clear();
  }
}

// The turns: the next scene opens `preroll_` frames before its turn and
// fades in over `crossfade_` frames from it; then it is the current one.
void Installation::take_turns() {
  if (upcoming_ >= 0 && !incoming_ && playlist_k_ >= current_end_ - preroll_ && retry_due(upcoming_))
    incoming_ = open_scene(upcoming_, "opening");
  if (upcoming_ >= 0 && playlist_k_ >= current_end_ + crossfade_) {  // the turn passes to the next scene
    drop(current_);
    current_ = std::move(incoming_);
    current_index_ = upcoming_;
    current_end_ += duration_[static_cast<std::size_t>(upcoming_)];
    ++result_.scene_starts;
    watch_from(now_);
    upcoming_ = next_index(current_index_);
    // (a scene that could not start is tried again below, when its retry is due)
  }
  fading_ = upcoming_ >= 0 && playlist_k_ >= current_end_ && crossfade_ > 0;
}

// A scene whose input failed, or that could not start, is started again.
void Installation::restart_failed() {
  for (std::unique_ptr<PlaylistScene>* scene : {&current_, &incoming_}) {
    const int index = scene == &current_ ? current_index_ : upcoming_;
    if (index < 0 || (scene == &incoming_ && !*scene)) continue;
    if (*scene) {
      if (std::string failed = (*scene)->failure(); !failed.empty()) {
        restart(*scene, index, failed);
        if (scene == &current_) watch_from(now_);
      }
    } else if (scene == &current_ && retry_due(index)) {
      *scene = open_scene(index, "restarted");
      watch_from(now_);
    }
  }
}

void Installation::draw_scenes(InstallFrame& report) {
  GpuPool& pool = *gpu_pool_;
  const bool drew_current = current_ && current_->ready(pool) && current_->advance(elapsed_);
  const bool drew_incoming = fading_ && incoming_ && incoming_->ready(pool) && incoming_->advance(elapsed_);
  if (!fading_ && incoming_ && incoming_->ready(pool)) incoming_->keep_up();
  const float fade = fading_ ? static_cast<float>(playlist_k_ - current_end_ + 1) / static_cast<float>(crossfade_ + 1)
                             : 0.0f;
  render::RenderTarget* current = drew_current ? framed(*current_->picture(), *current_framed_) : nullptr;
  render::RenderTarget* incoming = drew_incoming ? framed(*incoming_->picture(), *incoming_framed_) : nullptr;
  if (current && incoming) tools_->compositor.lay_over(*incoming, fade, *current);
  if (current) last_shown_ = current;
  else if (incoming) last_shown_ = incoming;  // the outgoing one is gone: the incoming alone
  drew_since_look_ = drew_since_look_ || drew_current;
  report.scene = current_index_;
  report.incoming = fading_ ? upcoming_ : -1;
  report.fade = fading_ && drew_incoming ? fade : 0.0f;
}

render::RenderTarget* Installation::framed(render::RenderTarget& picture, render::RenderTarget& frame) const {
  if (picture.width() == config_.width && picture.height() == config_.height) return &picture;
  picture.copy_centred_to(frame);
  return &frame;
}

// The watch, a few times a second, on the scene whose turn it is (not while
// it fades). A scene still opening counts as one without a picture: an open
// that hangs is restarted as an absent scene. Once open, its look-ahead
// gets a fresh absent_seconds to fill.
void Installation::watch() {
  GpuPool& pool = *gpu_pool_;
  if (current_ && current_->ready(pool) && current_->take_just_ready()) watch_from(now_);
  if (!current_ || fading_ || now_ < next_look_) return;
  next_look_ = now_ + 0.25;
  const bool open_now = current_->ready(pool);
  HealthSample sample;
  sample.now = now_;
  sample.has_picture = open_now && drew_since_look_;
  drew_since_look_ = false;
  const std::int64_t frames_in = open_now ? current_->frames_in() : input_seen_;
  sample.input_arrived = frames_in != input_seen_;
  input_seen_ = frames_in;
  sample.has_picture = sample.has_picture && look_arrived_;
  if (sample.has_picture) {
    const PictureSummary input = current_->input_summary();
    sample.picture_checksum = look_.checksum;
    sample.picture_luma = look_.luma;
    sample.input_checksum = input.checksum;
    sample.input_luma = input.luma;
    sample.master_on = current_->master_on();
  }
  if (const HealthVerdict verdict = health_.look(sample); verdict != HealthVerdict::fine) {
    restart(current_, current_index_, health_.describe(verdict));
    watch_from(now_);
  }
}

void Installation::present(std::int64_t k, InstallFrame& report) {
  render::RenderTarget* picture = last_shown_;
  if (master_ < 1.0f) {
    faded_->clear();
    tools_->compositor.lay_over(*last_shown_, master_, *faded_);
    picture = faded_.get();
  }
  // The watch looks at the current scene's own picture, not the crossfade, and not while it fades.
  const bool watching = playing_ && current_ && !fading_ && current_->picture();
  watch_output_->set_paused(!watching);
  if (watching) watch_output_->set_source(current_->picture());
  mapping_.reload_if_changed();  // [output] mapping: what its watcher read again, if the file changed
  picture = &mapping_.apply(*picture);  // (the watch has the scene's own picture, unmapped)
  if (Failure failure = outputs_.present(*picture)) live::log_error(failure.message + " (the show goes on)");
  watchdog_.presented(result_.frames_out + 1);
  if (std::string failed = watchdog_.take_error(); !failed.empty()) live::log_error(failed);
  ++result_.frames_out;
  report.k = k;
  report.master = master_;
  report.picture = picture;
  if (on_frame_) {
    on_frame_(report);
    if (report.quit) quit_ = true;
  }
}

std::unique_ptr<PlaylistScene> Installation::open_scene(int index, const char* why) {
  const SceneConfig& scene = scene_config(index);
  // A turn's start is news at -v; a restart always is.
  const bool restarted = why == std::string_view("restarted");
  live::log(restarted ? live::LogLevel::warning : live::LogLevel::info,
            std::string(why) + " " + label(index) + ": " + scene.input + ", " + scene.style +
                (scene.preset.empty() ? "" : ", preset " + scene.preset));
  // A restart opens a shared input anew: what failed may be the input.
  auto made = std::make_unique<PlaylistScene>(scene, config_, options_.paced, inputs_, restarted);
  made->open();
  retry_pacing_[static_cast<std::size_t>(index)].started(now_);
  return made;  // (one that cannot open says so through failure(), and is restarted as a failed one)
}

void Installation::restart(std::unique_ptr<PlaylistScene>& scene, int index, const std::string& why) {
  ++result_.restarts;
  const double at = retry_pacing_[static_cast<std::size_t>(index)].after_failure(now_);
  retry_at_[static_cast<std::size_t>(index)] = at;
  char when[48] = "";
  if (at > now_) std::snprintf(when, sizeof when, " in %.1f s", at - now_);
  live::log_error(label(index) + ": " + why + ": restarting" + when);
  // A camera it shares is opened anew by the restart: this scene lets go of it first.
  if (SharedInputs::shared(scene_config(index).input)) drop_now(scene);
  else drop(scene);
  if (at <= now_) scene = open_scene(index, "restarted");
}

void Installation::hold_picture_of(PlaylistScene& scene) {
  if (scene.picture() != last_shown_) return;
  scene.picture()->copy_to(*shown_);
  last_shown_ = shown_.get();
}

void Installation::drop(std::unique_ptr<PlaylistScene>& scene) {
  if (!scene) return;
  hold_picture_of(*scene);
  scene->release_gl(*gpu_pool_);
  reaper_.take(std::move(scene));
}

void Installation::drop_now(std::unique_ptr<PlaylistScene>& scene) {
  if (!scene) return;
  hold_picture_of(*scene);
  scene->release_gl(*gpu_pool_);
  scene.reset();
}

void Installation::watch_from(double at) {
  health_.reset(at);
  look_arrived_ = false;
  drew_since_look_ = false;
  input_seen_ = -1;
  next_look_ = at;
}

// The log's settings for the length of a run: timestamps, and the file if the config names one.
class InstallationLog {
 public:
  explicit InstallationLog(const InstallConfig& config) {
    live::log_timestamps(true);
    if (!config.log_file.empty()) error_ = live::log_to_file(config.log_file, config.log_max_bytes, config.log_keep);
  }
  ~InstallationLog() {
    live::log_to_file("", 0, 0);
    live::log_timestamps(false);
  }
  InstallationLog(const InstallationLog&) = delete;
  InstallationLog& operator=(const InstallationLog&) = delete;
  const std::string& error() const { return error_; }

 private:
  std::string error_;
};

}  // namespace

InstallResult run_installation(const InstallOptions& options, const std::function<void(InstallFrame&)>& on_frame) {
  if (options.config.scenes.empty()) return {2, "the installation has no scenes", 0, 0, 0, 0};
  if (std::string e = check_install_numbers(options.config); !e.empty()) return {2, e, 0, 0, 0, 0};
  const InstallationLog log(options.config);
  if (!log.error().empty()) return {2, log.error(), 0, 0, 0, 0};
  Installation installation(options, on_frame);
  if (Failure failure = installation.open()) return {failure.exit_status(), failure.message, 0, 0, 0, 0};
  return installation.run();
}

}  // namespace cubism::app
