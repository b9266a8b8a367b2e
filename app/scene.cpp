// A scene's steps of a frame. See scene.hpp.
#include "app/scene.hpp"

#include "app/input_bank.hpp"

#include <string>

#include "capture/frame_source.hpp"
#include "live/log.hpp"
#include "live/style.hpp"
#include "render/gl.hpp"

namespace cubism::app {

Scene::Scene(std::unique_ptr<Prepared> prepared, std::unique_ptr<Controls> controls, const live::EngineOptions& options,
             bool show_analysis)
    : p_(std::move(prepared)),
      controls_(std::move(controls)),
      engine_(std::make_unique<live::Engine>(std::move(p_->source), p_->style_pointers, p_->style_index, p_->params,
                                             options)),
      analysis_ids_(live::find_analysis_params(p_->params)),
      show_analysis_(show_analysis) {
  prepare_engine(*engine_, *p_);
  p_->params.snapshot(snapshot_);
}

Scene::~Scene() {
  if (engine_) engine_->stop();
}

void Scene::attach_gpu(std::unique_ptr<Gpu> gpu) {
  gpu_ = std::move(gpu);
  mixer_ = std::make_unique<Mixer>(*engine_, *gpu_, *p_);
}

std::unique_ptr<Gpu> Scene::detach_gpu() {
  mixer_.reset();
  return std::move(gpu_);
}

void Scene::warm_up() {
  gpu_->tools.renderer.warm_up(gpu_->ring, gpu_->tools.patterns, gpu_->target);
  mixer_->warm_up();  // last: it clears the picture
}

FrameActions Scene::take_controls(double t, std::int64_t now_ns) {
  const FrameActions actions = controls_->before_slice(t, now_ns);
  request_style(actions.style_switches);
  return actions;
}

void Scene::request_style(std::span<const StyleRequest> requests) {
  for (auto it = requests.rbegin(); it != requests.rend(); ++it) {
    if (it->input >= 0 && static_cast<std::size_t>(it->input) != bank_input_) continue;  // another input's
    if (const auto wanted = request_style_switch(it->style.view(), *engine_, it->from); wanted && wanted->first < 2)
      style_causes_[wanted->first] = it->cause;
    return;
  }
}

void Scene::begin_frame() {
  p_->params.apply_posted();
  p_->params.snapshot(snapshot_);
  engine_->publish_params(snapshot_);
}

std::optional<std::size_t> Scene::take_style_switches(double t, std::int64_t now_ns) {
  // The crossfade runs on the shown time (logged), not the steady clock (not logged): see Mixer::update.
  const std::array<std::optional<std::size_t>, 2> switched_layers =
      mixer_->update(now_ns, show_clock_ns(t, p_->info.fps), snapshot_);
  // Layer b's is logged as its action names it ("b.NAME"), so a replay switches layer b at this frame too.
  if (const std::optional<std::size_t> b = switched_layers[1]) {
    const std::string name = "b." + std::string(live::style_catalog()[*b].name);
    const std::int64_t cause = std::exchange(style_causes_[1], -1);
    const std::int64_t from = engine_->switch_caught_up_from(1);
    if (bank_log_) bank_log_->log_style_switch(t, name, cause, bank_input_, from);
    else controls_->log_style_switch(t, name, cause, from);
    live::log_info("style: " + name);
  }
  const std::optional<std::size_t> switched = switched_layers[0];
  if (!switched) return switched;
  const std::string name(live::style_catalog()[*switched].name);
  const std::int64_t cause = std::exchange(style_causes_[0], -1);
  // The frame its catch-up began at, logged with it: a replay catches up from there (Engine::request_style).
  const std::int64_t from = engine_->switch_caught_up_from(0);
  if (!bank_log_) {
    controls_->style_switched(t, name, cause, from);
    live::log_info("style: " + name);
    return switched;
  }
  bank_log_->log_style_switch(t, name, cause, bank_input_, from);
  // Input 0's controls are the performer's: their presets are its style's.
  // The others' recall none (reading a folder's presets here would be a file read in the frame loop).
  if (bank_log_ == controls_.get()) controls_->set_style(name);
  live::log_info("input " + std::to_string(bank_input_) + ": style " + name);
  return switched;
}

std::optional<std::size_t> Scene::slice(double t, std::int64_t now_ns, double beats) {
  const std::optional<std::size_t> switched = take_style_switches(t, now_ns);
  engine_->cuts_shown_through(t);  // the stats' cuts, at the render clock
  mixer_->slice(t, beats, snapshot_, engine_->times(), drawn_);
  return switched;
}

void Scene::draw() {
  live::ScopedStage timer(engine_->times(), live::Stage::draw);
  mixer_->draw();
  if (show_analysis_ && overlay_frame_.analysis()) gpu_->draw_overlay(*overlay_frame_.analysis(), analysis_ids_, snapshot_);
  overlay_frame_.release();
  glFinish();
}

SceneOrFailure make_scene(const SessionOptions& options, bool live_run,
                          const std::function<Failure(Prepared&, Controls&)>& configure_controls,
                          std::size_t inbox_capacity, std::unique_ptr<capture::FrameSource> input) {
  auto p = std::make_unique<Prepared>();
  if (std::string error = prepare(options, live_run, *p, std::move(input)); !error.empty())
    return {nullptr, Failure::bad_input(std::move(error))};
  declare_bank_params(p->params);  // before the controls: their router is sized to the parameters
  auto controls = std::make_unique<Controls>(p->params, inbox_capacity);
  if (configure_controls)
    if (Failure failure = configure_controls(*p, *controls)) return {nullptr, std::move(failure)};
  if (p->transport) controls->attach_transport(*p->transport, p->transport_ids);
  const live::EngineOptions engine_options = engine_options_for(options, *p);
  return {std::make_unique<Scene>(std::move(p), std::move(controls), engine_options, options.show == "analysis"), {}};
}

std::unique_ptr<capture::FrameSource> SharedInputs::view(const std::string& uri, const capture::CameraRequest& camera,
                                                     bool fresh, std::string& error) {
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

SceneOrFailure make_configured_scene(const SceneConfig& config, const SessionOptions& base, bool paced,
                                     SharedInputs& inputs, bool fresh, const ConfigureControls* devices,
                                     int fit_width, int fit_height) {
  SessionOptions options = base;
  options.input = config.input;
  options.style = config.style;
  options.style_b = config.style_b;
  options.shards_file = config.shards;
  options.preset = config.preset;
  options.camera_size = config.camera_size;
  options.camera_fps = config.camera_fps;
  std::unique_ptr<capture::FrameSource> shared;
  std::shared_ptr<capture::ClipTransport> transport;  // its own clip transport, where it has one
  if (paced && SharedInputs::shared(config.input)) {
    std::string error;
    capture::CameraRequest camera;
    parse_size(config.camera_size, camera.width, camera.height);  // checked with the config
    camera.fps = config.camera_fps;
    if (shared = inputs.view(config.input, camera, fresh, error); !shared) return {nullptr, Failure::bad_input(error)};
  } else if (options.transport && fit_width > 0 && fit_height > 0) {
    // A bank's file through its own clip transport: decoded whole, unpaced (the transport paces it), then fitted.
    capture::SourceOptions whole;
    whole.paced = false;
    whole.loop = false;
    std::string error;
    std::unique_ptr<capture::FrameSource> clip = capture::make_source(config.input, whole, error);
    if (!clip) return {nullptr, Failure::bad_input(error)};
    if (error = clip->open(); !error.empty()) return {nullptr, Failure::bad_input(error)};
    transport = std::make_shared<capture::ClipTransport>();
    auto played = std::make_unique<capture::TransportSource>(std::move(clip), transport, paced);
    if (error = played->open(); !error.empty()) return {nullptr, Failure::bad_input(error)};
    live::log_info(played->describe().uri + ": " + std::to_string(played->clip_frames()) +
                   " frames decoded for the transport (" + std::to_string(played->memory_bytes() >> 20) + " MiB)");
    shared = std::move(played);
  } else if (fit_width > 0 && fit_height > 0) {  // opened here (as prepare() would), to be fitted
    capture::SourceOptions source_options;
    source_options.paced = paced;
    source_options.loop = options.loop;
    parse_size(config.camera_size, source_options.camera.width, source_options.camera.height);  // checked with the config
    source_options.camera.fps = config.camera_fps;
    std::string error;
    shared = capture::make_source(config.input, source_options, error);
    if (!shared) return {nullptr, Failure::bad_input(error)};
    if (error = shared->open(); !error.empty()) return {nullptr, Failure::bad_input(error)};
    if (const std::string warning = shared->describe().warning; !warning.empty()) live::log_warning(warning);
  }
  if (shared && fit_width > 0 && fit_height > 0) shared = letterboxed(std::move(shared), fit_width, fit_height);
  // No devices: presets and LFOs only; the preset first, then the scene's own `set` over it (checked with the config).
  return make_scene(
      options, paced,
      [&](Prepared& p, Controls& controls) {
        if (transport) p.transport = transport;  // attached to these controls by make_scene
        Failure failure = Failure::of(FailureKind::bad_input, prepare_controls(options, controls));
        if (!failure)
          for (const std::string& assignment : config.sets) p.params.set_text(assignment);
        if (!failure && devices) failure = (*devices)(p, controls);
        return failure;
      },
      devices ? 4096 : 16, std::move(shared));
}

}  // namespace cubism::app
