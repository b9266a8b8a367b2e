// The control panel, drawn headless through Dear ImGui's OpenGL backend: it
// is generated from the declarations, and a mouse on its widgets turns into
// requests (never direct writes); a time control asked beyond what the cube
// keeps is marked while it is.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "controllers/control_router.hpp"
#include "controllers/device_event.hpp"
#include "live/param_set.hpp"
#include "live/time_controls.hpp"
#include "live/style.hpp"
#include "live/transport_params.hpp"
#include "render/control_panel.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

struct PanelFixture : ::testing::Test {
  void SetUp() override {
    std::string error;
    context = render::make_headless_context(error);
    ASSERT_TRUE(context) << error;
    for (const live::StyleEntry& entry : live::style_catalog()) {
      styles.push_back(entry.make(1));
      styles.back()->declare(params);
    }
    target = std::make_unique<render::RenderTarget>(640, 480);
    gui = std::make_unique<render::OffscreenGui>(640, 480);
    panel = std::make_unique<render::ControlPanel>(params);
    for (const live::StyleEntry& entry : live::style_catalog()) style_names.push_back(entry.name);
    status.style = style_names[0];
    status.styles = style_names;
    status.presets = presets;
  }
  void TearDown() override {
    panel.reset();
    gui.reset();
    target.reset();
  }

  // One frame of the panel with the mouse at (x, y).
  void frame(float x = -1, float y = -1, bool down = false) {
    gui->set_mouse(x, y, down);
    gui->new_frame(1.0f / 60.0f);
    panel->draw(params, status, requests);
    glBindFramebuffer(GL_FRAMEBUFFER, target->framebuffer());
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    gui->render(*target);
  }
  // Clicks at (x, y): press for a frame, release for a frame.
  void click(float x, float y) {
    frame(x, y, false);
    frame(x, y, true);
    frame(x, y, false);
  }

  std::unique_ptr<render::GlContext> context;
  live::ParamSet params;
  std::vector<std::unique_ptr<live::Style>> styles;
  std::unique_ptr<render::RenderTarget> target;
  std::unique_ptr<render::OffscreenGui> gui;
  std::unique_ptr<render::ControlPanel> panel;
  std::vector<std::string_view> style_names;
  std::vector<std::string> presets{"calm", "wild"};
  render::PanelStatus status;
  render::PanelRequests requests;
};

// What decides the mark: how far a time control's value reaches, against
// what the cube keeps that way, the usable range's own ends not beyond.
TEST(RingReach, ATimeControlsValueIsBeyondTheCubeOnlyPastItsEnds) {
  using Reach = live::TimeControl::Reach;
  const live::TimeControl offset{0, Reach::offset, 1.0};
  EXPECT_FALSE(render::ring_reach(offset, -60.0, 60, 10).beyond);  // the usable range's end
  const render::RingReach back = render::ring_reach(offset, -120.0, 60, 10);
  EXPECT_TRUE(back.beyond);
  EXPECT_TRUE(back.back);
  EXPECT_EQ(back.frames, 120);
  EXPECT_EQ(back.keeps, 60);
  const render::RingReach ahead = render::ring_reach(offset, 10.5, 60, 10);
  EXPECT_TRUE(ahead.beyond);
  EXPECT_FALSE(ahead.back);
  EXPECT_EQ(ahead.frames, 11);
  EXPECT_EQ(ahead.keeps, 10);
  const live::TimeControl seconds{0, Reach::offset, 25.0};  // a value in seconds at 25 fps
  EXPECT_EQ(render::ring_reach(seconds, -4.8, 60, 10).frames, 120);
  const live::TimeControl trace{0, Reach::inverse_back, 30.0};  // 30 / v frames back
  EXPECT_FALSE(render::ring_reach(trace, 0.5, 60, 10).beyond);
  EXPECT_TRUE(render::ring_reach(trace, 0.25, 60, 10).beyond);
  const live::TimeControl window{0, Reach::window, 10.0, 1.0};  // v * 10 + 1 either way: the look-ahead bounds it
  EXPECT_FALSE(render::ring_reach(window, 0.9, 60, 10).beyond);
  EXPECT_TRUE(render::ring_reach(window, 1.0, 60, 10).beyond);
  EXPECT_FALSE(render::ring_reach(window, 1.0, 60, 10).back);
}

