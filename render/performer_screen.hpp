// A performer's screen (`live --control-monitor`): a window of its own, on
// another monitor or beside the output, with the previews (what is shown,
// layer a, layer b, the cued input), the tempo, the meters and the log on
// the left and the control panel, scrollable, on the right. The output
// window then shows the picture only.
//
// Both windows live on the GL thread; this one shares the output's objects
// (GLFW context sharing), so a preview is the picture's own texture drawn
// scaled, never a copy through the CPU. Its swap never waits for vsync (the
// output's paces the show), and it redraws at most kMaxRedrawsPerSecond.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include "live/log.hpp"
#include "render/control_panel.hpp"
#include "render/gl_context.hpp"

struct ImDrawList;

namespace cubism::render {

class RenderTarget;

// One preview: a picture, or a line saying why there is none.
struct Preview {
  const RenderTarget* picture = nullptr;
  const char* label = "";
  const char* absent = "";  // shown instead of a picture
};

// The audio meters' reading: the show's audio input (`live --audio-in`)
// fills it from the newest analysed block; the meters say "none" while
// `present` is false, never a level they were not given.
struct AudioLevels {
  bool present = false;
  bool connected = false;         // false: the device is being looked for (the meters hold at 0)
  float rms = 0.0f, peak = 0.0f;  // 0..1, through the automatic gain (audio::AudioFeatures::level, peak)
  float low = 0.0f, mid = 0.0f, high = 0.0f;  // the bands, 0..1, as the modulation sources see them
  bool onset = false, beat = false;  // lit for a moment after the analysis detected one
  float bpm = 0.0f;         // the detected tempo (0: none yet) ...
  float confidence = 0.0f;  // ... and aubio's confidence in it, 0..1
};

// The shown preview as this frame drew it, for what goes over it (the
// shard editor): where its picture is (window pixels; `has_picture` false
// when there is none), the previews window's draw list, whether the mouse
// is over that window with no other over it, and a place below the
// previews where another window may open without covering them.
struct ShownPreview {
  bool has_picture = false;
  float x = 0.0f, y = 0.0f, width = 0.0f, height = 0.0f;
  ImDrawList* draw_list = nullptr;
  bool hovered = false;
  float free_x = 0.0f, free_y = 0.0f;
};

// What the screen shows besides the panel, filled by the desk each frame.
struct PerformerView {
  std::array<Preview, 4> previews;        // shown, layer a, layer b, cued
  AudioLevels audio;                      // the audio meter
  std::span<const std::string> messages;  // shader errors, FROZEN, filling ...
  const live::RecentLog* log = nullptr;   // the log's last lines
  // Drawn after the screen's windows, in the same ImGui frame; empty: nothing.
  std::function<void(const ShownPreview&)> over_shown;
};

class PerformerScreen {
 public:
  static constexpr double kMaxRedrawsPerSecond = 30.0;

  // Opens it for `screen` (Kind::window: beside `output`; Kind::monitor:
  // fullscreen there), sharing `output`'s objects; nullptr and `error`
  // when it cannot be had (`bad_input`: the monitor is not there).
  static std::unique_ptr<PerformerScreen> open(const ControlScreen& screen, WindowContext& output, std::string& error,
                                               bool& bad_input);
  ~PerformerScreen();

  WindowContext& window() { return *window_; }
  // Draws the screen and swaps it, the output's context current again
  // after; appends what the panel asked for to `requests`. Skipped (false)
  // when it drew less than 1 / kMaxRedrawsPerSecond ago, unless `now`.
  bool draw(const PerformerView& view, ControlPanel& panel, const live::ParamSet& params, const PanelStatus& status,
            PanelRequests& requests, bool now = false);
  std::uint64_t draws() const { return draws_; }

 private:
  PerformerScreen() = default;
  void draw_previews(const PerformerView& view, float x, float y, float width, float height, ShownPreview& shown);
  void draw_status(const PerformerView& view, const PanelStatus& status, float x, float y, float width, float height);

  std::unique_ptr<WindowContext> window_;
  WindowContext* output_ = nullptr;
  std::chrono::steady_clock::time_point last_draw_{};
  std::uint64_t draws_ = 0;
};

}  // namespace cubism::render
