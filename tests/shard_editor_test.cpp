// The shard editor in the live window, driven by a mouse through an
// offscreen ImGui: drawing a line and an ellipse, dragging an endpoint to
// set a keyframe, deleting, and the edit -> save -> load round trip.
#include <gtest/gtest.h>

#include <fstream>

#include "live/edge_snap.hpp"
#include "live/shard_set.hpp"
#include "render/control_panel.hpp"
#include "render/gl_context.hpp"
#include "render/render_target.hpp"
#include "render/shard_editor.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

struct EditorFixture : ::testing::Test {
  void SetUp() override {
    std::string error;
    context = render::make_headless_context(error);
    ASSERT_TRUE(context) << error;
    target = std::make_unique<render::RenderTarget>(640, 480);
    gui = std::make_unique<render::OffscreenGui>(640, 480);
    editor = std::make_unique<render::ShardEditor>(live::ShardSet{}, folder.path() / "set.json");
  }
  void TearDown() override {
    editor.reset();
    gui.reset();
    target.reset();
  }
  // One frame at set time t with the mouse at (x, y).
  void frame(double t, float x, float y, bool down) {
    gui->set_mouse(x, y, down);
    gui->new_frame(1.0f / 60.0f);
    editor->draw(t, picture);
    glBindFramebuffer(GL_FRAMEBUFFER, target->framebuffer());
    glClearColor(0.1f, 0.1f, 0.12f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    gui->render(*target);
  }
  // Press at `from`, drag to `to` over a few frames, release there.
  void drag(double t, glm::vec2 from, glm::vec2 to) {
    frame(t, from.x, from.y, false);
    frame(t, from.x, from.y, true);
    for (int i = 1; i <= 4; ++i) {
      const glm::vec2 p = from + (to - from) * (static_cast<float>(i) / 4.0f);
      frame(t, p.x, p.y, true);
    }
    frame(t, to.x, to.y, false);
  }
  static glm::dvec2 output(glm::vec2 window) { return {window.x / 640.0, window.y / 480.0}; }

  test::TempFolder folder{"shard-editor"};
  std::unique_ptr<render::GlContext> context;
  std::unique_ptr<render::RenderTarget> target;
  std::unique_ptr<render::OffscreenGui> gui;
  std::unique_ptr<render::ShardEditor> editor;
  render::ShardEditor::Area picture{0, 0, 640, 480};
};

TEST_F(EditorFixture, DrawingALineAddsItWithAKeyframeAtTheCurrentTime) {
  editor->set_tool(render::ShardEditor::Tool::draw_line);
  drag(5.0, {400, 300}, {600, 420});
  ASSERT_EQ(editor->set().lines.size(), 1u);
  const live::SweptLine& line = editor->set().lines[0];
  ASSERT_EQ(line.keys.size(), 1u);
  EXPECT_EQ(line.keys[0].t, 5.0);
  EXPECT_NEAR(line.keys[0].a.x, 400.0 / 640.0, 1e-6);
  EXPECT_NEAR(line.keys[0].a.y, 300.0 / 480.0, 1e-6);
  EXPECT_NEAR(line.keys[0].b.x, 600.0 / 640.0, 1e-6);
  EXPECT_NEAR(line.keys[0].b.y, 420.0 / 480.0, 1e-6);
  EXPECT_TRUE(editor->take_changed());
  EXPECT_FALSE(editor->take_changed()) << "once";
  EXPECT_EQ(editor->selected_line(), 0);
}

TEST_F(EditorFixture, DraggingAnEndpointSetsAKeyframeThereAndTheLineSweeps) {
  editor->set_tool(render::ShardEditor::Tool::draw_line);
  drag(5.0, {400, 300}, {600, 420});
  editor->set_tool(render::ShardEditor::Tool::select);
  drag(12.0, {600, 420}, {500, 450});  // grab b at t 12 (held from the only keyframe)
  const live::SweptLine& line = editor->set().lines.at(0);
  ASSERT_EQ(line.keys.size(), 2u);
  EXPECT_EQ(line.keys[1].t, 12.0);
  EXPECT_NEAR(line.at(12.0).b.x, 500.0 / 640.0, 1e-6);
  EXPECT_NEAR(line.at(12.0).b.y, 450.0 / 480.0, 1e-6);
  EXPECT_EQ(line.at(5.0).b, line.keys[0].b) << "the first keyframe stays";
  EXPECT_NEAR(line.at(8.5).b.x, (600.0 + 500.0) / 2.0 / 640.0, 1e-6) << "linear between";
  // Dragging the same endpoint again at t 12 edits that keyframe, not a new one.
  drag(12.0, {500, 450}, {520, 440});
  EXPECT_EQ(editor->set().lines[0].keys.size(), 2u);
}

TEST_F(EditorFixture, ADragCutShortByHidingTheEditorEditsNothingLater) {
  editor->set_tool(render::ShardEditor::Tool::draw_line);
  drag(5.0, {400, 300}, {600, 420});
  editor->set_tool(render::ShardEditor::Tool::select);
  frame(5.0, 600, 420, false);
  frame(5.0, 600, 420, true);  // grab b
  frame(5.0, 610, 430, true);
  editor->set_visible(false);
  frame(5.0, 610, 430, false);  // released while hidden
  editor->set_visible(true);
  const live::LineKey before = editor->set().lines[0].keys[0];
  frame(5.0, 120, 45, false);
  frame(5.0, 120, 45, true);  // a new press, on the editor's own window
  frame(5.0, 125, 47, true);
  frame(5.0, 125, 47, false);
  EXPECT_EQ(editor->set().lines[0].keys[0].b, before.b) << "no stale drag moved the endpoint";
}

TEST_F(EditorFixture, SnappingMovesTheSelectedLineOntoTheEdgeTheSnapperFinds) {
  EXPECT_FALSE(editor->snap_selected(5.0)) << "nothing selected";
  editor->set_tool(render::ShardEditor::Tool::draw_line);
  drag(5.0, {100, 0}, {160, 480});
  ASSERT_EQ(editor->selected_line(), 0);
  EXPECT_FALSE(editor->snap_selected(5.0)) << "no snapper yet";
  // The snapper the frame loop gives it: live::snap_to_edge on a frame with
  // a vertical edge at x = 0.2 (128 px of 640).
  capture::PixelBuffer frame;
  frame.resize(640, 480);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) std::fill_n(frame.pixel(x, y), 3, static_cast<std::uint8_t>(x < 128 ? 30 : 220));
  editor->set_edge_snapper([&](const live::LineKey& line) { return live::snap_to_edge(frame, line); });
  (void)editor->take_changed();
  ASSERT_TRUE(editor->snap_selected(9.0));
  EXPECT_TRUE(editor->take_changed());
  const live::SweptLine& line = editor->set().lines[0];
  ASSERT_EQ(line.keys.size(), 2u) << "a keyframe at the snap's time";
  EXPECT_EQ(line.keys[1].t, 9.0);
  EXPECT_NEAR(line.keys[1].a.x * 640.0, 128.0, 1.0);
  EXPECT_NEAR(line.keys[1].b.x * 640.0, 128.0, 1.0);
  EXPECT_EQ(line.keys[0].a, output({100, 0})) << "the earlier keyframe stays";
}

