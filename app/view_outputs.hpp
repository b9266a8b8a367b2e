// Several outputs (`--output SPEC`, repeatable; render/output_view.hpp):
// each shows a view of the show (the full picture, layer a or b alone, a
// region for one projector of a pair) through a mapping of its own, in a
// window on a monitor of its own and/or to a recording, a v4l2loopback
// node or render's file. All from the one frame loop on the one GL thread:
// each output's window is a context sharing the main one's textures, and
// every output draws from the pictures the loop composed, so no camera
// frame is uploaded again. GL thread only, but for open().
//
// Pacing: the show's own window (or its pacer, headless) paces the loop.
// The outputs' windows swap without waiting for vsync (interval 0): swaps
// on one thread each waiting for its own monitor's refresh would add up,
// two windows halving the rate. Their pictures may tear; the show's does not.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "app/failure.hpp"
#include "app/output_mapping.hpp"
#include "app/pipeline.hpp"
#include "app/show_outputs.hpp"
#include "render/gl_context.hpp"
#include "render/output_view.hpp"
#include "render/render_target.hpp"

namespace cubism::app {

class ViewOutputs {
 public:
  ViewOutputs();
  ~ViewOutputs();
  ViewOutputs(const ViewOutputs&) = delete;
  ViewOutputs& operator=(const ViewOutputs&) = delete;

  // Before the GL context: every spec parsed and its mapping read; bad
  // input (one line) when one is wrong or asks for what this run cannot
  // give (`live`: windows, record=, v4l2=; render: out= only).
  Failure open(const std::vector<std::string>& specs, bool live_run);
  // open()'s checks alone, before anything is opened (a bad spec refused before a window shows).
  static Failure check(const std::vector<std::string>& specs, bool live_run) { return ViewOutputs().open(specs, live_run); }
  bool empty() const { return entries_.empty(); }
  // A view of layer a or b: the mixer must draw the layers apart (Mixer::draw_layers_apart).
  bool wants_layers() const { return wants_layers_; }
  // What the mixer must draw apart for these views: the layers (a view of a
  // or b), and layer b whatever the crossfader (a view of b).
  void ask_layers_of(Mixer& mixer) const {
    if (wants_layers_) mixer.draw_layers_apart(true);
    if (wants_layer_b_) mixer.draw_layer_b_always(true);
  }

  // GL thread, the GL tools made: each output's window (sharing `main`'s
  // objects; null: headless, no windows asked for), passes and sinks, for
  // pictures of width x height at fps. Bad input when one cannot be had.
  Failure begin(GpuTools& tools, render::WindowContext* main, int width, int height, double fps,
                render::OutputPolicy policy);

  // Once a frame, after the show's own outputs: each output's view of
  // `picture` (the composed picture, before the show's --mapping) or of a
  // layer's (null: not drawn this frame; that output shows black), through
  // its mapping, to its window and sinks. The show's context is current after.
  Failure present(render::RenderTarget& picture, const render::RenderTarget* layer_a, const render::RenderTarget* layer_b);
  // Live, a few times a second: each mapping file read again if it changed.
  void check_in();
  Failure finish();
  void abort();

  // The picture each output got at the last present() (tests read them back), by spec.
  const std::vector<render::RenderTarget*>& shown() const { return shown_; }
  // Layer a's and b's pictures as a mixer drew them: layer a straight into
  // the picture when it was not drawn apart and b not drawn (all shown is a).
  static const render::RenderTarget* layer_a_of(const Mixer& mixer, render::RenderTarget& picture);
  static const render::RenderTarget* layer_b_of(const Mixer& mixer) { return mixer.layer_picture(1); }

 private:
  struct Entry;
  void show_in_window(Entry& entry, render::RenderTarget& picture);

  std::vector<std::unique_ptr<Entry>> entries_;
  std::vector<render::RenderTarget*> shown_;
  render::WindowContext* main_ = nullptr;
  bool watch_mappings_ = true;  // live: each output's mapping file read again when it changes
  bool wants_layers_ = false, wants_layer_b_ = false;
};

}  // namespace cubism::app