// A value set raw beyond what the cube keeps (here OSC /raw, and a --set
// at the start) is held at the cube's end and marked on the panel, with
// how far it reaches, until a value within comes.
TEST_F(PanelFixture, AValueAskedBeyondTheCubeIsMarkedWhileItIsSo) {
  const live::ParamId offset = *params.find("mosaic.time_offset");  // -120 .. 60 frames
  ASSERT_EQ(params.set_text("mosaic.time_offset=-100"), "");       // --set, before the cube's size is known
  std::vector<live::TimeControl> controls;
  for (const auto& style : styles) style->time_controls(params, 4.0 / 3.0, controls);
  // A small cube, 10 frames past and 6 ahead: some styles' defaults reach
  // further (timeslice's slit_speed), held by the usable range, not marked.
  live::fit_usable_ranges(controls, params, 10, 6);
  panel->set_time_controls(controls, 10, 6);
  EXPECT_EQ(params.value(offset), -10.0);
  frame();
  EXPECT_EQ(panel->reach_note(offset), "-100 frames reaches 100 frames back; the cube keeps 10");

  controllers::ControlRouter router(params);
  std::vector<controllers::AppliedChange> applied;
  std::vector<controllers::Action> actions;
  auto send = [&](const char* address, double value) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::osc;
    e.address.assign(address);
    e.arguments[0].type = 'f';
    e.arguments[0].number = value;
    e.argument_count = 1;
    router.handle(e, -1, 0);
    router.apply(0, applied, actions);
    frame();
  };
  send("/cubism/mosaic/time_offset", 0.5);  // normalised: within the usable range
  EXPECT_EQ(panel->reach_note(offset), "");
  send("/cubism/mosaic/time_offset/raw", -120.0);
  EXPECT_EQ(params.value(offset), -10.0);  // held at the cube's end
  EXPECT_EQ(params.asked(offset), -120.0);
  EXPECT_EQ(panel->reach_note(offset), "-120 frames reaches 120 frames back; the cube keeps 10");
  send("/cubism/mosaic/time_offset/raw", 30.0);
  EXPECT_EQ(panel->reach_note(offset), "30 frames reaches 30 frames ahead; the look-ahead is 6");
  send("/cubism/mosaic/time_offset/raw", -10.0);  // the end itself: what the cube keeps
  EXPECT_EQ(panel->reach_note(offset), "");
  // The other time controls were never asked beyond (their defaults held are not marked).
  const live::ParamId slit = *params.find("timeslice.slit_speed");
  EXPECT_NE(params.value(slit), params.spec(slit).default_value) << "a default the small cube holds";
  for (const live::TimeControl& control : controls) {
    if (control.id != offset) {
      EXPECT_EQ(panel->reach_note(control.id), "") << params.spec(control.id).name;
    }
  }
}

TEST_F(PanelFixture, EveryDeclaredParameterHasAWidget) {
  frame();
  frame();
  for (live::ParamId id = 0; id < static_cast<live::ParamId>(params.size()); ++id) {
    EXPECT_TRUE(panel->slider_rect(id).shown) << params.spec(id).name;
    if (params.spec(id).variance_of < 0) {
      EXPECT_TRUE(panel->learn_rect(id).shown) << params.spec(id).name;
    }
  }
  // A mean and its spread sit side by side on one row.
  const live::ParamId zoom = *params.find("mosaic.zoom");
  const render::ControlPanel::Rect mean = panel->slider_rect(zoom);
  const render::ControlPanel::Rect spread = panel->slider_rect(params.spec(zoom).variance);
  EXPECT_NEAR(mean.y0, spread.y0, 1.0f);
  EXPECT_GT(spread.x0, mean.x1);
  EXPECT_TRUE(requests.empty()) << "drawing alone asks for nothing";
}

TEST_F(PanelFixture, DraggingASliderRequestsThatValue) {
  frame();
  frame();
  const live::ParamId zoom = *params.find("mosaic.zoom");
  const render::ControlPanel::Rect r = panel->slider_rect(zoom);
  ASSERT_TRUE(r.shown);
  ASSERT_LT(r.y1, 480.0f) << "the slider must be on screen for this test";
  const float y = 0.5f * (r.y0 + r.y1);
  frame(r.x0 + 0.9f * (r.x1 - r.x0), y, false);
  frame(r.x0 + 0.9f * (r.x1 - r.x0), y, true);
  frame(r.x0 + 0.9f * (r.x1 - r.x0), y, true);
  ASSERT_FALSE(requests.changes.empty());
  const auto [id, value] = requests.changes.back();
  EXPECT_EQ(id, zoom);
  const live::ParamSpec& spec = params.spec(zoom);
  // Where 90 % of the slider lands in value, through its curve.
  const double expected = spec.curve == live::Curve::exponential && spec.min > 0
                              ? spec.min * std::pow(spec.max / spec.min, 0.9)
                              : spec.min + 0.9 * (spec.max - spec.min);
  EXPECT_NEAR(value, expected, 0.06 * (spec.max - spec.min));
  EXPECT_EQ(params.value(zoom), spec.default_value) << "the panel never writes a parameter itself";
}

