// The parts both frame loops and the installation's scenes share.
#include "app/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <tuple>

#include <arpa/inet.h>

#include "capture/libcamera_source.hpp"
#include "capture/v4l2_source.hpp"
#include "controllers/presets.hpp"
#include "live/echo.hpp"
#include "live/log.hpp"
#include "live/output_file.hpp"
#include "live/shard_set.hpp"
#include "render/control_panel.hpp"
#include "render/gl.hpp"

namespace cubism::app {

namespace {

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

// An output path's check before the work: "" or "OPTION PATH: why".
// `makes_folders`: the writer makes a missing folder (the input recorder); not checked here.
std::string check_output(const char* option, const std::string& path, bool devices, bool makes_folders = false) {
  if (path.empty()) return {};
  std::error_code ec;
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  if (makes_folders && !folder.empty() && !std::filesystem::exists(folder, ec)) return {};
  live::OutputFile target;
  if (std::string error = live::resolve_output_file(path, devices, target); !error.empty())
    return std::string(option) + " " + error;
  return {};
}

// The cube's past and the time controls' travel (docs/architecture.md,
// "Time"): the past grows from --past to what the chosen styles' ranges
// reach back (and their settings now need), within --cube-memory; then
// every style's time controls, on both layers, travel what the cube holds.
// Without grow_past the cube holds --past exactly (an installation).
void fit_time_to_cube(const SessionOptions& options, Prepared& p) {
  const double aspect = p.picture_height > 0 ? static_cast<double>(p.picture_width) / p.picture_height : 1.0;
  live::ParamSnapshot snapshot;
  p.params.snapshot(snapshot);
  int needed = 0;
  std::string needed_by;
  std::vector<live::TimeControl> controls;
  auto count = [&](const live::Style& style) {
    controls.clear();
    style.time_controls(p.params, aspect, controls);
    for (const live::TimeControl& control : controls) {
      const double reach = std::min(3000.0, std::ceil(live::past_for_range(control, p.params) - 1e-9));  // --past's most
      if (reach > needed) {
        needed = static_cast<int>(reach);
        needed_by = p.params.spec(control.id).name + "'s range";
      }
    }
    if (const int now = std::min(3000, style.needs(snapshot).past); now > needed) {
      needed = now;
      needed_by = std::string(style.name()) + " as set";
    }
  };
  count(*p.style);
  if (p.has_b) count(*p.styles_b[p.style_b_index]);
  if (!options.grow_past) needed = 0;
  const long long frame_bytes = 4LL * std::max(1, p.info.width) * std::max(1, p.info.height);
  const long long memory_frames = (static_cast<long long>(options.cube_memory_mib) << 20) / frame_bytes;
  const live::PastChoice choice =
      live::choose_past(options.past, needed, needed_by, options.lookahead, memory_frames,
                        "--cube-memory " + std::to_string(options.cube_memory_mib) + " MiB at " +
                            std::to_string(p.info.width) + "x" + std::to_string(p.info.height));
  p.past = choice.past;
  // A warning where the limit cut the growth short; where it left no room
  // to grow at all the cube is what --past asked (and a frame too large
  // for GL is said in one line of its own, before the first frame).
  if (choice.cut && choice.past > options.past) live::log_warning(choice.line);
  else if (options.grow_past) live::log_info(choice.line);
  p.time_controls.clear();
  for (const auto* styles : {&p.styles, &p.styles_b})
    for (const auto& style : *styles) {
      controls.clear();
      style->time_controls(p.params, aspect, controls);
      live::fit_usable_ranges(controls, p.params, p.past, options.lookahead);
      p.time_controls.insert(p.time_controls.end(), controls.begin(), controls.end());
    }
  // A value set (--set, a scene's `set`) beyond what the cube keeps is held
  // at its end: said here, and on the performer's panel while it is so.
  for (const live::TimeControl& control : p.time_controls) {
    const double asked = p.params.asked(control.id);
    const render::RingReach reach = render::ring_reach(control, asked, p.past, options.lookahead);
    if (!reach.beyond || asked == p.params.value(control.id)) continue;
    const live::ParamSpec& spec = p.params.spec(control.id);
    live::log_warning(spec.name + "=" + p.params.format(control.id, asked) + " reaches " + std::to_string(reach.frames) +
                      " frames " + (reach.back ? "back; the cube keeps " : "ahead; the look-ahead is ") +
                      std::to_string(reach.keeps) + ": held at " + p.params.format(control.id, p.params.value(control.id)) +
                      (reach.back ? " (a larger --past or --cube-memory keeps more)" : " (a larger --lookahead reaches further)"));
  }
}

// See waited_camera(): the arrival said from the capture thread, once.
class WaitedCamera final : public capture::FrameSource {
 public:
  WaitedCamera(std::unique_ptr<capture::FrameSource> inner, std::string uri)
      : inner_(std::move(inner)), uri_(std::move(uri)) {}

