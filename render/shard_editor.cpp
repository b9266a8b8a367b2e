// The shard editor: see shard_editor.hpp.
#include "render/shard_editor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include <glm/geometric.hpp>
#include <imgui.h>

namespace cubism::render {
namespace {

constexpr float kGrab = 10.0f;  // pixels from a handle that pick it
constexpr double kPi = 3.14159265358979323846;

ImU32 colour(int r, int g, int b, int a = 255) { return IM_COL32(r, g, b, a); }

float distance_to_segment(glm::vec2 p, glm::vec2 a, glm::vec2 b) {
  const glm::vec2 d = b - a;
  const float length2 = glm::dot(d, d);
  const float u = length2 > 0.0f ? std::clamp(glm::dot(p - a, d) / length2, 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + u * d));
}

}  // namespace

ShardEditor::ShardEditor(live::ShardSet set, std::filesystem::path file)
    : set_(std::move(set)), file_(std::move(file)), file_text_(file_.string()) {}

bool ShardEditor::take_changed() {
  const bool was = changed_;
  changed_ = false;
  return was;
}

glm::dvec2 ShardEditor::to_output(glm::vec2 window, const Area& picture) const {
  return {(window.x - picture.x) / picture.width, (window.y - picture.y) / picture.height};
}

glm::vec2 ShardEditor::to_window(glm::dvec2 output, const Area& picture) const {
  return {picture.x + static_cast<float>(output.x) * picture.width, picture.y + static_cast<float>(output.y) * picture.height};
}

std::string ShardEditor::save() {
  file_ = file_text_;
  if (file_.empty()) return message_ = "no file to save to";
  const std::string error = set_.save(file_);
  message_ = error.empty() ? "saved " + file_.string() : error;
  return error;
}

std::string ShardEditor::reload() {
  file_ = file_text_;
  live::ShardSet loaded;
  if (std::string error = live::ShardSet::load(file_, loaded); !error.empty()) {
    message_ = error + " (kept what was there)";
    return error;
  }
  set_ = std::move(loaded);
  selected_line_ = selected_ellipse_ = -1;
  changed_ = true;
  message_ = "loaded " + file_.string();
  return {};
}

std::optional<double> ShardEditor::take_seek() { return std::exchange(seek_, std::nullopt); }
bool ShardEditor::take_play() { return std::exchange(play_, false); }

void ShardEditor::step(const Timeline& timeline, double frames) {
  seek_ = std::clamp(std::round(timeline.shown) + frames, timeline.earliest, std::max(timeline.earliest, timeline.latest));
}

bool ShardEditor::snap_selected(double t) {
  if (selected_line_ < 0 || selected_line_ >= static_cast<int>(set_.lines.size()) || !snapper_) return false;
  live::SweptLine& line = set_.lines[static_cast<std::size_t>(selected_line_)];
  const live::LineKey here = line.at(t);
  const std::optional<live::LineKey> snapped = snapper_(here);
  if (!snapped) {
    message_ = "no frame to snap to yet";
    return false;
  }
  live::LineKey key = *snapped;
  key.t = t;
  line.set_key(key);
  changed_ = true;
  message_ = key.a == here.a && key.b == here.b ? "no stronger edge near the line" : "snapped to the edge";
  return true;
}

void ShardEditor::draw(double t, const Area& picture) { draw(t, picture, Timeline{}, Canvas{}); }
void ShardEditor::draw(double t, const Area& picture, const Timeline& timeline) {
  draw(t, picture, timeline, Canvas{});
}

void ShardEditor::draw(double t, const Area& picture, const Timeline& timeline, const Canvas& canvas) {
  if (!visible_) {  // a release while hidden is never seen: forget any drag
    dragging_ = Handle::none;
    drawing_ = false;
    return;
  }
  draw_window(t, timeline, canvas);
  draw_surfaces(t, picture, canvas);
  handle_mouse(t, picture, canvas);
}

