// The shards style's authoring tool in the live window (Dear ImGui): draw a
// line or an ellipse on the picture with the mouse at the current time,
// select one and drag its endpoints (or centre and axes) to set a keyframe
// there, delete keyframes and surfaces, choose the focus line, see the
// selected surface's keyframes (its swept path), save and reload the file.
//
// It edits its own copy of the shard set; when that changes, take_changed()
// says so once and the frame loop hands the set to the style (both on the
// GL thread). A drag edits the keyframe at the time it began, so a drag
// while the output time runs still sets one keyframe. GL thread only,
// between an ImGui NewFrame and Render.
#pragma once

#include <filesystem>
#include <string>

#include <glm/vec2.hpp>

#include "live/shard_set.hpp"

namespace cubism::render {

class ShardEditor {
 public:
  ShardEditor(live::ShardSet set, std::filesystem::path file);

  // Where the output picture is shown, in window pixels (letterboxed).
  struct Area {
    float x = 0, y = 0, width = 1, height = 1;
  };
  // One frame: the editor's window, the surfaces drawn over `picture`, and
  // the mouse on the picture, at the set's time `t`.
  void draw(double t, const Area& picture);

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
  void draw_window(double t);
  void draw_surfaces(double t, const Area& picture);
  void handle_mouse(double t, const Area& picture);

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
};

}  // namespace cubism::render
