// The shards style's authoring tool in the live window (Dear ImGui): draw a
// line or an ellipse on the picture with the mouse at the current time,
// select one and drag its endpoints (or centre and axes) to set a keyframe
// there, delete keyframes and surfaces, choose the focus line, see the
// selected surface's keyframes (its swept path), save and reload the file.
//
// It edits its own copy of the shard set; when that changes, take_changed()
// says so once and the frame loop hands the set to the style (both on the
// GL thread). A drag edits the keyframe at the time it began, so a drag
// while the output time runs still sets one keyframe. It steps and scrubs
// the output time (a freeze at a chosen time, within what the ring holds)
// and snaps the selected line onto the strongest edge near it. GL thread
// only, between an ImGui NewFrame and Render.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include <glm/vec2.hpp>

#include "live/shard_set.hpp"

struct ImDrawList;

namespace cubism::render {

class ShardEditor {
 public:
  ShardEditor(live::ShardSet set, std::filesystem::path file);

  // Where the output picture is shown, in window pixels (letterboxed).
  struct Area {
    float x = 0, y = 0, width = 1, height = 1;
  };
  // The output time as the frame loop holds it, in cube frames: what is
  // shown, and the span a step or scrub may reach.
  struct Timeline {
    double shown = 0.0;
    double earliest = 0.0, latest = 0.0;
    bool frozen = false;
  };
  // Where the surfaces go and when the mouse is on the picture. By default
  // the overlay: behind every ImGui window, over the picture itself, the
  // mouse on it where no window covers it. The performer's screen: into
  // the window that shows the picture's preview (`surfaces`, clipped to
  // the picture), the mouse on it while that window is `hovered` (no
  // other over it); the editor's own window first opens at `window_x, window_y`.
  struct Canvas {
    ImDrawList* surfaces = nullptr;
    bool hovered = false;
    float window_x = 10.0f, window_y = 10.0f;
  };
  // One frame: the editor's window, the surfaces drawn over `picture`, and
  // the mouse on the picture, at the set's time `t`.
  void draw(double t, const Area& picture, const Timeline& timeline, const Canvas& canvas);
  void draw(double t, const Area& picture, const Timeline& timeline);  // the overlay
  void draw(double t, const Area& picture);  // no timeline (it cannot step)
  // What the last draw asked of the output time, once each: hold at this
  // cube time (a step or a scrub), or play on from live.
  std::optional<double> take_seek();
  bool take_play();
  // Steps the output time by `frames` from what `timeline` shows (a seek).
  void step(const Timeline& timeline, double frames);

  // How the editor finds the strongest edge near a line in the picture at
  // the current time (the frame loop gives it one: live::snap_to_edge on
  // the shown frame); empty: no frame to look at.
  using EdgeSnapper = std::function<std::optional<live::LineKey>(const live::LineKey&)>;
  void set_edge_snapper(EdgeSnapper snapper) { snapper_ = std::move(snapper); }
  // The selected line, moved onto that edge: a keyframe at t. False with no
  // line selected or no snapper.
  bool snap_selected(double t);

  bool visible() const { return visible_; }
  void set_visible(bool visible) { visible_ = visible; }
  void toggle_visible() { visible_ = !visible_; }

  const live::ShardSet& set() const { return set_; }
  bool take_changed();
  const std::string& message() const { return message_; }

  // The editing steps the mouse and buttons take, for tests and scripts.
  enum class Tool { select, draw_line, draw_ellipse };
  void set_tool(Tool tool) { tool_ = tool; }
  int selected_line() const { return selected_line_; }
  int selected_ellipse() const { return selected_ellipse_; }
  std::string save();
  std::string reload();

 private:
  enum class Handle { none, line_a, line_b, ellipse_centre, ellipse_axes };
  glm::dvec2 to_output(glm::vec2 window, const Area& picture) const;
  glm::vec2 to_window(glm::dvec2 output, const Area& picture) const;
  void draw_window(double t, const Timeline& timeline, const Canvas& canvas);
  void draw_surfaces(double t, const Area& picture, const Canvas& canvas);
  void handle_mouse(double t, const Area& picture, const Canvas& canvas);

  live::ShardSet set_;
  std::filesystem::path file_;
  std::string file_text_;
  bool visible_ = true;
  bool changed_ = false;
  Tool tool_ = Tool::select;
  int selected_line_ = -1, selected_ellipse_ = -1;
  // A drag in progress.
  Handle dragging_ = Handle::none;
  bool drawing_ = false;
  glm::dvec2 drag_start_{0.0};
  double drag_time_ = 0.0;
  std::string message_;
  std::optional<double> seek_;
  bool play_ = false;
  EdgeSnapper snapper_;
};

}  // namespace cubism::render