  std::string open() override { return inner_->open(); }
  void close() override { inner_->close(); }
  capture::SourceInfo describe() const override { return inner_->describe(); }
  std::int64_t outages() const override { return inner_->outages(); }
  void apply_controls(const capture::CameraControls& controls) override { inner_->apply_controls(controls); }

  capture::NextResult next(std::chrono::milliseconds timeout) override {
    capture::NextResult result = inner_->next(timeout);
    if (!arrived_ && result.status == capture::NextStatus::frame) {
      arrived_ = true;
      char after[32];
      std::snprintf(after, sizeof after, "%.1f s",
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - since_).count());
      const capture::SourceInfo info = inner_->describe();
      live::log_warning(uri_ + ": the camera arrived after " + after + " (" + std::to_string(info.width) + "x" +
                        std::to_string(info.height) + "); its frames play");
    }
    return result;
  }

 private:
  std::unique_ptr<capture::FrameSource> inner_;
  std::string uri_;
  std::chrono::steady_clock::time_point since_ = std::chrono::steady_clock::now();
  bool arrived_ = false;
};

bool is_camera(const std::string& uri) { return uri.rfind("v4l2:", 0) == 0 || uri.rfind("libcamera:", 0) == 0; }

}  // namespace

std::unique_ptr<capture::FrameSource> waited_camera(std::unique_ptr<capture::FrameSource> camera,
                                                    const std::string& uri, const std::string& missing) {
  // The source's error names the camera first: said once here.
  const std::string why = missing.rfind(uri + ": ", 0) == 0 ? missing.substr(uri.size() + 2) : missing;
  live::log_warning("--wait-camera: waiting for " + uri + " (" + why + "); the picture stays black until it comes");
  return std::make_unique<WaitedCamera>(std::move(camera), uri);
}

