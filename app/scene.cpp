// A scene's steps of a frame. See scene.hpp.
#include "app/scene.hpp"

#include <string>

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

FrameActions Scene::take_controls(double t, std::int64_t now_ns) {
  const FrameActions actions = controls_->before_slice(t, now_ns);
  if (const auto wanted = request_style_switch(actions, *engine_); wanted && wanted->first == 0)
    style_cause_ = actions.style_cause;
  return actions;
}

void Scene::begin_frame() {
  p_->params.apply_posted();
  p_->params.snapshot(snapshot_);
  engine_->publish_params(snapshot_);
}

std::optional<std::size_t> Scene::slice(double t, std::int64_t now_ns, double beats) {
  const std::optional<std::size_t> switched = mixer_->update(now_ns, snapshot_);
  if (switched) {
    const std::string_view name = live::style_catalog()[*switched].name;
    controls_->style_switched(t, std::string(name), std::exchange(style_cause_, -1));
    live::log_info("style: " + std::string(name));
  }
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
  auto controls = std::make_unique<Controls>(p->params, inbox_capacity);
  if (configure_controls)
    if (Failure failure = configure_controls(*p, *controls)) return {nullptr, std::move(failure)};
  if (p->transport) controls->attach_transport(*p->transport, p->transport_ids);
  const live::EngineOptions engine_options = engine_options_for(options, *p);
  return {std::make_unique<Scene>(std::move(p), std::move(controls), engine_options, options.show == "analysis"), {}};
}

}  // namespace cubism::app
