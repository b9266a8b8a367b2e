// The mapping editor's drawing and mouse. See mapping_editor_overlay.hpp.
#include "render/mapping_editor_overlay.hpp"

#include <imgui.h>

namespace cubism::render {

void draw_mapping_editor(MappingEditor& editor, const MappingEditorArea& picture) {
  if (!editor.visible()) return;
  const ImGuiIO& io = ImGui::GetIO();
  auto to_window = [&](MapPoint p) {
    return ImVec2(picture.x + static_cast<float>(p.x) * picture.width, picture.y + static_cast<float>(p.y) * picture.height);
  };
  const MapPoint mouse{(io.MousePos.x - picture.x) / picture.width, (io.MousePos.y - picture.y) / picture.height};

  ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
  if (ImGui::Begin("Mapping editor (M)", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::Text("%s", editor.file().string().c_str());
    bool snap = editor.snap();
    if (ImGui::Checkbox("snap to edges and points (Shift: the other way)", &snap)) editor.set_snap(snap);
    if (ImGui::Button("undo (Ctrl+Z)")) editor.undo();
    ImGui::SameLine();
    if (ImGui::Button("save (Ctrl+S)")) editor.save();
    ImGui::TextDisabled("drag the corners (red), the mesh (yellow), the masks (cyan)");
    if (!editor.message().empty()) ImGui::TextWrapped("%s", editor.message().c_str());
  }
  ImGui::End();

  // ImGui 1.86's GLFW backend: the key indices are GLFW's (its letters their capitals).
  if (io.KeyCtrl && ImGui::IsKeyPressed('Z', false)) editor.undo();
  if (io.KeyCtrl && ImGui::IsKeyPressed('S', false)) editor.save();

  // The mouse: off the editor's window and the panel, on the picture.
  const bool shift = io.KeyShift;
  const bool snap_was = editor.snap();
  if (shift) editor.set_snap(!snap_was);
  const bool uncovered = !ImGui::IsWindowHovered(ImGuiHoveredFlags_AnyWindow) && !ImGui::IsAnyItemActive();
  // The radius in output pixels: the window's radius over the shown picture's scale.
  const double per_output_pixel = picture.width / static_cast<double>(editor.width());
  const double radius = kGrabPixels / (per_output_pixel > 0 ? per_output_pixel : 1.0);
  editor.set_snap_distance(8.0 / (per_output_pixel > 0 ? per_output_pixel : 1.0));
  if (ImGui::IsMouseClicked(ImGuiMouseButton_Left) && uncovered) editor.press(mouse, radius);
  if (editor.grabbed() >= 0 && ImGui::IsMouseDown(ImGuiMouseButton_Left)) editor.drag(mouse);
  if (editor.grabbed() >= 0 && ImGui::IsMouseReleased(ImGuiMouseButton_Left)) editor.release();
  if (shift) editor.set_snap(snap_was);

  // The handles, over the picture; the corner pin's outline and the mesh's lines between them.
  ImDrawList* draw = ImGui::GetBackgroundDrawList();
  const auto& handles = editor.handles();
  const ImU32 red = IM_COL32(255, 80, 60, 255), yellow = IM_COL32(255, 220, 60, 255), cyan = IM_COL32(60, 220, 255, 255);
  for (int i = 0; i < 4; ++i) draw->AddLine(to_window(handles[static_cast<std::size_t>(i)].at),
                                            to_window(handles[static_cast<std::size_t>((i + 1) % 4)].at), red, 1.0f);
  const MeshWarp& mesh = editor.mapping().mesh;
  for (int j = 0; j < mesh.rows; ++j)
    for (int i = 0; i < mesh.columns; ++i) {
      const auto at = [&](int c, int r) { return to_window(handles[static_cast<std::size_t>(4 + r * mesh.columns + c)].at); };
      if (i + 1 < mesh.columns) draw->AddLine(at(i, j), at(i + 1, j), yellow, 1.0f);
      if (j + 1 < mesh.rows) draw->AddLine(at(i, j), at(i, j + 1), yellow, 1.0f);
    }
  for (std::size_t i = 0; i < handles.size(); ++i) {
    const MappingEditor::Handle& h = handles[i];
    const ImU32 colour = h.kind == MappingEditor::Kind::corner ? red : h.kind == MappingEditor::Kind::mesh_point ? yellow : cyan;
    const bool held = static_cast<int>(i) == editor.grabbed();
    draw->AddCircle(to_window(h.at), held ? 8.0f : 6.0f, colour, 0, held ? 3.0f : 2.0f);
  }
}

}  // namespace cubism::render
