// A scene: one input's pipeline to a picture. Its validated run (the
// styles of both layers and their parameters), its controls, its engine
// (the cube and the analysis), its cube on the GPU and the mixer that draws
// its picture. The unit every frame loop drives: `live` and `render` one
// scene, an installation a playlist of them.
//
// A frame of a scene is these steps, in this order, on the GL thread:
//   hold_overlay_frame(t) -> upload -> take_controls(t) -> begin_frame -> slice(t) -> draw() -> picture()
// Each is written once, here; the frame loops differ only in their clock,
// their window and what chooses the next scene.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>

#include "app/controls.hpp"
#include "app/failure.hpp"
#include "app/install_config.hpp"
#include "app/pipeline.hpp"
#include "capture/shared_source.hpp"

namespace cubism::app {

class Scene {
 public:
  // Any thread. `prepared` is validated (prepare()); its input moves into
  // the engine. `controls` work on prepared->params and are the scene's.
  // `show_analysis`: what the styles see is drawn over the picture (`--show analysis`).
  Scene(std::unique_ptr<Prepared> prepared, std::unique_ptr<Controls> controls, const live::EngineOptions& options,
        bool show_analysis);
  ~Scene();  // stops the engine's threads
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Live: starts the engine's capture and analysis threads (any thread).
  void start() { engine_->start(); }

  // GL thread: the cube's textures and the picture (reused from another
  // scene, or new), and the mixer over them. The steps below need them.
  void attach_gpu(std::unique_ptr<Gpu> gpu);
  // GL thread: gives them back; the rest of the scene may then be destroyed on any thread.
  std::unique_ptr<Gpu> detach_gpu();
  bool attached() const { return mixer_ != nullptr; }
  // GL thread, attached, before the first frame (live): the mixer's pictures
  // made (Mixer::warm_up) and every program the renderer has drawn once
  // with this scene's frame ring into its picture (Renderer::warm_up), so
  // the first frame that shows the scene (an input switched to, a style
  // switched to) compiles and makes nothing: it costs a steady frame.
  void warm_up();

  // 1. The frames that arrived, up to frame `upto` (the newest the frame's
  //    time was chosen by: frames stored since would overwrite the layers of
  //    those it shows), to the GPU. Live pairs a second stream by its newest
  //    frame; render frame for frame.
  void upload(bool live_run, std::int64_t upto = std::numeric_limits<std::int64_t>::max()) {
    gpu_->sync(*engine_, live_run, upto);
  }
  // 1b. With `--show analysis`, as soon as t is chosen: the analysis of t's
  //     frame is held until draw() has drawn it (the analysis thread,
  //     catching up on stand-ins after a stall, may lap the cube meanwhile).
  void hold_overlay_frame(double t) {
    overlay_frame_.release();  // one hold at a time
    if (show_analysis_) overlay_frame_ = engine_->cube().hold_analysis(static_cast<std::int64_t>(std::llround(t)));
  }
  // 2. The frame's controls, applied and stamped t (replayed ones too); a
  //    style switch they ask for is requested of the engine, which shows it
  //    once the style has caught up (at once where no analysis thread runs).
  FrameActions take_controls(double t, std::int64_t now_ns);
  // 2b. Of `requests` (a frame's FrameActions::style_switches: this scene's
  //     own, or the input bank's input 0's), the last that names this
  //     scene's bank input or every input, requested of the engine as above.
  void request_style(std::span<const StyleRequest> requests);
  // 3. The frame begins: posted changes applied, one snapshot taken and
  //    published to the ingest side.
  void begin_frame();
  // 4. The switches the engine has caught up are taken in (their crossfade
  //    starts at now_ns), and every style the frame shows is sliced at t.
  //    Layer a's new style, if it switched this frame (logged in the control
  //    log at t, so a replay switches at this very frame).
  std::optional<std::size_t> slice(double t, std::int64_t now_ns, double beats);
  // 4a. The first half of slice(), for a scene that may not be sliced this
  //     frame (an input bank's, not shown): the switches the engine has
  //     caught up taken in at now_ns, layer a's logged stamped t and its
  //     presets listed. Again in the same frame (slice() after it) it finds none.
  std::optional<std::size_t> take_style_switches(double t, std::int64_t now_ns);

