// What both frame loops (session.cpp) and the installation's scenes
// (installation.cpp) are built from: a run's input, styles and parameters,
// validated; the GL objects; the mixer of layers and styles into a picture.
// The app layer's own; nothing outside app/ includes it.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "app/controls.hpp"
#include "app/failure.hpp"
#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "live/camera_params.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/mix.hpp"
#include "live/transport_params.hpp"
#include "live/param_set.hpp"
#include "live/slice_batch.hpp"
#include "live/style.hpp"
#include "live/time_controls.hpp"
#include "render/analysis_overlay.hpp"
#include "render/compositor.hpp"
#include "render/frame_ring.hpp"
#include "render/gl_context.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/shader_library.hpp"

namespace cubism::app {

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
  live::TransportParamIds transport_ids;
  std::unique_ptr<capture::FrameSource> source;
  // --transport (or a replayed log with transport lines): the clip's
  // transport, shared by the source (a capture::TransportSource) and the controls.
  std::shared_ptr<capture::ClipTransport> transport;
  std::unique_ptr<capture::FrameSource> second_source;  // --input2 (live: looped)
  capture::SourceInfo info;
  int width = 0, height = 0;  // the output's size (--size, else the input's)
  // What the styles draw: the output's size fitted to the input's aspect
  // (--fit; render::fit_rect), shown in the middle of the output
  // (RenderTarget::copy_centred_to). The output's own size where the
  // aspects agree, or stretched.
  int picture_width = 0, picture_height = 0;
  double fps = 25.0;
  int lookahead = 0;  // L, as the engine has it
  int past = 0;       // the cube's past: --past, grown to what the styles' ranges need (choose_past)
  // Every style's time controls, both layers' (the panel marks a value asked beyond the cube).
  std::vector<live::TimeControl> time_controls;
};

// The most output frames a run may be asked for (about a year at 60 fps).
inline constexpr std::int64_t kMaxFrames = 2'000'000'000;

// The options' own checks, before anything is opened: every number finite
// and in range, the folders read there, the files written writable (as
// live::resolve_output_file finds them). "" or one line naming the value.
std::string check_options(const SessionOptions& options);

// Validates `options` (check_options first), makes every style (both layers) and opens the input,
// or takes `input`, open already, where the caller has one (a view of a
// camera shared by an installation's scenes). `live_run`: the sources are
// paced at their rate (and a second input loops).
std::string prepare(const SessionOptions& options, bool live_run, Prepared& p,
                    std::unique_ptr<capture::FrameSource> input = nullptr);
// --wait-camera: `camera` (open, looking for its device) said to wait for
// `uri` now, with why it is not there (`missing`: the error its first try
// gave), and its first frame said as the camera's arrival. Both once; the
// frames pass through untouched.
std::unique_ptr<capture::FrameSource> waited_camera(std::unique_ptr<capture::FrameSource> camera,
                                                    const std::string& uri, const std::string& missing);
// Plays `clip` (open, unpaced, not looping) through a clip transport from
// now on: decodes it whole, makes p.transport and p.source, and p.info the
// play clock's (endless). "" or one line naming what is wrong.
std::string use_transport(Prepared& p, std::unique_ptr<capture::FrameSource> clip, bool live_run);

// The GL objects every picture of a run is drawn with: built once per GL
// context (a build compiles shaders), shared by every scene of an
// installation. GL thread only.
struct GpuTools {
  render::ShaderLibrary shaders;
  render::PatternLibrary patterns;
  render::Renderer renderer;
  render::Compositor compositor;
  render::AnalysisOverlay overlay;

  explicit GpuTools(const std::string& shader_dir)
      : shaders(shader_dir), renderer(shaders), compositor(shaders), overlay(shaders) {}
};

// One engine's cube on the GPU and the picture drawn from it. GL thread only.
struct Gpu {
  GpuTools& tools;
  render::FrameRing ring;
  render::FrameRing second_ring;  // --input2's frames
  double second_shift = 0.0;      // the second stream's frame for cube time t is t + second_shift
  bool second_aligned = false;
  render::RenderTarget target;

