// The output mapping's editor drawn over the live window (Dear ImGui): the
// handles on the picture, a small window (snap, undo, save, what it said),
// and the mouse and keys fed to the MappingEditor (mapping_editor.hpp):
// the left button drags the nearest handle within kGrabPixels, Shift held
// snaps (or not, when snapping is on), Ctrl+Z undoes, Ctrl+S saves. GL
// thread only, between an ImGui NewFrame and Render.
#pragma once

#include "render/mapping_editor.hpp"

namespace cubism::render {

// Where the output picture is shown, in window pixels (letterboxed).
struct MappingEditorArea {
  float x = 0, y = 0, width = 1, height = 1;
};

inline constexpr double kGrabPixels = 12.0;  // in window pixels

void draw_mapping_editor(MappingEditor& editor, const MappingEditorArea& picture);

}  // namespace cubism::render