  // In an input bank (app/input_bank.hpp): this scene is input `index` and
  // its layer a's switches are logged in `bank_log` (input 0's controls,
  // which hold the bank's control log), naming it; of replayed switches it
  // takes those that name it or none. Alone, a scene is input 0 (a bank's
  // log replayed with one input follows input 0's switches).
  void join_bank(Controls& bank_log, std::size_t index) {
    bank_log_ = &bank_log;
    bank_input_ = index;
  }
  // 5. Drawn and composed into picture(), the analysis over it when asked
  //    (`--show analysis`); the draw stage ends when the GL work is done, so
  //    it means the same live and offline.
  void draw();

  render::RenderTarget& picture() { return gpu_->target; }
  const render::RenderTarget* picture_if_attached() const { return gpu_ ? &gpu_->target : nullptr; }
  Prepared& prepared() { return *p_; }
  const Prepared& prepared() const { return *p_; }
  Controls& controls() { return *controls_; }
  live::Engine& engine() { return *engine_; }
  const live::Engine& engine() const { return *engine_; }
  Mixer& mixer() { return *mixer_; }
  const Mixer& mixer() const { return *mixer_; }
  Gpu& gpu() { return *gpu_; }
  const live::ParamSnapshot& snapshot() const { return snapshot_; }
  const DrawnCounts& drawn() const { return drawn_; }

 private:
  std::unique_ptr<Prepared> p_;
  std::unique_ptr<Controls> controls_;
  std::unique_ptr<live::Engine> engine_;
  std::unique_ptr<Gpu> gpu_;
  std::unique_ptr<Mixer> mixer_;
  live::ParamSnapshot snapshot_;
  DrawnCounts drawn_;
  live::AnalysisParamIds analysis_ids_;
  bool show_analysis_ = false;
  live::VideoCube::AnalysisHold overlay_frame_;  // t's frame, from hold_overlay_frame() to draw()
  std::array<std::int64_t, 2> style_causes_{-1, -1};  // the control-log lines that asked for each layer's pending switch
  Controls* bank_log_ = nullptr;   // in an input bank: the control log its switches go to (join_bank)
  std::size_t bank_input_ = 0;
};

// A Gpu attached to a scene for a scope: detached and destroyed at its end,
// while the GL context and the tools it was made with still live.
class AttachedGpu {
 public:
  AttachedGpu(Scene& scene, std::unique_ptr<Gpu> gpu) : scene_(scene) { scene_.attach_gpu(std::move(gpu)); }
  ~AttachedGpu() { scene_.detach_gpu(); }
  AttachedGpu(const AttachedGpu&) = delete;
  AttachedGpu& operator=(const AttachedGpu&) = delete;

 private:
  Scene& scene_;
};

// A scene of `options`: validated, its controls made by `make_controls`
// (given the run's parameters; a run's devices, replay or log), its engine
// built. The input is `input` when the caller has it open (a camera an
// installation's scenes share), else opened here. Any thread (no GL).
struct SceneOrFailure {
  std::unique_ptr<Scene> scene;
  Failure failure;
};
// Every scene has the input bank's mix parameters (app/input_bank.hpp), so
// that a log of any live run replays in any other.
SceneOrFailure make_scene(const SessionOptions& options, bool live_run,
                          const std::function<Failure(Prepared&, Controls&)>& configure_controls,
                          std::size_t inbox_capacity = 4096, std::unique_ptr<capture::FrameSource> input = nullptr);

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
                                             std::string& error);

 private:
  std::mutex mutex_;
  std::map<std::string, std::weak_ptr<capture::SourceHub>> hubs_;  // one entry a URI ever shown
};

// A scene of `config` (an installation's turn, a deck's input): `base` with
// the config's input, styles, preset and camera; its controls given the
// presets, the run's LFOs, the preset and then the config's own `set` (no
// devices: `devices`, if given, adds them after). Paced, a camera or a
// synthetic input is a view of `inputs`' hub (opened anew where `fresh`).
// `fit_width` x `fit_height` (0: none): the input's frames letterboxed to
// that size (an input bank's inputs after the first). Any thread (no GL).
using ConfigureControls = std::function<Failure(Prepared&, Controls&)>;
SceneOrFailure make_configured_scene(const SceneConfig& config, const SessionOptions& base, bool paced,
                                     SharedInputs& inputs, bool fresh = false, const ConfigureControls* devices = nullptr,
                                     int fit_width = 0, int fit_height = 0);

}  // namespace cubism::app