  // `reserved`: the input's ring made already (fits_gl_limits), kept so it
  // is made once; empty, it is made at the first frame.
  Gpu(GpuTools& gl_tools, int width, int height, render::FrameRing reserved = {})
      : tools(gl_tools), ring(std::move(reserved)), target(width, height) {}

  // For another engine's cube: its textures kept (reused when the sizes match).
  void reset() {
    ring.reset();
    second_ring.reset();
    second_shift = 0.0;
    second_aligned = false;
  }

  // Uploads the frames that arrived. Live pairs the streams by their newest
  // frames (two cameras start and run apart); render frame for frame.
  // No further than frame `upto` (the newest the frame's time was chosen by).
  void sync(const live::Engine& engine, bool live_run, std::int64_t upto = std::numeric_limits<std::int64_t>::max());
  bool has_second() const { return second_ring.texture() != 0 && second_ring.newest() >= second_ring.oldest(); }
  void draw(const live::SliceBatch& batch, render::RenderTarget& into) {
    tools.renderer.draw(batch, ring, tools.patterns, into, has_second() ? &second_ring : nullptr, second_shift);
  }
  // `--show analysis`: the fields of the frame nearest t, over the frame just drawn.
  void draw_overlay(const live::FrameAnalysis& analysis, const live::AnalysisParamIds& ids,
                    const live::ParamSnapshot& snapshot);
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

live::EngineOptions engine_options_for(const SessionOptions& options, const Prepared& p);

// The style's batch for output time t, timed as the slice stage and counted.
void slice_frame(const live::Style& style, double t, double beats, const live::ParamSnapshot& snapshot, const Gpu& gpu,
                 const Prepared& p, live::StageTimes& times, live::SliceBatch& batch, DrawnCounts& drawn);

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
    // Room for as many sprites as the renderer's buffers first hold: a
    // count that climbs after the warm-up (the impressionist's strokes, as a
    // long past fills) then allocates nothing in the frame loop.
    for (LayerState& layer : layers_) {
      layer.batch.sprites.reserve(render::Renderer::kFirstSprites);
      layer.outgoing_batch.sprites.reserve(render::Renderer::kFirstSprites);
    }
  }

  // Takes in the style switches the engine has caught up. `now_ns` is the
  // clock a freeze's release fades on (the steady clock live, the render
  // clock offline); `show_ns` the one a switch's crossfade runs on: the
  // render clock of the output time shown (show_clock_ns), live as offline,
  // so that a replay of the control log, which holds the shown times but
  // not the steady clock, crossfades exactly as the show did.
  // Returns what each layer (a, b) switched to at this frame, if it did.
  std::array<std::optional<std::size_t>, 2> update(std::int64_t now_ns, std::int64_t show_ns,
                                                   const live::ParamSnapshot& snapshot);

  // Live: a freeze was released at now_ns; the picture shown last fades out
  // over post.freeze_release (0: back to live at once).
  void release_freeze(std::int64_t now_ns);

  std::size_t shown_style(std::size_t layer = 0) const { return layers_[layer].shown; }

  // Live, before the first frame: the pictures a style switch crossfades
  // (each layer's, its outgoing style's, a freeze's) made now, and the
  // compositor drawn once, so the first switch makes nothing and compiles
  // nothing (the driver builds a program at its first use) in its frame.
  void warm_up();

  // Live: the picture faded to while no input frame comes (`--outage-still`).
  void set_still(const capture::PixelBuffer& picture);
  // Live, every frame: whether the input has gone quiet (no frame for a second); the still fades in and out over a second.
  void input_quiet(bool quiet, double elapsed_seconds);

  // Slices every style the frame at t shows (timed as the slice stage).
  // Render starts the next ingest only after this, so what a style shows
  // never depends on how far that ingest has got.
  void slice(double t, double beats, const live::ParamSnapshot& snapshot, live::StageTimes& times, DrawnCounts& drawn);

  // Draws what slice() cut into gpu.target (and layer b apart, if asked always).
  void draw();
  // A layer's own picture from the last draw() (a performer's preview);
  // null when it was not drawn apart: layer a straight into the target (which
  // then shows it), layer b off or faded out.
  const render::RenderTarget* layer_picture(std::size_t layer) const {
    return layer < 2 && layers_[layer].drawn_apart ? layers_[layer].picture.get() : nullptr;
  }
  // Live, a performer's screen: layer a drawn into a picture of its own
  // whenever b shows too (not straight into the target, b laid over it).
  void draw_layers_apart(bool apart) { layers_apart_ = apart; }
  // An output showing layer b alone (--output view=b): b sliced and drawn
  // apart every frame, also while the crossfader is at a (the mix then shows
  // a alone, as it would).
  void draw_layer_b_always(bool always) { b_always_ = always; }

 private:
  struct LayerState {
    std::size_t shown = 0;
    std::optional<std::size_t> from;  // the style switched away from, while the crossfade lasts
    std::int64_t since_ns = 0;
    float weight = 1.0f;              // the shown style's share
    live::SliceBatch batch, outgoing_batch;
    std::unique_ptr<render::RenderTarget> picture, outgoing;
    bool drawn_apart = false;  // `picture` holds this layer from the last draw()
  };

  // A picture of the output's size, made the first time it is needed (a switch, layer b, a release).
  render::RenderTarget& ensure(std::unique_ptr<render::RenderTarget>& target);

  // What the mix shows, into gpu.target.
  void draw_shown();
  // A layer's picture (its outgoing style's beside it while they crossfade).
  const render::RenderTarget* draw_layer(std::size_t index, const render::RenderTarget*& outgoing, float& weight);

  live::Engine& engine_;
  Gpu& gpu_;
  const Prepared& p_;
  LayerState layers_[2];
  live::MixSettings mix_;
  bool show_b_ = false, direct_ = true, layers_apart_ = false, b_always_ = false;
  std::unique_ptr<render::RenderTarget> held_, still_;
  float still_weight_ = 0.0f;
  std::int64_t held_since_ns_ = -1;
  float held_weight_ = 0.0f;
};

