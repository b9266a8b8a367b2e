// The mapping editor's logic (render/mapping_editor.hpp), as the mouse
// drives it: the nearest handle within the radius grabbed, corners, mesh
// points (under the mouse through the pin) and mask points dragged, a
// corner that would fold the pin refused, snapping to the edges and to
// other points, undo (bounded), and save reading back what was edited.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <cstdlib>

#include "render/gl_context.hpp"
#include "render/mapping.hpp"
#include "render/mapping_editor.hpp"
#include "render/mapping_editor_overlay.hpp"
#include "render/output.hpp"
#include "render/render_target.hpp"

namespace cubism::render {
namespace {

constexpr int kWidth = 400, kHeight = 300;

Mapping example() {
  Mapping m;
  m.corners = {{{0.1, 0.1}, {0.9, 0.05}, {0.95, 0.9}, {0.05, 0.95}}};
  m.mesh.columns = 3;
  m.mesh.rows = 2;
  m.mesh.points = {{0, 0}, {0.5, 0}, {1, 0}, {0, 1}, {0.5, 1}, {1, 1}};
  m.masks.push_back({{{0.4, 0.4}, {0.6, 0.4}, {0.5, 0.6}}, 0.0, true});
  return m;
}

std::filesystem::path temp_file(const char* name) { return std::filesystem::temp_directory_path() / name; }

TEST(MappingEditor, HandlesAreWhereThePointsShowOnTheOutput) {
  const Mapping m = example();
  const MappingEditor editor(m, temp_file("cubism-editor-a.toml"), kWidth, kHeight);
  const auto& handles = editor.handles();
  ASSERT_EQ(handles.size(), 4u + 6u + 3u);
  EXPECT_EQ(handles[1].kind, MappingEditor::Kind::corner);
  EXPECT_EQ(handles[1].at.x, 0.9);
  // A mesh point shows where the pin puts it: (0.5, 0) of the square is halfway along the pin's top edge.
  const MapPoint top = m.homography().apply({0.5, 0.0});
  EXPECT_EQ(handles[5].kind, MappingEditor::Kind::mesh_point);
  EXPECT_NEAR(handles[5].at.x, top.x, 1e-12);
  EXPECT_NEAR(handles[5].at.y, top.y, 1e-12);
  EXPECT_EQ(handles[12].kind, MappingEditor::Kind::mask_point);
  EXPECT_EQ(handles[12].point, 2);
}

TEST(MappingEditor, APressGrabsTheNearestHandleWithinTheRadius) {
  MappingEditor editor(example(), temp_file("cubism-editor-b.toml"), kWidth, kHeight);
  // 10 pixels right of corner 0 (0.1 * 400 = 40, 30): within 12, and nearer than any other.
  EXPECT_EQ(editor.nearest({50.0 / kWidth, 30.0 / kHeight}, 12.0), 0);
  EXPECT_EQ(editor.nearest({55.0 / kWidth, 30.0 / kHeight}, 12.0), -1);  // 15 pixels: none
  // Two within the radius: the nearer. The mask's points (0.4, 0.4) and (0.6, 0.4) are 80 pixels apart.
  EXPECT_EQ(editor.nearest({0.41, 0.4}, 100.0), 10);
  EXPECT_EQ(editor.nearest({0.59, 0.4}, 100.0), 11);
  EXPECT_FALSE(editor.press({0.5, 0.5}, 5.0));  // nothing there
  EXPECT_EQ(editor.grabbed(), -1);
  EXPECT_EQ(editor.undo_steps(), 0u);
}

TEST(MappingEditor, DragsCornersMeshPointsAndMaskPoints) {
  MappingEditor editor(example(), temp_file("cubism-editor-c.toml"), kWidth, kHeight);
  // A corner.
  ASSERT_TRUE(editor.press({0.1, 0.1}, 12.0));
  editor.drag({0.15, 0.12});
  editor.release();
  EXPECT_EQ(editor.mapping().corners[0].x, 0.15);
  EXPECT_EQ(editor.mapping().corners[0].y, 0.12);
  EXPECT_TRUE(editor.take_changed());
  EXPECT_FALSE(editor.take_changed());
  // A mesh point: dragged on the output, it lands under the mouse (through the pin).
  const MapPoint from = editor.handles()[8].at;  // mesh point (1, 1), the bottom middle
  ASSERT_TRUE(editor.press(from, 3.0));
  EXPECT_EQ(editor.grabbed(), 8);
  editor.drag({from.x + 0.02, from.y - 0.05});
  editor.release();
  const MapPoint shown = editor.mapping().homography().apply(editor.mapping().mesh.points[4]);
  EXPECT_NEAR(shown.x, from.x + 0.02, 1e-9);
  EXPECT_NEAR(shown.y, from.y - 0.05, 1e-9);
  EXPECT_NEAR(editor.handles()[8].at.x, from.x + 0.02, 1e-9);
  // A mask point.
  ASSERT_TRUE(editor.press({0.5, 0.6}, 3.0));
  editor.drag({0.52, 0.7});
  editor.release();
  EXPECT_EQ(editor.mapping().masks[0].points[2].x, 0.52);
  EXPECT_EQ(editor.mapping().masks[0].points[2].y, 0.7);
  EXPECT_EQ(editor.undo_steps(), 3u);
}

TEST(MappingEditor, ACornerThatWouldFoldThePinStaysWhereItWas) {
  MappingEditor editor(example(), temp_file("cubism-editor-d.toml"), kWidth, kHeight);
  ASSERT_TRUE(editor.press({0.1, 0.1}, 12.0));
  editor.drag({0.98, 0.98});  // past the opposite corner: turned over
  EXPECT_EQ(editor.mapping().corners[0].x, 0.1);
  EXPECT_EQ(check_corner_pin(editor.mapping().corners), "");
  editor.drag({0.12, 0.1});  // the drag goes on from where it can
  editor.release();
  EXPECT_EQ(editor.mapping().corners[0].x, 0.12);
}

TEST(MappingEditor, SnapsToTheOutputsEdgesAndToOtherPoints) {
  MappingEditor editor(example(), temp_file("cubism-editor-e.toml"), kWidth, kHeight);
  editor.set_snap_distance(8.0);
  // Off: where the mouse is.
  ASSERT_TRUE(editor.press({0.1, 0.1}, 12.0));
  editor.drag({0.015, 0.012});
  editor.release();
  EXPECT_EQ(editor.mapping().corners[0].x, 0.015);
  editor.set_snap(true);
  // On: 6 and 3.6 pixels from the edges: onto them.
  ASSERT_TRUE(editor.press({0.015, 0.012}, 12.0));
  editor.drag({6.0 / kWidth, 3.6 / kHeight});
  editor.release();
  EXPECT_EQ(editor.mapping().corners[0].x, 0.0);
  EXPECT_EQ(editor.mapping().corners[0].y, 0.0);
  // Onto another point's x (the mask's (0.4, 0.4)), 4 pixels off; its y far from anything.
  ASSERT_TRUE(editor.press({0.5, 0.6}, 3.0));
  editor.drag({0.41, 0.75});
  editor.release();
  EXPECT_EQ(editor.mapping().masks[0].points[2].x, 0.4);
  EXPECT_EQ(editor.mapping().masks[0].points[2].y, 0.75);
  // Beyond the distance: not snapped.
  const MapPoint free = editor.snapped({0.43, 0.75}, 12);
  EXPECT_EQ(free.x, 0.43);
}

TEST(MappingEditor, UndoesEachDragBackToTheStartWithABoundedHistory) {
  const Mapping start = example();
  MappingEditor editor(start, temp_file("cubism-editor-f.toml"), kWidth, kHeight);
  EXPECT_FALSE(editor.undo());
  ASSERT_TRUE(editor.press({0.5, 0.6}, 3.0));
  editor.release();  // a press without a move: nothing to undo
  EXPECT_EQ(editor.undo_steps(), 0u);
  double x = 0.5;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(editor.press({x, 0.6}, 3.0));
    x += 0.01;
    editor.drag({x, 0.6});
    editor.release();
  }
  EXPECT_NEAR(editor.mapping().masks[0].points[2].x, 0.53, 1e-12);
  ASSERT_TRUE(editor.undo());
  EXPECT_NEAR(editor.mapping().masks[0].points[2].x, 0.52, 1e-12);
  EXPECT_TRUE(editor.take_changed());
  ASSERT_TRUE(editor.undo());
  ASSERT_TRUE(editor.undo());
  EXPECT_EQ(editor.mapping().masks[0].points[2].x, start.masks[0].points[2].x);
  EXPECT_FALSE(editor.undo());
  // Bounded: more drags than it keeps, and only kHistory come back.
  for (std::size_t i = 0; i < MappingEditor::kHistory + 10; ++i) {
    ASSERT_TRUE(editor.press(editor.handles()[12].at, 3.0));
    editor.drag({editor.handles()[12].at.x + 0.001, 0.6});
    editor.release();
  }
  EXPECT_EQ(editor.undo_steps(), MappingEditor::kHistory);
  while (editor.undo()) {
  }
  EXPECT_NEAR(editor.mapping().masks[0].points[2].x, 0.5 + 0.010, 1e-9);  // the 10 oldest are gone
}

TEST(MappingEditor, SaveWritesTheFileFreshAndItReadsBack) {
  const std::filesystem::path file = temp_file("cubism-editor-g.toml");
  std::ofstream(file) << "# a comment the save loses\n[corner_pin]\ncorners = [[0, 0], [1, 0], [1, 1], [0, 1]]\n";
  MappingEditor editor(example(), file, kWidth, kHeight);
  ASSERT_TRUE(editor.press({0.1, 0.1}, 12.0));
  editor.drag({0.2, 0.15});
  editor.release();
  ASSERT_EQ(editor.save(), "");
  EXPECT_EQ(editor.message(), "saved " + file.string());
  Mapping back;
  ASSERT_EQ(read_mapping(file, back), "");
  EXPECT_EQ(back.corners[0].x, 0.2);
  EXPECT_EQ(back.corners[0].y, 0.15);
  EXPECT_EQ(back.mesh.columns, 3);
  EXPECT_EQ(back.masks.size(), 1u);
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text.find("a comment the save loses"), std::string::npos);
  MappingEditor nowhere(example(), "/nonexistent/folder/m.toml", kWidth, kHeight);
  EXPECT_NE(nowhere.save(), "");
  EXPECT_NE(nowhere.message().find("cannot write"), std::string::npos);
}