std::string check_options(const SessionOptions& options) {
  // Written !(in range) so that NaN is out of range.
  if (!(options.lookahead >= 0 && options.lookahead <= 600)) return "--lookahead must be 0..600 frames";
  if (!(options.past >= 0 && options.past <= 3000)) return "--past must be 0..3000 frames";
  if (!(options.cube_memory_mib >= 16 && options.cube_memory_mib <= 1048576))
    return "--cube-memory " + std::to_string(options.cube_memory_mib) + ": must be 16..1048576 MiB";
  if (!(options.fps == 0.0 || (options.fps >= 0.01 && options.fps <= 1000.0)))
    return "--fps " + number(options.fps) + ": must be 0.01..1000 frames a second";
  if (!(options.camera_fps >= 0.01 && options.camera_fps <= 1000.0))
    return "--camera-fps " + number(options.camera_fps) + ": must be 0.01..1000 frames a second";
  if (!(options.frames == -1 || (options.frames >= 1 && options.frames <= kMaxFrames)))
    return "--frames " + std::to_string(options.frames) + ": must be 1.." + std::to_string(kMaxFrames);
  if ((options.width != 0 || options.height != 0) &&
      !(options.width >= 16 && options.width <= 8192 && options.height >= 16 && options.height <= 8192))
    return "--size " + std::to_string(options.width) + "x" + std::to_string(options.height) + ": must be 16..8192 a side";
  if (!render::fit_named(options.fit))
    return "--fit " + live::shortened(options.fit) + ": expected " + std::string(render::kFitNames);
  if (!options.show.empty() && options.show != "analysis")
    return "--show " + live::shortened(options.show) + ": expected \"analysis\"";
  if (!options.shader_dir.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_directory(options.shader_dir, ec))
      return "--shader-dir " + live::quoted(options.shader_dir) + ": no such folder";
  }
  if (!(options.osc_port >= -1 && options.osc_port <= 65535))
    return "--osc-port " + std::to_string(options.osc_port) + ": must be 0..65535 (or -1: no OSC)";
  if (options.osc_port >= 0) {
    in_addr address{};
    if (::inet_pton(AF_INET, options.osc_bind.c_str(), &address) != 1)
      return "--osc-bind " + live::quoted(options.osc_bind) + ": not an IPv4 address (e.g. 127.0.0.1 or 0.0.0.0)";
  }
  if (options.midi && options.midi_api != "auto" && options.midi_api != "alsa" && options.midi_api != "jack")
    return "--midi-api " + live::quoted(options.midi_api) + ": expected auto, alsa or jack";
  // Images read through OpenCV, which says its own line of a missing file before ours.
  for (const auto& [option, path] : {std::pair{"--atlas", &options.atlas_file}, std::pair{"--outage-still", &options.outage_still}}) {
    std::error_code ec;
    if (!path->empty() && !std::filesystem::is_regular_file(*path, ec))
      return std::string(option) + " " + live::quoted(*path) + ": no such file";
  }
  // Every file the run will write, checked before its first frame.
  for (const auto& [option, path, devices, makes_folders] :
       {std::tuple{"--stats", &options.stats_file, true, false}, std::tuple{"--heartbeat", &options.heartbeat, false, false},
        std::tuple{"--record-controls", &options.record_controls, false, false},
        std::tuple{"--record-input", &options.record_input, false, true},
        std::tuple{"--record-output", &options.record_output, false, false}})
    if (std::string error = check_output(option, *path, devices, makes_folders); !error.empty()) return error;
  return {};
}

std::string use_transport(Prepared& p, std::unique_ptr<capture::FrameSource> clip, bool live_run) {
  auto transport = std::make_shared<capture::ClipTransport>();
  auto source = std::make_unique<capture::TransportSource>(std::move(clip), transport, live_run);
  const auto started = std::chrono::steady_clock::now();
  if (std::string error = source->open(); !error.empty()) return error;
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%.2f s",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  live::log_info(source->describe().uri + ": " + std::to_string(source->clip_frames()) + " frames decoded for the transport (" +
                 std::to_string(source->memory_bytes() >> 20) + " MiB, " + seconds + ")");
  p.transport = std::move(transport);
  p.source = std::move(source);
  p.info = p.source->describe();
  return "";
}

