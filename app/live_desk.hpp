// The performer's side of `live`: the shown time (the live clock with its
// freeze, stepping and scrubbing) and, in a window, the keys, the control
// panel, the shard editor and the messages over the picture. What the
// performer asks for goes through the one door (Controls) or to the time.
// GL thread only.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "app/controls.hpp"
#include "app/failure.hpp"
#include "app/scene.hpp"
#include "controllers/control_router.hpp"
#include "live/clock.hpp"
#include "render/control_panel.hpp"
#include "render/gl_context.hpp"
#include "live/log.hpp"
#include "render/output.hpp"
#include "render/performer_screen.hpp"
#include "render/mapping_editor.hpp"
#include "render/shard_editor.hpp"

namespace cubism::app {

class OutputMapping;

// The shown time: t = N - L, held by a freeze, moved by a step or a seek.
class LiveTime {
 public:
  LiveTime(int lookahead, int past, double input_fps) : clock_(lookahead, past, input_fps) {}

  void toggle_freeze() { frozen_ = !frozen_; }
  void freeze(bool frozen) { frozen_ = frozen; }
  // A freeze at `frames` from the time shown (keys , and .), clamped to what the ring holds.
  void step(double frames) { seek(std::round(timeline_.shown) + frames); }
  void seek(double t) { seek_to_ = t; }
  void play_on() { play_on_ = true; }

  // The time to show, given the newest analysed frame and the seconds since
  // the last frame; empty while the look-ahead fills. A seek freezes there.
  std::optional<double> next(std::int64_t newest, double elapsed_seconds, std::int64_t last);
  bool frozen() const { return frozen_; }
  // The clock's own view of it (frozen by this frame's freeze or seek).
  bool clock_frozen() const { return clock_.frozen(); }
  const render::ShardEditor::Timeline& timeline() const { return timeline_; }
  std::int64_t caught_up() const { return clock_.caught_up(); }
  std::int64_t held() const { return clock_.held(); }

 private:
  live::LiveClock clock_;
  bool frozen_ = false, play_on_ = false;
  std::optional<double> seek_to_;
  render::ShardEditor::Timeline timeline_;
};

// The figures the panel shows that the desk cannot see itself.
struct DeskFigures {
  std::int64_t frames_out = 0;
  double output_fps = 0.0;
  int lookahead = 0;
  // The audio meter's levels: the show's audio input fills them; without
  // one they stay absent and the meter says "none".
  render::AudioLevels audio;
};

class LiveDesk {
 public:
  // `window` null: headless (no keys, no panel). The panel and the editor
  // draw over the picture through `window_output`.
  LiveDesk(Scene& scene, LiveTime& time, render::WindowContext* window, render::WindowOutput* window_output,
           const SessionOptions& options);

  // Before each frame: the window's events, the keys' actions, what the
  // panel asked for last frame. False once the performer quits.
  bool poll();
  // The messages over the picture (shader errors, the freeze, the look-ahead
  // filling), rebuilt only when one of them changes.
  void update_messages(bool filling);
  // The frame at t (at `beats`) is about to be drawn; the panel will show `figures`.
  void showing(double t, double beats, const DeskFigures& figures);
  // P was pressed since the last call.
  bool take_snapshot_request() { return std::exchange(snapshot_requested_, false); }

  // `--control-monitor`: the panel in a performer's screen of its own
  // (render/performer_screen.hpp), the output window showing the picture
  // only; Kind::overlay keeps it over the picture (its note, if any, is
  // logged). Bad input when the monitor is not there. After construction,
  // before the first frame. When the screen goes mid-show (its window
  // closed, its monitor unplugged) the panel and the shard editor come
  // back over the picture, one line in the log says so, and the show goes
  // on: what the performer set is the desk's, not the window's.
  Failure open_control_screen(const render::ControlScreen& screen);
  // The cued input's picture on the performer's screen; null: "nothing
  // cued". It must stay valid until the next call (or the desk's end).
  void show_cued(const render::RenderTarget* picture) { cued_ = picture; }
  // The picture shown where it is not the scene's own (an input bank's);
  // null: the scene's. As show_cued, valid until the next call.
  void show_picture(const render::RenderTarget* picture) { shown_picture_ = picture; }
  // An input bank's: the layer previews are `layers`' (the shown input's
  // scene; null: the desk's own scene), layer b's `b_input` where layer b
  // has an input of its own (null: none). As show_cued, valid until the next call.
  void show_layers(const Scene* layers, const render::RenderTarget* b_input) {
    layers_ = layers;
    b_input_ = b_input;
  }
  // What the performer's screen previews (shown, layer a, layer b, cued),
  // of the pictures the last frame drew: its next poll() draws these.
  std::array<render::Preview, 4> previews() const;
  render::PerformerScreen* performer_screen() { return performer_.get(); }
  // `--mapping`: M shows the mapping editor over the picture (render/mapping_editor.hpp); its
  // edits go to `mapping` as they are made. After construction; `mapping` outlives the desk.
  void edit_mapping(OutputMapping& mapping);

 private:
  void press(int key);
  void take_panel_requests();
  void fill_panel_status();
  void draw_overlay();
  static std::string style_caption(std::size_t style);
  void draw_performer_screen();
  void close_control_screen(const char* why);
  // The editor over the picture: the overlay's letterbox, or the performer's preview of it.
  void draw_shard_editor(const render::ShardEditor::Area& area, const render::ShardEditor::Canvas& canvas);
  void draw_mapping_editor(float x, float y, float width, float height);

  Scene& scene_;
  Controls& controls_;
  LiveTime& time_;
  render::WindowContext* window_;
  render::WindowOutput* window_output_;
  const SessionOptions& options_;
  bool quit_ = false, snapshot_requested_ = false;
  double shown_t_ = 0.0, shown_beats_ = 0.0;
  DeskFigures figures_;

  std::unique_ptr<render::ControlPanel> panel_;
  render::PanelStatus panel_status_;
  render::PanelRequests panel_requests_;
  std::vector<std::string_view> style_names_;
  std::array<std::string_view, controllers::ControlRouter::kMonitorLines> monitor_lines_{};
  std::string key_hints_;

  // The shard editor, over the picture while a style that offers a shard
  // set to edit shows (Style::editing); its edits go to that style on both
  // layers (on this thread).
  std::unique_ptr<render::ShardEditor> shard_editor_;
  // The mapping editor (M, with --mapping), and the mapping its edits go to.
  std::unique_ptr<render::MappingEditor> mapping_editor_;
  OutputMapping* mapping_ = nullptr;

  // The performer's screen, when it has one; what it shows.
  std::unique_ptr<render::PerformerScreen> performer_;
  render::PerformerView view_;
  live::RecentLog recent_log_;
  const render::RenderTarget* cued_ = nullptr;
  const render::RenderTarget* shown_picture_ = nullptr;
  const Scene* layers_ = nullptr;
  const render::RenderTarget* b_input_ = nullptr;

  std::vector<std::string> messages_;
  std::uint64_t shown_builds_ = ~std::uint64_t{0};
  bool shown_frozen_ = false, shown_filling_ = false;
  std::size_t shown_style_ = 0;  // the style the caption names (--cycle-styles)
};

}  // namespace cubism::app