// The overlay's plumbing, in a window (Xvfb): a drag of the mouse over
// frames grabs the corner under it and moves it to where the mouse lets go.
TEST(MappingEditorWindow, ADragOfTheMouseMovesTheCornerUnderIt) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  WindowOptions options;
  options.width = kWidth;
  options.height = kHeight;
  options.fullscreen = false;
  std::string error;
  auto window = WindowContext::open(options, error);
  ASSERT_TRUE(window) << error;
  int fw = 0, fh = 0;
  window->framebuffer_size(fw, fh);
  ASSERT_EQ(fw, kWidth);
  MappingEditor editor(example(), temp_file("cubism-editor-h.toml"), kWidth, kHeight);
  editor.toggle_visible();
  RenderTarget picture(kWidth, kHeight);
  WindowOutput output(*window);
  output.set_overlay([&] { draw_mapping_editor(editor, {0.0f, 0.0f, static_cast<float>(kWidth), static_cast<float>(kHeight)}); });
  auto frame = [&](float x, float y, bool down) {
    window->feed_mouse(x, y, down);
    window->poll();
    ASSERT_EQ(output.present(picture), "");
  };
  // Corner 2 (bottom right, 0.95, 0.9: 380, 270), away from the editor's window (top left).
  frame(380, 270, false);
  frame(380, 270, false);
  frame(380, 270, true);
  for (int i = 1; i <= 4; ++i) frame(380 - 10.0f * i, 270 - 5.0f * i, true);
  frame(340, 250, false);
  EXPECT_TRUE(editor.take_changed()) << "the drag moved nothing";
  EXPECT_NEAR(editor.mapping().corners[2].x, 340.0 / kWidth, 1e-6);
  EXPECT_NEAR(editor.mapping().corners[2].y, 250.0 / kHeight, 1e-6);
  EXPECT_EQ(editor.mapping().corners[0].x, 0.1);  // the others stay
  EXPECT_EQ(editor.undo_steps(), 1u);
}

}  // namespace
}  // namespace cubism::render