std::string prepare(const SessionOptions& options, bool live_run, Prepared& p,
                    std::unique_ptr<capture::FrameSource> input) {
  if (std::string error = check_options(options); !error.empty()) return error;

  for (const live::StyleEntry& entry : live::style_catalog()) {
    p.styles.push_back(entry.make(options.seed));
    p.styles.back()->declare(p.params);
    p.style_pointers.push_back(p.styles.back().get());
    if (entry.name == options.style) {
      p.style = p.styles.back().get();
      p.style_index = p.styles.size() - 1;
    }
  }
  if (!p.style) return "unknown style \"" + options.style + "\" (known: " + live::style_names() + ")";
  p.params.set_prefix("b.");
  for (const live::StyleEntry& entry : live::style_catalog()) {
    p.styles_b.push_back(entry.make(options.seed));  // the same style shows the same on either layer
    p.styles_b.back()->declare(p.params);
    p.style_pointers_b.push_back(p.styles_b.back().get());
    if (entry.name == options.style_b) {
      p.has_b = true;
      p.style_b_index = p.styles_b.size() - 1;
    }
  }
  p.params.set_prefix("");
  if (!options.style_b.empty() && !p.has_b)
    return "--style-b: unknown style \"" + options.style_b + "\" (known: " + live::style_names() + ")";
  if (!options.shards_file.empty()) {
    live::ShardSet set;
    if (std::string error = live::ShardSet::load(options.shards_file, set); !error.empty()) return error;
    for (const auto* styles : {&p.styles, &p.styles_b})
      for (const auto& style : *styles)
        if (live::ShardSetEditing* editing = style->editing()) editing->set_shards(set);
  }
  live::declare_analysis_params(p.params);
  p.mix_ids = live::declare_mix_params(p.params);
  p.camera_ids = live::declare_camera_params(p.params);
  p.transport_ids = live::declare_transport_params(p.params);
  for (const std::string& assignment : options.sets)
    if (std::string error = p.params.set_text(assignment); !error.empty()) return error;

  capture::SourceOptions source_options;
  source_options.paced = live_run;
  source_options.loop = options.loop;
  if (!parse_size(options.camera_size, source_options.camera.width, source_options.camera.height))
    return "malformed --camera-size " + live::quoted(options.camera_size) + " (expected WxH, 16..8192)";
  source_options.camera.fps = options.camera_fps;
  source_options.camera.wait = options.wait_camera;
  std::string error;
  if (input) {
    p.source = std::move(input);
  } else if (options.transport) {
    // The clip is read whole, as fast as it decodes; the transport paces it.
    capture::SourceOptions whole = source_options;
    whole.paced = false;
    whole.loop = false;
    std::unique_ptr<capture::FrameSource> clip = capture::make_source(options.input, whole, error);
    if (!clip) return error;
    if (error = clip->open(); !error.empty()) return error;
    if (error = use_transport(p, std::move(clip), live_run); !error.empty()) return error;
  } else if (options.wait_camera && is_camera(options.input)) {
    // Tried first as without --wait-camera: a camera that is there opens as
    // it would; one that is not is waited for, and the log says what for.
    capture::SourceOptions at_once = source_options;
    at_once.camera.wait = false;
    p.source = capture::make_source(options.input, at_once, error);
    if (!p.source) return error;
    if (const std::string missing = p.source->open(); !missing.empty()) {
      p.source = capture::make_source(options.input, source_options, error);
      if (!p.source) return error;
      if (error = p.source->open(); !error.empty()) return error;
      p.source = waited_camera(std::move(p.source), options.input, missing);
    }
  } else {
    p.source = capture::make_source(options.input, source_options, error);
    if (!p.source) return error;
    if (error = p.source->open(); !error.empty()) return error;
  }
  p.info = p.source->describe();
  if (!p.info.warning.empty()) live::log_warning(p.info.warning);
  if (!options.input2.empty()) {
    capture::SourceOptions second_options;
    second_options.paced = live_run;
    second_options.loop = live_run;  // a second stream runs as long as the show
    p.second_source = capture::make_source(options.input2, second_options, error);
    if (!p.second_source) return "--input2: " + error;
    if (error = p.second_source->open(); !error.empty()) return "--input2: " + error;
    if (const std::string warning = p.second_source->describe().warning; !warning.empty()) live::log_warning(warning);
  }
  p.width = options.width ? options.width : p.info.width;
  p.height = options.height ? options.height : p.info.height;
  const render::Letterbox picture =
      render::fit_rect(p.width, p.height, p.info.width, p.info.height, *render::fit_named(options.fit));
  p.picture_width = picture.width;
  p.picture_height = picture.height;
  p.fps = options.fps > 0 ? options.fps : p.info.fps;
  p.lookahead = options.lookahead;
  fit_time_to_cube(options, p);

  live::ParamSnapshot snapshot;
  p.params.snapshot(snapshot);
  const live::StyleNeeds needs = p.style->needs(snapshot);
  if (needs.lookahead > options.lookahead)
    live::log_warning(options.style + " needs " + std::to_string(needs.lookahead) + " frames of look-ahead, " +
                      "--lookahead is " + std::to_string(options.lookahead) + ": later times are clamped");
  if (needs.past > p.past)
    live::log_warning(options.style + " needs " + std::to_string(needs.past) + " frames of past, the cube holds " +
                      std::to_string(p.past) + ": earlier times are clamped");
  return {};
}

