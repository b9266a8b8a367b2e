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
#include <memory>
#include <span>
#include <string>

#include "live/log.hpp"
#include "render/control_panel.hpp"
#include "render/gl_context.hpp"

namespace cubism::render {

class RenderTarget;

// One preview: a picture, or a line saying why there is none.
struct Preview {
  const RenderTarget* picture = nullptr;
  const char* label = "";
  const char* absent = "";  // shown instead of a picture
};

// What the screen shows besides the panel, filled by the desk each frame.
struct PerformerView {
  std::array<Preview, 4> previews;        // shown, layer a, layer b, cued
  const char* audio = "none";             // the audio meter, until a show has audio
  std::span<const std::string> messages;  // shader errors, FROZEN, filling ...
  const live::RecentLog* log = nullptr;   // the log's last lines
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
  void draw_previews(const PerformerView& view, float x, float y, float width, float height);
  void draw_status(const PerformerView& view, const PanelStatus& status, float x, float y, float width, float height);

  std::unique_ptr<WindowContext> window_;
  WindowContext* output_ = nullptr;
  std::chrono::steady_clock::time_point last_draw_{};
  std::uint64_t draws_ = 0;
};

}  // namespace cubism::render
