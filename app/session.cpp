// The two frame loops, and what they share: preparing the input, the style
// and its parameters, the GL objects, and the stats.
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

namespace cubism::app {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Everything a run needs before the first frame, validated: any error here
// is bad input (exit status 2) and nothing has been written yet.
struct Prepared {
  live::ParamSet params;
  std::vector<std::unique_ptr<live::Style>> styles;  // every style declares its controls
  live::Style* style = nullptr;                      // the one asked for
  std::size_t style_index = 0;
  std::vector<live::Style*> style_pointers;           // for the engine, in catalog order
  // Layer b: its own instance of every style, controls prefixed "b.".
  std::vector<std::unique_ptr<live::Style>> styles_b;
  std::vector<live::Style*> style_pointers_b;
  bool has_b = false;  // --style-b given
  std::size_t style_b_index = 0;
  live::MixParamIds mix_ids;
  live::CameraParamIds camera_ids;
  std::unique_ptr<capture::FrameSource> source;
  std::unique_ptr<capture::FrameSource> second_source;  // --input2 (live: looped)
  capture::SourceInfo info;
  int width = 0, height = 0;
  double fps = 25.0;
};

std::string prepare(const SessionOptions& options, bool live_run, Prepared& p) {
  if (options.lookahead < 0 || options.lookahead > 600) return "--lookahead must be 0..600 frames";
  if (options.past < 0 || options.past > 3000) return "--past must be 0..3000 frames";
  if (options.fps < 0 || options.fps > 1000) return "--fps must be 0..1000";
  if (options.width != 0 && (options.width < 16 || options.height < 16)) return "--size must be at least 16x16";
  if (!options.show.empty() && options.show != "analysis")
    return "--show " + options.show + ": expected \"analysis\"";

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
        if (auto* shards = dynamic_cast<live::ShardsStyle*>(style.get())) shards->set_shards(set);
  }
  live::declare_analysis_params(p.params);
  p.mix_ids = live::declare_mix_params(p.params);
  p.camera_ids = live::declare_camera_params(p.params);
  for (const std::string& assignment : options.sets)
    if (std::string error = p.params.set_text(assignment); !error.empty()) return error;

  capture::SourceOptions source_options;
  source_options.paced = live_run;
  source_options.loop = live_run && options.loop;
  if (!parse_size(options.camera_size, source_options.camera.width, source_options.camera.height))
    return "malformed --camera-size " + options.camera_size + " (expected WxH)";
  if (options.camera_fps <= 0 || options.camera_fps > 1000) return "--camera-fps must be 0..1000";
  source_options.camera.fps = options.camera_fps;
  source_options.camera.wait = options.wait_camera;
  std::string error;
  p.source = capture::make_source(options.input, source_options, error);
  if (!p.source) return error;
  if (error = p.source->open(); !error.empty()) return error;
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
  p.fps = options.fps > 0 ? options.fps : p.info.fps;

  live::ParamSnapshot snapshot;
  p.params.snapshot(snapshot);
  const live::StyleNeeds needs = p.style->needs(snapshot);
  if (needs.lookahead > options.lookahead)
    live::log_warning(options.style + " needs " + std::to_string(needs.lookahead) + " frames of look-ahead, " +
                      "--lookahead is " + std::to_string(options.lookahead) + ": later times are clamped");
  if (needs.past > options.past)
    live::log_warning(options.style + " needs " + std::to_string(needs.past) + " frames of past, --past is " +
                      std::to_string(options.past) + ": earlier times are clamped");
  return {};
}

// The GL side of a run; constructed on the GL thread after a context is current.
struct Gpu {
  render::ShaderLibrary shaders;
  render::PatternLibrary patterns;
  render::Renderer renderer;
  render::Compositor compositor;
  render::FrameRing ring;
  render::FrameRing second_ring;  // --input2's frames
  double second_shift = 0.0;      // the second stream's frame for cube time t is t + second_shift
  bool second_aligned = false;
  render::RenderTarget target;
  render::AnalysisOverlay overlay;

  Gpu(const std::string& shader_dir, int width, int height)
      : shaders(shader_dir), renderer(shaders), compositor(shaders), target(width, height), overlay(shaders) {}