void Gpu::sync(const live::Engine& engine, bool live_run, std::int64_t upto) {
  // A texture GL could not make would draw black: the run's failure instead.
  ring.sync(engine.cube(), upto);
  if (!ring.failure().empty()) throw std::runtime_error(ring.failure());
  if (const live::VideoCube* second = engine.second_cube()) {
    second_ring.sync(*second);
    if (!second_ring.failure().empty()) throw std::runtime_error("--input2: " + second_ring.failure());
    // Held until the two streams drift more than a frame apart: their
    // frames arrive at different moments, and a shift that flips by one
    // each frame would repeat and skip the second stream's frames.
    const double measured = live_run ? static_cast<double>(second_ring.newest() - ring.newest()) : 0.0;
    if (!second_aligned || std::abs(measured - second_shift) > 1.0) second_shift = measured;
    second_aligned = second_ring.newest() >= 0 && ring.newest() >= 0;
  }
}

void Gpu::draw_overlay(const live::FrameAnalysis& analysis, const live::AnalysisParamIds& ids,
                  const live::ParamSnapshot& snapshot) {
  const auto mode = static_cast<render::OverlayMode>(ids.overlay >= 0 ? snapshot.integer(ids.overlay) : 0);
  tools.overlay.draw(analysis, mode, ids.overlay_opacity >= 0 ? snapshot.real(ids.overlay_opacity) : 0.7f, target);
}

live::EngineOptions engine_options_for(const SessionOptions& options, const Prepared& p) {
  live::EngineOptions engine_options;
  engine_options.lookahead = options.lookahead;
  engine_options.past = p.past;
  if (options.show == "analysis") engine_options.always = live::AnalysisNeeds::all();
  engine_options.camera = p.camera_ids;
  return engine_options;
}

// The style's batch for output time t, timed as the slice stage and counted.
void slice_frame(const live::Style& style, double t, double beats, const live::ParamSnapshot& snapshot, const Gpu& gpu,
                 const Prepared& p, live::StageTimes& times, live::SliceBatch& batch, DrawnCounts& drawn) {
  live::ScopedStage timer(times, live::Stage::slice);
  batch.clear();
  const live::SliceContext context{gpu.ring.oldest(), gpu.ring.newest(), gpu.ring.width(), gpu.ring.height(),
                                   p.picture_width, p.picture_height, p.info.fps, beats, gpu.has_second(), p.lookahead};
  style.slice(t, snapshot, context, batch);
  drawn.add(batch);
}

std::array<std::optional<std::size_t>, 2> Mixer::update(std::int64_t now_ns, std::int64_t show_ns,
                                                        const live::ParamSnapshot& snapshot) {
  mix_ = live::read_mix(p_.mix_ids, snapshot);
  std::array<std::optional<std::size_t>, 2> switched;
  for (std::size_t index = 0; index < engine_.layer_count(); ++index) {
    LayerState& layer = layers_[index];
    const std::size_t active = engine_.active_style(index);
    if (active != layer.shown) {
      layer.from = layer.shown;
      layer.shown = active;
      layer.since_ns = show_ns;
      if (index < switched.size()) switched[index] = active;
    }
    layer.weight = 1.0f;
    if (layer.from) {
      const double seconds = static_cast<double>(show_ns - layer.since_ns) * 1e-9;
      layer.weight = mix_.switch_time > 0 ? static_cast<float>(std::clamp(seconds / mix_.switch_time, 0.0, 1.0)) : 1.0f;
      if (layer.weight >= 1.0f) {  // the crossfade is over: the old style may go
        layer.from.reset();
        engine_.release_outgoing(index);
        engine_.switch_style_if_idle();  // a switch asked for during the fade, where no ingest will come to do it
      }
    }
  }
  held_weight_ = 0.0f;
  if (held_since_ns_ >= 0) {
    const double seconds = static_cast<double>(now_ns - held_since_ns_) * 1e-9;
    held_weight_ = mix_.freeze_release > 0 ? static_cast<float>(1.0 - seconds / mix_.freeze_release) : 0.0f;
    if (held_weight_ <= 0.0f) {
      held_weight_ = 0.0f;
      held_since_ns_ = -1;
    }
  }
  return switched;
}