// The layer and catalog index a style action names ("b.NAME" or "b.": layer
// b); an empty name: the style after the one shown. Empty: no such style.
std::optional<std::pair<std::size_t, std::size_t>> style_for_action(std::string_view target, const live::Engine& engine);

// Asks the engine for the style a style action names (style_for_action),
// and carries it out at once where no analysis thread runs (render). The
// layer and index asked for, if any.
std::optional<std::pair<std::size_t, std::size_t>> request_style_switch(std::string_view style, live::Engine& engine,
                                                                        std::int64_t from = -1);

// The render clock at output time t (input frames at `fps`): render's
// stand-in for the steady clock (app/render_show.cpp), and the clock a
// style switch's crossfade runs on in both loops.
inline std::int64_t show_clock_ns(double t, double fps) {
  const double seconds = t / (fps > 0.0 && fps < 1e6 ? fps : 25.0);
  return static_cast<std::int64_t>(seconds * 1e9);
}

// What every loop adds to the engine before it starts: layer b, the second input, crossfaded switches.
void prepare_engine(live::Engine& engine, Prepared& p);

// A run's GL context: a window as `options` say (fullscreen on a monitor)
// or, without `in_window`, headless. Without a context, `failure` says why:
// bad input where it is what was asked for (a monitor that is not there).
struct OpenedContext {
  std::unique_ptr<render::GlContext> context;
  render::WindowContext* window = nullptr;  // the context, when it is a window
  Failure failure;
};
OpenedContext open_context(bool in_window, const render::WindowOptions& options);

// GL thread, before the first frame: whether the current context can hold
// the run's pictures (the output size) and its frame ring (the input's size,
// `ring_layers` deep). Beyond its limits is bad input, said in one line.
// The ring is made here, into `ring`, for the run's Gpu to keep (made once).
Failure fits_gl_limits(const Prepared& p, std::size_t ring_layers, render::FrameRing& ring);

// Controls every run shares: presets of the style, LFOs from the command line.
std::string prepare_controls(const SessionOptions& options, Controls& controls);

}  // namespace cubism::app