  // Uploads the frames that arrived. Live pairs the streams by their newest
  // frames (two cameras start and run apart); render frame for frame.
  void sync(const live::Engine& engine, bool live_run) {
    ring.sync(engine.cube());
    if (const live::VideoCube* second = engine.second_cube()) {
      second_ring.sync(*second);
      // Held until the two streams drift more than a frame apart: their
      // frames arrive at different moments, and a shift that flips by one
      // each frame would repeat and skip the second stream's frames.
      const double measured = live_run ? static_cast<double>(second_ring.newest() - ring.newest()) : 0.0;
      if (!second_aligned || std::abs(measured - second_shift) > 1.0) second_shift = measured;
      second_aligned = second_ring.newest() >= 0 && ring.newest() >= 0;
    }
  }
  bool has_second() const { return second_ring.texture() != 0 && second_ring.newest() >= second_ring.oldest(); }
  void draw(const live::SliceBatch& batch, render::RenderTarget& into) {
    renderer.draw(batch, ring, patterns, into, has_second() ? &second_ring : nullptr, second_shift);
  }

  // `--show analysis`: the fields of the frame nearest t, over the frame just drawn.
  void draw_overlay(const live::VideoCube& cube, double t, const live::AnalysisParamIds& ids,
                    const live::ParamSnapshot& snapshot) {
    if (cube.newest() < 0) return;
    std::int64_t n = std::clamp(static_cast<std::int64_t>(std::llround(t)), cube.oldest(), cube.newest());
    // The oldest slot of a full ring is the next the analysis thread rewrites
    // (with --past 0 it is the output time's): read its neighbour instead.
    if (n == cube.oldest() && cube.newest() - cube.oldest() + 1 == cube.capacity()) n = std::min(n + 1, cube.newest());
    const auto mode = static_cast<render::OverlayMode>(ids.overlay >= 0 ? snapshot.integer(ids.overlay) : 0);
    overlay.draw(cube.analysis(n), mode, ids.overlay_opacity >= 0 ? snapshot.real(ids.overlay_opacity) : 0.7f, target);
  }
};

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

// How many primitives each frame's batch held: a preallocated ring, summarised at the end.
class DrawnCounts {
 public:
  DrawnCounts() : counts_(4096, 0) {}
  void add(const live::SliceBatch& batch) {
    counts_[count_++ % counts_.size()] = static_cast<std::int64_t>(batch.sprites.size() + batch.polygons.size());
  }
  void summarise(SessionStats& stats) const {
    const std::size_t n = std::min(count_, counts_.size());
    if (n == 0) return;
    std::vector<std::int64_t> sorted(counts_.begin(), counts_.begin() + static_cast<std::ptrdiff_t>(n));
    std::sort(sorted.begin(), sorted.end());
    stats.drawn_median = sorted[n / 2];
    stats.drawn_max = sorted.back();
  }

 private:
  std::vector<std::int64_t> counts_;
  std::size_t count_ = 0;
};

live::EngineOptions engine_options_for(const SessionOptions& options, const Prepared& p) {
  live::EngineOptions engine_options;
  engine_options.lookahead = options.lookahead;
  engine_options.past = options.past;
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
                                   p.width, p.height, p.info.fps, beats, gpu.has_second()};
  style.slice(t, snapshot, context, batch);
  drawn.add(batch);
}

// The layers' styles at each frame, drawn and composed into gpu.target:
// layer a alone straight into it (the fast path), else each layer into a
// picture of its own, the style a layer switched away from beside it while
// their crossfade lasts (mix.switch_time), layer b when the crossfader
// shows it, and the picture a freeze held while its release fades
// (post.freeze_release); then the compositor. Main thread (GL).
class Mixer {
 public:
  Mixer(live::Engine& engine, Gpu& gpu, const Prepared& p) : engine_(engine), gpu_(gpu), p_(p) {
    for (std::size_t layer = 0; layer < engine.layer_count(); ++layer) layers_[layer].shown = engine.active_style(layer);
  }