void Mixer::warm_up() {
  for (std::size_t index = 0; index < engine_.layer_count(); ++index) {
    ensure(layers_[index].picture).clear();
    ensure(layers_[index].outgoing).clear();
  }
  ensure(held_).clear();
  render::ComposeInputs inputs;
  inputs.mix = mix_;
  inputs.a = layers_[0].picture.get();
  inputs.a_outgoing = layers_[0].outgoing.get();
  inputs.a_weight = 0.5f;
  gpu_.tools.compositor.compose(inputs, gpu_.target);
  gpu_.tools.compositor.lay_over(*layers_[0].outgoing, 0.5f, gpu_.target);
  gpu_.target.clear();
}

void Mixer::release_freeze(std::int64_t now_ns) {
  if (mix_.freeze_release <= 0) return;  // the mix as the last frame read it
  render::RenderTarget& held = ensure(held_);  // made first: making it binds its own framebuffers
  gpu_.target.copy_to(held);
  held_since_ns_ = now_ns;
}

void Mixer::set_still(const capture::PixelBuffer& picture) {
  render::RenderTarget& still = ensure(still_);
  std::vector<std::uint8_t> flipped(picture.rgb.size());  // GL rows run bottom up
  const std::size_t stride = static_cast<std::size_t>(picture.width) * 3;
  for (int y = 0; y < picture.height; ++y)
    std::copy_n(picture.rgb.data() + static_cast<std::size_t>(y) * stride, stride,
                flipped.data() + static_cast<std::size_t>(picture.height - 1 - y) * stride);
  glBindTexture(GL_TEXTURE_2D, still.colour_texture());
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, picture.width, picture.height, GL_RGB, GL_UNSIGNED_BYTE, flipped.data());
  glBindTexture(GL_TEXTURE_2D, 0);
}

void Mixer::input_quiet(bool quiet, double elapsed_seconds) {
  if (!still_) return;
  still_weight_ = std::clamp(still_weight_ + static_cast<float>(quiet ? elapsed_seconds : -elapsed_seconds), 0.0f, 1.0f);
}

void Mixer::slice(double t, double beats, const live::ParamSnapshot& snapshot, live::StageTimes& times, DrawnCounts& drawn) {
  show_b_ = engine_.layer_count() > 1 && mix_.crossfade > 0.0f;
  direct_ = !layers_[0].from && !show_b_ && held_weight_ <= 0.0f && still_weight_ <= 0.0f && mix_.post_is_identity();
  const bool slice_b = show_b_ || (b_always_ && engine_.layer_count() > 1);
  for (std::size_t index = 0; index < (slice_b ? 2u : 1u); ++index) {
    LayerState& layer = layers_[index];
    slice_frame(engine_.style(layer.shown, index), t, beats, snapshot, gpu_, p_, times, layer.batch, drawn);
    if (layer.from) slice_frame(engine_.style(*layer.from, index), t, beats, snapshot, gpu_, p_, times, layer.outgoing_batch, drawn);
  }
}