TEST_F(PanelFixture, LearnButtonAsksToLearnThatParameter) {
  frame();
  frame();
  const live::ParamId zoom = *params.find("mosaic.zoom");
  const render::ControlPanel::Rect r = panel->learn_rect(zoom);
  ASSERT_TRUE(r.shown);
  click(0.5f * (r.x0 + r.x1), 0.5f * (r.y0 + r.y1));
  ASSERT_TRUE(requests.learn.has_value());
  EXPECT_EQ(*requests.learn, zoom);
  // While learning, the same button cancels.
  requests.clear();
  status.learning = zoom;
  frame();
  click(0.5f * (r.x0 + r.x1), 0.5f * (r.y0 + r.y1));
  EXPECT_TRUE(requests.cancel_learn);
}

TEST_F(PanelFixture, AStillPanelIsRenderedOnceAndComposited) {
  frame(600, 470);
  frame(600, 470);
  const capture::PixelBuffer first = target->read_back();
  const std::uint64_t redraws = gui->redraws();
  for (int i = 0; i < 5; ++i) frame(600, 470);
  EXPECT_EQ(gui->redraws(), redraws) << "nothing changed: the cached panel is composited";
  EXPECT_EQ(target->read_back().rgb, first.rgb) << "and it looks the same";
  status.dropped = 7;  // a counter moves
  frame(600, 470);
  EXPECT_EQ(gui->redraws(), redraws + 1);
  EXPECT_NE(target->read_back().rgb, first.rgb);
  // Hovering a slider highlights it: a change the cache must show.
  const render::ControlPanel::Rect r = panel->slider_rect(*params.find("mosaic.zoom"));
  frame(0.5f * (r.x0 + r.x1), 0.5f * (r.y0 + r.y1));
  frame(0.5f * (r.x0 + r.x1), 0.5f * (r.y0 + r.y1));
  EXPECT_GT(gui->redraws(), redraws + 1);
}

TEST_F(PanelFixture, HiddenPanelDrawsNothing) {
  frame();
  const capture::PixelBuffer shown = target->read_back();
  std::size_t lit = 0;
  for (std::uint8_t v : shown.rgb) lit += v > 0;
  EXPECT_GT(lit, shown.rgb.size() / 20) << "the panel covers part of the frame";
  panel->toggle_visible();
  frame();
  const capture::PixelBuffer hidden = target->read_back();
  for (std::uint8_t v : hidden.rgb) ASSERT_EQ(v, 0);
  EXPECT_FALSE(panel->slider_rect(*params.find("mosaic.zoom")).shown);
  // Keep a look at the panel for the docs and for whoever changes it.
  if (const char* out = std::getenv("CUBISM_PANEL_PNG")) test::write_png(out, shown);
}

// The transport section's buttons show only with a transport (--transport)
// and ask for restart, set cue point n and jump to cue point n; the panel
// changes nothing itself.
TEST_F(PanelFixture, TransportButtonsRequestRestartSetCueAndJump) {
  live::ParamSet transport_params;  // the transport's section alone: its buttons on screen
  live::declare_transport_params(transport_params);
  panel = std::make_unique<render::ControlPanel>(transport_params);
  const auto draw_frame = [&](float x, float y, bool down) {
    gui->set_mouse(x, y, down);
    gui->new_frame(1.0f / 60.0f);
    panel->draw(transport_params, status, requests);
    gui->render(*target);
  };
  const auto click_at = [&](const render::ControlPanel::Rect& rect) {
    ASSERT_TRUE(rect.shown);
    const float x = (rect.x0 + rect.x1) / 2, y = (rect.y0 + rect.y1) / 2;
    draw_frame(x, y, false);
    draw_frame(x, y, true);
    draw_frame(x, y, false);
  };
  status.transport = false;
  draw_frame(-1, -1, false);
  EXPECT_FALSE(panel->restart_rect().shown) << "buttons without a transport";
  EXPECT_FALSE(panel->jump_rect(0).shown);

  status.transport = true;
  draw_frame(-1, -1, false);
  draw_frame(-1, -1, false);
  for (int n = 0; n < render::kTransportCues; ++n) {
    EXPECT_TRUE(panel->set_cue_rect(n).shown) << n;
    EXPECT_TRUE(panel->jump_rect(n).shown) << n;
  }
  requests.clear();
  click_at(panel->restart_rect());
  EXPECT_TRUE(requests.restart);
  EXPECT_FALSE(requests.set_cue || requests.jump_cue);
  requests.clear();
  click_at(panel->set_cue_rect(3));
  ASSERT_TRUE(requests.set_cue.has_value());
  EXPECT_EQ(*requests.set_cue, 3);
  EXPECT_FALSE(requests.restart || requests.jump_cue);
  requests.clear();
  click_at(panel->jump_rect(7));
  ASSERT_TRUE(requests.jump_cue.has_value());
  EXPECT_EQ(*requests.jump_cue, 7);
  EXPECT_TRUE(requests.changes.empty()) << "a button changed a parameter";
  requests.clear();
  EXPECT_TRUE(requests.empty());
}

}  // namespace
}  // namespace cubism