  // Takes in the style switches the engine has caught up, at `now_ns` (the
  // clock fades run on: the steady clock live, the render clock offline).
  // Returns layer a's new style if it switched this frame.
  std::optional<std::size_t> update(std::int64_t now_ns, const live::ParamSnapshot& snapshot) {
    mix_ = live::read_mix(p_.mix_ids, snapshot);
    std::optional<std::size_t> switched;
    for (std::size_t index = 0; index < engine_.layer_count(); ++index) {
      LayerState& layer = layers_[index];
      const std::size_t active = engine_.active_style(index);
      if (active != layer.shown) {
        layer.from = layer.shown;
        layer.shown = active;
        layer.since_ns = now_ns;
        if (index == 0) switched = active;
      }
      layer.weight = 1.0f;
      if (layer.from) {
        const double seconds = static_cast<double>(now_ns - layer.since_ns) * 1e-9;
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

  // Live: a freeze was released at now_ns; the picture shown last fades out
  // over post.freeze_release (0: back to live at once).
  void release_freeze(std::int64_t now_ns) {
    if (mix_.freeze_release <= 0) return;  // the mix as the last frame read it
    const render::RenderTarget& held = ensure(held_);  // made first: making it binds its own framebuffers
    glBindFramebuffer(GL_READ_FRAMEBUFFER, gpu_.target.framebuffer());
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, held.framebuffer());
    glBlitFramebuffer(0, 0, p_.width, p_.height, 0, 0, p_.width, p_.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    held_since_ns_ = now_ns;
  }

  std::size_t shown_style(std::size_t layer = 0) const { return layers_[layer].shown; }

  // Live: the picture faded to while no input frame comes (`--outage-still`).
  void set_still(const capture::PixelBuffer& picture) {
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
  // Live, every frame: whether the input has gone quiet (no frame for a second); the still fades in and out over a second.
  void input_quiet(bool quiet, double elapsed_seconds) {
    if (!still_) return;
    still_weight_ = std::clamp(still_weight_ + static_cast<float>(quiet ? elapsed_seconds : -elapsed_seconds), 0.0f, 1.0f);
  }

  // Slices every style the frame at t shows (timed as the slice stage).
  // Render starts the next ingest only after this, so what a style shows
  // never depends on how far that ingest has got.
  void slice(double t, double beats, const live::ParamSnapshot& snapshot, live::StageTimes& times, DrawnCounts& drawn) {
    show_b_ = engine_.layer_count() > 1 && mix_.crossfade > 0.0f;
    direct_ = !layers_[0].from && !show_b_ && held_weight_ <= 0.0f && still_weight_ <= 0.0f && mix_.post_is_identity();
    for (std::size_t index = 0; index < (show_b_ ? 2u : 1u); ++index) {
      LayerState& layer = layers_[index];
      slice_frame(engine_.style(layer.shown, index), t, beats, snapshot, gpu_, p_, times, layer.batch, drawn);
      if (layer.from) slice_frame(engine_.style(*layer.from, index), t, beats, snapshot, gpu_, p_, times, layer.outgoing_batch, drawn);
    }
  }

  // Draws what slice() cut into gpu.target.
  void draw() {
    if (direct_) {
      gpu_.draw(layers_[0].batch, gpu_.target);
      return;
    }
    // Only the crossfader, normal blend: a straight into the target, b laid over it (a pass cheaper than composing).
    if (show_b_ && !layers_[0].from && !layers_[1].from && held_weight_ <= 0.0f && still_weight_ <= 0.0f &&
        mix_.blend == live::Blend::normal && mix_.post_is_identity()) {
      gpu_.draw(layers_[0].batch, gpu_.target);
      gpu_.draw(layers_[1].batch, ensure(layers_[1].picture));
      gpu_.compositor.lay_over(*layers_[1].picture, mix_.crossfade, gpu_.target);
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
    gpu_.compositor.compose(inputs, gpu_.target);
  }

 private:
  struct LayerState {
    std::size_t shown = 0;
    std::optional<std::size_t> from;  // the style switched away from, while the crossfade lasts
    std::int64_t since_ns = 0;
    float weight = 1.0f;              // the shown style's share
    live::SliceBatch batch, outgoing_batch;
    std::unique_ptr<render::RenderTarget> picture, outgoing;
  };

  // A picture of the output's size, made the first time it is needed (a switch, layer b, a release).
  render::RenderTarget& ensure(std::unique_ptr<render::RenderTarget>& target) {
    if (!target) target = std::make_unique<render::RenderTarget>(p_.width, p_.height);
    return *target;
  }

  // A layer's picture (its outgoing style's beside it while they crossfade).
  const render::RenderTarget* draw_layer(std::size_t index, const render::RenderTarget*& outgoing, float& weight) {
    LayerState& layer = layers_[index];
    gpu_.draw(layer.batch, ensure(layer.picture));
    weight = layer.weight;
    if (layer.from) {
      gpu_.draw(layer.outgoing_batch, ensure(layer.outgoing));
      outgoing = layer.outgoing.get();
    }
    return layer.picture.get();
  }

  live::Engine& engine_;
  Gpu& gpu_;
  const Prepared& p_;
  LayerState layers_[2];
  live::MixSettings mix_;
  bool show_b_ = false, direct_ = true;
  std::unique_ptr<render::RenderTarget> held_, still_;
  float still_weight_ = 0.0f;
  std::int64_t held_since_ns_ = -1;
  float held_weight_ = 0.0f;
};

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

// Asks the engine for the style a frame's actions switch to, and carries it
// out at once where no analysis thread runs (render). The layer and index
// asked for, if any.
std::optional<std::pair<std::size_t, std::size_t>> request_style_switch(const FrameActions& actions, live::Engine& engine) {
  if (!actions.switch_style) return std::nullopt;
  const auto wanted = style_for_action(actions.style.view(), engine);
  if (!wanted) return std::nullopt;
  engine.request_style(wanted->second, wanted->first);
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
  const std::filesystem::path folder =
      options.presets_folder.empty() ? controllers::default_presets_folder()
                                     : std::filesystem::path(options.presets_folder);
  if (std::string error = controls.open_presets(folder, options.style); !error.empty()) live::log_error(error);
  if (!options.preset.empty())
    if (std::string error = controls.recall_preset(options.preset, 0.0, 0); !error.empty()) return error;
  for (const std::string& lfo : options.lfos)
    if (std::string error = controls.add_lfo(lfo); !error.empty()) return error;
  return "";
}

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
  Gpu gpu(options.shader_dir, p.width, p.height);
  if (!options.atlas_file.empty())
    if (error = gpu.patterns.load_user_brush(options.atlas_file); !error.empty()) return bad_input(error);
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
    // clock stands in for the steady clock (40 ms a frame), so fades and LFOs
    // move the same way on every render.
    const std::int64_t render_now_ns = static_cast<std::int64_t>(t * 40e6);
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
  std::unique_ptr<render::GlContext> context;
  render::WindowContext* window = nullptr;
  if (options.window) {
    render::WindowOptions window_options;
    window_options.width = p.width;
    window_options.height = p.height;
    window_options.fullscreen = options.fullscreen;
    window_options.monitor = options.monitor;
    window_options.title = "Cubism: " + options.style + " on " + options.input;
    auto opened = render::WindowContext::open(window_options, error);
    if (!opened) return {error.rfind("--monitor", 0) == 0 ? 2 : 1, error, {}};  // a monitor named that is not there: bad input
    window = opened.get();
    // Every style slices at any real t, so the window runs at the display's
    // refresh (not the input's rate) unless --fps says otherwise.
    if (options.fps <= 0 && window->refresh_rate() > 0) p.fps = window->refresh_rate();
    context = std::move(opened);
  } else {
    context = render::make_headless_context(error);
    if (!context) return {1, error, {}};
  }
  Gpu gpu(options.shader_dir, p.width, p.height);
  if (!options.atlas_file.empty())
    if (error = gpu.patterns.load_user_brush(options.atlas_file); !error.empty()) return bad_input(error);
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
    if (gpu.shaders.builds() == shown_builds && frozen == shown_frozen && filling == shown_filling) return;
    shown_builds = gpu.shaders.builds();
    shown_frozen = frozen;
    shown_filling = filling;
    messages.clear();
    for (const std::string& line : gpu.shaders.errors()) messages.push_back("shader: " + line);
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
    }
    // The output rate paces the loop: headless, and in a window whose swap
    // does not wait for vsync (a virtual display), which would otherwise
    // present as fast as it can and starve the analysis of its core.
    std::this_thread::sleep_until(next_deadline);
    if (Clock::now() - next_deadline > frame_period / 2) ++result.stats.missed_deadlines;  // the last frame ran long
    next_deadline = std::max(next_deadline + frame_period, Clock::now() - frame_period);
    const Clock::time_point now = Clock::now();
    if (now >= next_reload_check) {
      if (!options.shader_dir.empty()) gpu.shaders.reload();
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
      glBindFramebuffer(GL_FRAMEBUFFER, gpu.target.framebuffer());
      glClearColor(0, 0, 0, 1);
      glClear(GL_COLOR_BUFFER_BIT);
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
