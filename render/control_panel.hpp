// The performer's panel (Dear ImGui), generated from the ParamSet
// declarations: one section per name prefix, a slider per parameter with its
// ".var" partner beside it, a learn and an LFO button per parameter, the
// style switch, the presets, the tempo, the engine's counters and the
// MIDI/OSC monitor.
//
// The panel never writes a parameter: what the performer asks for comes back
// as PanelRequests, which the frame loop hands to the one door (the control
// router), so a GUI move is logged and replayed like any other change.
// GL thread only, between an ImGui NewFrame and Render (a WindowContext's
// begin_gui/end_frame, or an OffscreenGui).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "live/param_set.hpp"
#include "live/time_controls.hpp"

namespace cubism::render {

// What the panel shows besides the parameters; filled by the frame loop each frame.
struct PanelStatus {
  std::string_view style;                      // active style
  std::string_view style_b;                    // layer b's active style; empty: no layer b
  std::span<const std::string_view> styles;    // every style, in catalog order
  std::span<const std::string> presets;        // presets of the active style
  int lookahead = 0;                           // frames
  double output_fps = 0.0;                     // presented frames per second, measured
  double input_fps = 0.0;
  std::int64_t frames_in = 0, frames_out = 0, dropped = 0;
  double control_latency_ms = 0.0;             // median so far; 0: none measured
  bool frozen = false;
  bool fullscreen = false;
  // Tempo.
  double bpm = 120.0;
  double beats = 0.0;                          // beats since the reference; the fraction is the phase
  std::string_view tempo_source;               // "tap", "MIDI clock", "none"
  // Controllers.
  std::optional<live::ParamId> learning;       // the parameter waiting for a control
  std::span<const std::string_view> monitor;   // the last device events, oldest first
  std::uint64_t midi_events = 0, osc_events = 0, hid_events = 0, bad_events = 0, coalesced = 0;
  std::string_view preset_message;             // the outcome of the last preset save or recall
  std::string_view key_hints;                  // the keyboard shortcuts, one line
  // The run has a clip transport (--transport): its section has the
  // restart, set-cue and jump buttons (kTransportCues cue points).
  bool transport = false;
};

inline constexpr int kTransportCues = 8;  // capture::ClipTransport::kCues

// How far a time control's value reaches from t, and whether the cube keeps
// that much (docs/architecture.md, "Time"): a value set raw (--set, a
// preset, OSC /raw) can ask for more than the usable range, and the picture
// then holds the cube's end instead.
struct RingReach {
  bool beyond = false;  // further than the cube keeps
  bool back = true;     // into the past (else ahead, into the look-ahead)
  int frames = 0;       // how far that way, whole frames (rounded up)
  int keeps = 0;        // what the cube keeps that way (its past, or the look-ahead)
};
RingReach ring_reach(const live::TimeControl& control, double value, int past, int lookahead);

// A beat-synced LFO as the panel edits it (mirrors the controllers' Lfo).
struct PanelLfo {
  int shape = 0;           // index into lfo_shape_names()
  double depth = 0.25;     // 0..1 of the range, either side of the base
  double division = 1.0;   // beats per cycle
};

// What the performer asked for during one frame of the panel. clear() keeps capacity.
struct PanelRequests {
  std::vector<std::pair<live::ParamId, double>> changes;  // in the parameter's own units
  std::optional<live::ParamId> learn;
  bool cancel_learn = false;
  std::optional<std::size_t> style;                       // index into PanelStatus::styles
  std::optional<std::size_t> preset;                      // index into PanelStatus::presets
  std::optional<std::string_view> save_preset;            // a name; valid until the next draw
  double preset_fade_seconds = 0.0;                       // crossfade time for a recall
  std::optional<std::pair<live::ParamId, std::optional<PanelLfo>>> lfo;  // set or remove
  bool tap = false;
  bool toggle_freeze = false;
  bool toggle_fullscreen = false;
  // The clip transport's actions: restart, set cue point N here, jump to cue point N.
  bool restart = false;
  std::optional<int> set_cue, jump_cue;  // 0 .. kTransportCues - 1

  void clear();
  bool empty() const;
};

std::span<const char* const> lfo_shape_names();

// A box of message lines at the top-left (shader errors, FROZEN, filling ...), mouse-transparent.
void draw_messages(std::span<const std::string> lines);  // "sine", "triangle", "square", "saw"

class ControlPanel {
 public:
  explicit ControlPanel(const live::ParamSet& params);