void Mixer::draw() {
  draw_shown();
  if (b_always_ && !show_b_ && engine_.layer_count() > 1) {  // b apart for its own output; the mix shows a alone
    const render::RenderTarget* outgoing = nullptr;
    float weight = 0.0f;
    draw_layer(1, outgoing, weight);
  }
}

void Mixer::draw_shown() {
  layers_[0].drawn_apart = layers_[1].drawn_apart = false;
  if (direct_) {
    gpu_.draw(layers_[0].batch, gpu_.target);
    return;
  }
  // Only the crossfader, normal blend: a straight into the target, b laid over it (a pass cheaper than composing).
  if (show_b_ && !layers_apart_ && !layers_[0].from && !layers_[1].from && held_weight_ <= 0.0f &&
      still_weight_ <= 0.0f && mix_.blend == live::Blend::normal && mix_.post_is_identity()) {
    gpu_.draw(layers_[0].batch, gpu_.target);
    gpu_.draw(layers_[1].batch, ensure(layers_[1].picture));
    layers_[1].drawn_apart = true;
    gpu_.tools.compositor.lay_over(*layers_[1].picture, mix_.crossfade, gpu_.target);
    return;
  }
  render::ComposeInputs inputs;
  inputs.mix = mix_;
  inputs.a = draw_layer(0, inputs.a_outgoing, inputs.a_weight);
  if (show_b_) inputs.b = draw_layer(1, inputs.b_outgoing, inputs.b_weight);
  if (held_weight_ > 0.0f) {
    inputs.held = held_.get();
    inputs.held_weight = held_weight_;
  }
  if (still_weight_ > 0.0f) {  // a lost input's still over everything (a freeze's release waits under it)
    inputs.held = still_.get();
    inputs.held_weight = still_weight_;
  }
  gpu_.tools.compositor.compose(inputs, gpu_.target);
}

render::RenderTarget& Mixer::ensure(std::unique_ptr<render::RenderTarget>& target) {
  if (!target) target = std::make_unique<render::RenderTarget>(p_.picture_width, p_.picture_height);
  return *target;
}

const render::RenderTarget* Mixer::draw_layer(std::size_t index, const render::RenderTarget*& outgoing, float& weight) {
  LayerState& layer = layers_[index];
  gpu_.draw(layer.batch, ensure(layer.picture));
  layer.drawn_apart = true;
  weight = layer.weight;
  if (layer.from) {
    gpu_.draw(layer.outgoing_batch, ensure(layer.outgoing));
    outgoing = layer.outgoing.get();
  }
  return layer.picture.get();
}

// The layer and catalog index a style action names ("b.NAME" or "b.": layer
// b); an empty name: the style after the one shown. Empty: no such style.
std::optional<std::pair<std::size_t, std::size_t>> style_for_action(std::string_view target, const live::Engine& engine) {
  std::size_t layer = 0;
  if (target.substr(0, 2) == "b.") {
    target.remove_prefix(2);
    if (engine.layer_count() < 2) {
      live::log_warning("style \"b." + std::string(target) + "\": layer b is off (start with --style-b)");
      return std::nullopt;
    }
    layer = 1;
  }
  const auto& catalog = live::style_catalog();
  if (target.empty()) return std::pair{layer, (engine.active_style(layer) + 1) % catalog.size()};
  for (std::size_t i = 0; i < catalog.size(); ++i)
    if (catalog[i].name == target) return std::pair{layer, i};
  live::log_warning("style \"" + std::string(target) + "\": no such style (known: " + live::style_names() + ")");
  return std::nullopt;
}

// Asks the engine for the style a style action names, and carries it out
// at once where no analysis thread runs (render). The layer and index asked
// for, if any.
std::optional<std::pair<std::size_t, std::size_t>> request_style_switch(std::string_view style, live::Engine& engine,
                                                                        std::int64_t from) {
  const auto wanted = style_for_action(style, engine);
  if (!wanted) return std::nullopt;
  engine.request_style(wanted->second, wanted->first, from);
  engine.switch_style_if_idle();
  return wanted;
}