void ShardEditor::draw_window(double t, const Timeline& timeline, const Canvas& canvas) {
  ImGui::SetNextWindowPos(ImVec2(canvas.window_x, canvas.window_y), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(380, 0), ImGuiCond_FirstUseEver);
  if (!ImGui::Begin("Shard editor (E)", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::End();
    return;
  }
  ImGui::Text("t = %.2f %s, %zu lines, %zu ellipses", t, set_.unit == live::ShardSet::Unit::seconds ? "s" : "frames",
              set_.lines.size(), set_.ellipses.size());
  int tool = static_cast<int>(tool_);
  ImGui::RadioButton("select", &tool, 0);
  ImGui::SameLine();
  ImGui::RadioButton("draw line", &tool, 1);
  ImGui::SameLine();
  ImGui::RadioButton("draw ellipse", &tool, 2);
  tool_ = static_cast<Tool>(tool);

  // The output time: step a frame, scrub through what the ring holds, play on.
  if (timeline.latest > timeline.earliest) {
    if (ImGui::ArrowButton("##back", ImGuiDir_Left)) step(timeline, -1.0);
    ImGui::SameLine();
    if (ImGui::ArrowButton("##forward", ImGuiDir_Right)) step(timeline, 1.0);
    ImGui::SameLine();
    float shown = static_cast<float>(timeline.shown);
    ImGui::SetNextItemWidth(200.0f);
    if (ImGui::SliderFloat("##time", &shown, static_cast<float>(timeline.earliest), static_cast<float>(timeline.latest),
                           "frame %.1f"))
      seek_ = std::round(static_cast<double>(shown));
    ImGui::SameLine();
    if (timeline.frozen) {
      if (ImGui::Button("play")) play_ = true;
    } else {
      ImGui::TextDisabled("live");
    }
  }

  if (selected_line_ >= 0 && selected_line_ < static_cast<int>(set_.lines.size())) {
    live::SweptLine& line = set_.lines[static_cast<std::size_t>(selected_line_)];
    ImGui::Text("line %d: %zu keyframes%s", selected_line_, line.keys.size(), set_.focus == selected_line_ ? ", focus" : "");
    if (ImGui::Button("key here")) {
      line.set_key(line.at(t));
      changed_ = true;
    }
    ImGui::SameLine();
    if (ImGui::Button("delete key here")) changed_ |= line.remove_key(t);
    ImGui::SameLine();
    if (ImGui::Button("snap to edge")) snap_selected(t);
    ImGui::SameLine();
    if (ImGui::Button("focus")) {
      set_.focus = selected_line_;
      changed_ = true;
    }
    ImGui::SameLine();
    if (ImGui::Button("delete line")) {
      set_.remove_line(static_cast<std::size_t>(selected_line_));
      selected_line_ = -1;
      changed_ = true;
    }
  } else if (selected_ellipse_ >= 0 && selected_ellipse_ < static_cast<int>(set_.ellipses.size())) {
    live::SweptEllipse& ellipse = set_.ellipses[static_cast<std::size_t>(selected_ellipse_)];
    ImGui::Text("ellipse %d: %zu keyframes", selected_ellipse_, ellipse.keys.size());
    if (ImGui::Button("key here")) {
      ellipse.set_key(ellipse.at(t));
      changed_ = true;
    }
    ImGui::SameLine();
    if (ImGui::Button("delete key here")) changed_ |= ellipse.remove_key(t);
    ImGui::SameLine();
    if (ImGui::Button("delete ellipse")) {
      set_.remove_ellipse(static_cast<std::size_t>(selected_ellipse_));
      selected_ellipse_ = -1;
      changed_ = true;
    }
  } else {
    ImGui::TextDisabled("nothing selected: click a line or an ellipse");
  }
  char path[512];
  std::snprintf(path, sizeof path, "%s", file_text_.c_str());
  if (ImGui::InputText("file", path, sizeof path)) file_text_ = path;
  if (ImGui::Button("save")) save();
  ImGui::SameLine();
  if (ImGui::Button("reload")) reload();
  if (!message_.empty()) ImGui::TextWrapped("%s", message_.c_str());
  ImGui::End();
}

void ShardEditor::draw_surfaces(double t, const Area& picture, const Canvas& canvas) {
  ImDrawList* draw = canvas.surfaces ? canvas.surfaces : ImGui::GetBackgroundDrawList();
  // In a preview every mark stays on its picture (the overlay's picture is the window's).
  if (canvas.surfaces)
    draw->PushClipRect(ImVec2(picture.x, picture.y), ImVec2(picture.x + picture.width, picture.y + picture.height),
                       true);
  auto segment = [&](glm::dvec2 a, glm::dvec2 b, ImU32 c, float width) {
    // The full line through a and b, across the picture.
    const glm::dvec2 d = b - a;
    const glm::vec2 p = to_window(a - d * 4.0, picture), q = to_window(b + d * 4.0, picture);
    draw->PushClipRect(ImVec2(picture.x, picture.y), ImVec2(picture.x + picture.width, picture.y + picture.height),
                       true);
    draw->AddLine(ImVec2(p.x, p.y), ImVec2(q.x, q.y), c, width);
    draw->PopClipRect();
  };
  auto ellipse_outline = [&](const live::EllipseKey& k, ImU32 c, float width) {
    ImVec2 points[48];
    const double ca = std::cos(k.angle * kPi / 180.0), sa = std::sin(k.angle * kPi / 180.0);
    const double aspect = static_cast<double>(picture.width) / picture.height;
    for (int i = 0; i < 48; ++i) {
      const double a = 2.0 * kPi * i / 48;
      const double x = k.axes.x * aspect * std::cos(a), y = k.axes.y * std::sin(a);  // heights, y up
      const glm::dvec2 offset((ca * x - sa * y) / aspect, -(sa * x + ca * y));
      const glm::vec2 w = to_window(k.centre + offset, picture);
      points[i] = ImVec2(w.x, w.y);
    }
    draw->AddPolyline(points, 48, c, ImDrawFlags_Closed, width);
  };
  for (std::size_t i = 0; i < set_.lines.size(); ++i) {
    const bool selected = static_cast<int>(i) == selected_line_;
    if (selected)  // the swept path: where the line is at each keyframe
      for (const live::LineKey& k : set_.lines[i].keys) segment(k.a, k.b, colour(255, 220, 0, 70), 1.0f);
    const live::LineKey now = set_.lines[i].at(t);
    segment(now.a, now.b, selected ? colour(255, 220, 0) : colour(255, 255, 255, 200), selected ? 2.0f : 1.0f);
    for (glm::dvec2 end : {now.a, now.b}) {
      const glm::vec2 w = to_window(end, picture);
      draw->AddCircle(ImVec2(w.x, w.y), 5.0f, selected ? colour(255, 220, 0) : colour(255, 255, 255, 200));
    }
  }
  for (std::size_t i = 0; i < set_.ellipses.size(); ++i) {
    const bool selected = static_cast<int>(i) == selected_ellipse_;
    if (selected)
      for (const live::EllipseKey& k : set_.ellipses[i].keys) ellipse_outline(k, colour(255, 220, 0, 70), 1.0f);
    const live::EllipseKey now = set_.ellipses[i].at(t);
    ellipse_outline(now, selected ? colour(255, 220, 0) : colour(255, 255, 255, 200), selected ? 2.0f : 1.0f);
    const glm::vec2 c = to_window(now.centre, picture), corner = to_window(now.centre + now.axes, picture);
    draw->AddCircle(ImVec2(c.x, c.y), 5.0f, colour(255, 220, 0));
    draw->AddRect(ImVec2(corner.x - 4, corner.y - 4), ImVec2(corner.x + 4, corner.y + 4), colour(255, 220, 0));
  }
  if (drawing_) {
    const ImVec2 m = ImGui::GetIO().MousePos;
    const glm::vec2 s = to_window(drag_start_, picture);
    if (tool_ == Tool::draw_line) draw->AddLine(ImVec2(s.x, s.y), m, colour(0, 255, 160), 2.0f);
    else draw->AddRect(ImVec2(2 * s.x - m.x, 2 * s.y - m.y), m, colour(0, 255, 160));
  }
  if (canvas.surfaces) draw->PopClipRect();
}

void ShardEditor::handle_mouse(double t, const Area& picture, const Canvas& canvas) {
  const ImGuiIO& io = ImGui::GetIO();
  const glm::vec2 mouse(io.MousePos.x, io.MousePos.y);
  const glm::dvec2 at = to_output(mouse, picture);
  const bool uncovered = canvas.surfaces ? canvas.hovered : !ImGui::IsWindowHovered(ImGuiHoveredFlags_AnyWindow);
  const bool on_picture =
      at.x >= 0.0 && at.x <= 1.0 && at.y >= 0.0 && at.y <= 1.0 && uncovered && !ImGui::IsAnyItemActive();

  if (ImGui::IsMouseClicked(ImGuiMouseButton_Left) && on_picture) {
    drag_time_ = t;
    drag_start_ = at;
    if (tool_ != Tool::select) {
      drawing_ = true;
      return;
    }
    // Pick the nearest handle, else a line or an ellipse under the mouse.
    dragging_ = Handle::none;
    float best = kGrab;
    for (std::size_t i = 0; i < set_.lines.size(); ++i) {
      const live::LineKey now = set_.lines[i].at(t);
      for (const auto& [end, handle] : {std::pair{now.a, Handle::line_a}, std::pair{now.b, Handle::line_b}}) {
        const float d = glm::length(to_window(end, picture) - mouse);
        if (d < best) best = d, dragging_ = handle, selected_line_ = static_cast<int>(i), selected_ellipse_ = -1;
      }
    }
    for (std::size_t i = 0; i < set_.ellipses.size(); ++i) {
      const live::EllipseKey now = set_.ellipses[i].at(t);
      for (const auto& [point, handle] : {std::pair{now.centre, Handle::ellipse_centre},
                                          std::pair{now.centre + now.axes, Handle::ellipse_axes}}) {
        const float d = glm::length(to_window(point, picture) - mouse);
        if (d < best) best = d, dragging_ = handle, selected_ellipse_ = static_cast<int>(i), selected_line_ = -1;
      }
    }
    if (dragging_ == Handle::none) {
      selected_line_ = selected_ellipse_ = -1;
      for (std::size_t i = 0; i < set_.lines.size(); ++i) {
        const live::LineKey now = set_.lines[i].at(t);
        if (distance_to_segment(mouse, to_window(now.a, picture), to_window(now.b, picture)) < kGrab * 0.6f)
          selected_line_ = static_cast<int>(i);
      }
    }
    return;
  }
  if (!ImGui::IsMouseDown(ImGuiMouseButton_Left) && !ImGui::IsMouseReleased(ImGuiMouseButton_Left)) {
    dragging_ = Handle::none;  // released while the editor was not drawn
    drawing_ = false;
  }
  const bool line_ok = selected_line_ >= 0 && selected_line_ < static_cast<int>(set_.lines.size());
  const bool ellipse_ok = selected_ellipse_ >= 0 && selected_ellipse_ < static_cast<int>(set_.ellipses.size());
  if (ImGui::IsMouseDown(ImGuiMouseButton_Left) && dragging_ != Handle::none &&
      ((dragging_ == Handle::line_a || dragging_ == Handle::line_b) ? line_ok : ellipse_ok)) {
    // Move the handle: the keyframe at the drag's start time takes the new position.
    if (dragging_ == Handle::line_a || dragging_ == Handle::line_b) {
      live::SweptLine& line = set_.lines[static_cast<std::size_t>(selected_line_)];
      live::LineKey key = line.at(drag_time_);
      key.t = drag_time_;
      (dragging_ == Handle::line_a ? key.a : key.b) = at;
      if (key.a != key.b) line.set_key(key);
    } else {
      live::SweptEllipse& ellipse = set_.ellipses[static_cast<std::size_t>(selected_ellipse_)];
      live::EllipseKey key = ellipse.at(drag_time_);
      key.t = drag_time_;
      if (dragging_ == Handle::ellipse_centre) key.centre = at;
      else key.axes = glm::max(glm::abs(at - key.centre), glm::dvec2(1e-3));
      ellipse.set_key(key);
    }
    changed_ = true;
    return;
  }
  if (ImGui::IsMouseReleased(ImGuiMouseButton_Left)) {
    if (drawing_) {
      const glm::vec2 from = to_window(drag_start_, picture);
      if (glm::length(mouse - from) >= 4.0f) {
        if (tool_ == Tool::draw_line) {
          selected_line_ = set_.add_line(drag_time_, drag_start_, at);
          selected_ellipse_ = -1;
          if (selected_line_ < 0) message_ = "64 lines at most";
        } else {
          selected_ellipse_ = set_.add_ellipse(drag_time_, drag_start_, glm::abs(at - drag_start_), 0.0);
          selected_line_ = -1;
        }
        changed_ = true;
      }
    }
    drawing_ = false;
    dragging_ = Handle::none;
  }
}

}  // namespace cubism::render