  // Draws the panel (when visible) over the picture, a window of its own
  // the performer moves, and appends what was asked for to `requests`.
  void draw(const live::ParamSet& params, const PanelStatus& status, PanelRequests& requests);
  // Draws it fixed in (x, y, width, height), window pixels, on a performer's
  // screen, whether visible or not: the active styles' parameters (layer a's
  // and b's) and the shared ones (mix, post, ...), every section open, scrolled
  // when they do not fit.
  void draw_in(const live::ParamSet& params, const PanelStatus& status, PanelRequests& requests, float x, float y,
               float width, float height);

  bool visible() const { return visible_; }
  void set_visible(bool visible) { visible_ = visible; }
  void toggle_visible() { visible_ = !visible_; }
  // An LFO the frame loop confirmed, shown on the parameter's LFO button.
  void show_lfo(live::ParamId id, std::optional<PanelLfo> lfo);
  // The styles' time controls (both layers') and what the cube keeps, once
  // before drawing: a control whose asked value (ParamSet::asked) reaches
  // beyond the cube is marked (a warning colour, a line under it) while it does.
  void set_time_controls(std::span<const live::TimeControl> controls, int past, int lookahead);
  // The line a parameter is marked with after the last draw ("-4.8 s
  // reaches 120 frames back; the cube keeps 60"); empty while it is not.
  std::string_view reach_note(live::ParamId id) const;

  // Where the last draw placed a parameter's slider, in window pixels
  // (top-left, bottom-right); tests move the mouse there.
  struct Rect {
    float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool shown = false;
  };
  Rect slider_rect(live::ParamId id) const { return rects_[static_cast<std::size_t>(id)]; }
  Rect learn_rect(live::ParamId id) const { return learn_rects_[static_cast<std::size_t>(id)]; }
  Rect preset_name_rect() const { return preset_name_rect_; }  // the new preset's name field
  // The transport section's buttons (shown only with a transport): restart,
  // set cue point n, jump to cue point n.
  Rect restart_rect() const { return restart_rect_; }
  Rect set_cue_rect(int n) const { return set_cue_rects_[static_cast<std::size_t>(n)]; }
  Rect jump_rect(int n) const { return jump_rects_[static_cast<std::size_t>(n)]; }

 private:
  struct Section {
    std::string title;
    std::vector<live::ParamId> means;  // parameters drawn as rows (".var" partners ride along)
  };
  void begin_draw();
  void draw_contents(const live::ParamSet& params, const PanelStatus& status, PanelRequests& requests, bool docked);
  void draw_parameter(const live::ParamSet& params, live::ParamId id, const PanelStatus& status,
                      PanelRequests& requests);
  void draw_slider(const live::ParamSet& params, live::ParamId id, float width, PanelRequests& requests);
  void draw_lfo_popup(const live::ParamSet& params, live::ParamId id, PanelRequests& requests);
  void draw_transport_buttons(PanelRequests& requests);
  // Each time control's mark, made again where its asked value changed (no allocation).
  void refresh_reach(const live::ParamSet& params);

  bool visible_ = true;
  std::vector<Section> sections_;
  std::vector<std::string> formats_;  // printf format per parameter, with its unit
  std::vector<Rect> rects_, learn_rects_;
  Rect preset_name_rect_;
  Rect restart_rect_;
  std::array<Rect, kTransportCues> set_cue_rects_{}, jump_rects_{};
  std::vector<std::optional<PanelLfo>> lfos_;
  std::vector<PanelLfo> lfo_edits_;
  std::array<char, 64> preset_name_{};
  float fade_seconds_ = 0.0f;
  struct ReachMark {
    bool timed = false;  // a time control: `control` is its
    live::TimeControl control;
    double asked = 0.0;   // the value `note` was made for
    bool made = false;
    bool beyond = false;
    std::array<char, 112> note{};
  };
  std::vector<ReachMark> reach_;  // by parameter
  int past_ = 0, lookahead_ = 0;
};

// Dear ImGui with its OpenGL 3 backend on whatever context is current and no
// window system: tests and benchmarks draw the panel into a RenderTarget and
// feed it mouse input by hand. One at a time; not alongside a WindowContext.
class RenderTarget;
class GuiLayer;
class OffscreenGui {
 public:
  OffscreenGui(int width, int height);
  ~OffscreenGui();
  OffscreenGui(const OffscreenGui&) = delete;
  OffscreenGui& operator=(const OffscreenGui&) = delete;

  // Mouse state for the next frame, in pixels from the top-left.
  void set_mouse(float x, float y, bool down);
  void new_frame(float seconds_since_last);
  // Renders what was drawn since new_frame() over the target's contents,
  // through the same cache as the window (GuiLayer).
  void render(RenderTarget& target);
  std::uint64_t redraws() const;

 private:
  int width_, height_;
  std::unique_ptr<GuiLayer> layer_;
};

}  // namespace cubism::render