// What both loops add to the engine before it starts: layer b, the second input, crossfaded switches.
void prepare_engine(live::Engine& engine, Prepared& p) {
  if (p.has_b) engine.add_layer(p.style_pointers_b, p.style_b_index);
  if (p.second_source) engine.add_second_input(std::move(p.second_source));
  engine.keep_outgoing(true);
}

// Controls every run shares: presets of the style, LFOs from the command line.
std::string prepare_controls(const SessionOptions& options, Controls& controls) {
  // --presets alone, else the user's folder and then the shipped presets.
  const std::string presets_error =
      controls.open_presets(controllers::preset_search(options.presets_folder), options.style);
  controls.set_style_b(options.style_b);  // a reseed of layer b steps its style's seed
  // A recall that fails is the one line (it names a broken preset file itself).
  if (!options.preset.empty())
    if (std::string error = controls.recall_preset(options.preset, 0.0, 0); !error.empty()) return error;
  if (!presets_error.empty()) live::log_error(presets_error);
  for (const std::string& lfo : options.lfos)
    if (std::string error = controls.add_lfo(lfo); !error.empty()) return error;
  return "";
}

OpenedContext open_context(bool in_window, const render::WindowOptions& options) {
  OpenedContext opened;
  std::string error;
  bool bad_input = false;
  if (in_window) {
    auto window = render::WindowContext::open(options, error, bad_input);
    opened.window = window.get();
    opened.context = std::move(window);
  } else {
    opened.context = render::make_headless_context(error);
  }
  if (!opened.context) opened.failure = Failure::of(bad_input ? FailureKind::bad_input : FailureKind::failed, error);
  return opened;
}

Failure fits_gl_limits(const Prepared& p, std::size_t ring_layers, render::FrameRing& ring) {
  const render::GlLimits limits = render::query_gl_limits();
  const int longest_picture = std::min(limits.max_texture_size, limits.max_renderbuffer_size);
  auto size = [](int width, int height) { return std::to_string(width) + "x" + std::to_string(height); };
  if (p.width > longest_picture || p.height > longest_picture)
    return Failure::bad_input("the output size " + size(p.width, p.height) + " is beyond this OpenGL's limit of " +
                              std::to_string(longest_picture) + " pixels a side (choose a smaller --size)");
  if (p.picture_width > longest_picture || p.picture_height > longest_picture)  // --fit crop draws beyond the output
    return Failure::bad_input("the picture " + size(p.picture_width, p.picture_height) + " cropped to the output size " +
                              size(p.width, p.height) + " is beyond this OpenGL's limit of " +
                              std::to_string(longest_picture) + " pixels a side (choose a smaller --size, or --fit letterbox)");
  if (p.info.width > limits.max_texture_size || p.info.height > limits.max_texture_size)
    return Failure::bad_input("the input's frames, " + size(p.info.width, p.info.height) +
                              ", are beyond this OpenGL's texture limit of " + std::to_string(limits.max_texture_size) +
                              " pixels a side");
  if (ring_layers > static_cast<std::size_t>(limits.max_array_texture_layers))
    return Failure::bad_input("the cube's " + std::to_string(ring_layers) + " frames (past + 1 + look-ahead) are " +
                              "beyond this OpenGL's " + std::to_string(limits.max_array_texture_layers) +
                              " texture layers");
  // Within the limits GL may still lack the memory (Mesa's llvmpipe makes no
  // texture over 1 GiB): the ring (kept) and a picture are made here, so
  // that too is said before the first frame, not drawn black.
  if (std::string error = ring.reserve(p.info.width, p.info.height, static_cast<int>(ring_layers)); !error.empty())
    return Failure::bad_input(error);
  try {
    const render::RenderTarget probe(std::max(p.width, p.picture_width), std::max(p.height, p.picture_height));
  } catch (const std::exception& e) {
    return Failure::bad_input(std::string(e.what()) + " (choose a smaller --size)");
  }
  return {};
}

}  // namespace cubism::app