TEST_F(EditorFixture, StepsAndScrubsAskForATimeWithinTheTimeline) {
  const render::ShardEditor::Timeline timeline{30.0, 10.0, 40.0, false};
  editor->step(timeline, -1.0);
  EXPECT_EQ(editor->take_seek(), 29.0);
  EXPECT_EQ(editor->take_seek(), std::nullopt) << "once";
  editor->step({10.4, 10.0, 40.0, true}, -1.0);
  EXPECT_EQ(editor->take_seek(), 10.0) << "no earlier than the ring holds";
  editor->step({40.0, 10.0, 40.0, true}, 1.0);
  EXPECT_EQ(editor->take_seek(), 40.0) << "no later than live";
  EXPECT_FALSE(editor->take_play());
}

TEST_F(EditorFixture, EllipsesAndTheRoundTripThroughTheFile) {
  editor->set_tool(render::ShardEditor::Tool::draw_ellipse);
  drag(3.0, {320, 360}, {380, 400});
  ASSERT_EQ(editor->set().ellipses.size(), 1u);
  const live::EllipseKey& k = editor->set().ellipses[0].keys[0];
  EXPECT_NEAR(k.centre.x, 0.5, 1e-6);
  EXPECT_NEAR(k.axes.x, 60.0 / 640.0, 1e-6);
  EXPECT_NEAR(k.axes.y, 40.0 / 480.0, 1e-6);
  editor->set_tool(render::ShardEditor::Tool::draw_line);
  drag(3.0, {350, 250}, {630, 470});
  drag(7.0, {360, 200}, {360, 470});
  ASSERT_EQ(editor->set().lines.size(), 2u);
  ASSERT_EQ(editor->save(), "");
  live::ShardSet loaded;
  ASSERT_EQ(live::ShardSet::load(folder.path() / "set.json", loaded), "");
  EXPECT_EQ(loaded.to_json(), editor->set().to_json()) << "edit -> save -> load is lossless";
  EXPECT_EQ(loaded.lines[1].keys[0].a, editor->set().lines[1].keys[0].a);
  // Reload brings the file back over later edits.
  drag(9.0, {400, 460}, {630, 300});
  EXPECT_EQ(editor->set().lines.size(), 3u);
  ASSERT_EQ(editor->reload(), "");
  EXPECT_EQ(editor->set().lines.size(), 2u);
  // A broken file is refused and what was there stays.
  std::ofstream(folder.path() / "set.json") << "{\"lines\": 1}";
  EXPECT_NE(editor->reload(), "");
  EXPECT_EQ(editor->set().lines.size(), 2u);
  EXPECT_NE(editor->message().find("kept what was there"), std::string::npos);
  // A look at it (the docs keep one): the editor over a black picture.
  if (const char* out = std::getenv("CUBISM_EDITOR_PNG")) {
    frame(5.0, 372, 356, false);
    test::write_png(out, target->read_back());
  }
}

}  // namespace
}  // namespace cubism
