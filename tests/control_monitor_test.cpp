// The performer's screen (`live --control-monitor`) under a real X server
// (the suite starts Xvfb, which has one monitor): the output window shows
// the picture and nothing else, the performer's window the panel and the
// previews, and text typed into a focused field never fires a hotkey. The
// shard editor works in the shown preview; the audio meter says "none"
// until it has levels; a performer's screen closed or unplugged mid-show
// gives the panel back to the output, which never stops.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/session.hpp"
#include "controllers/keyboard.hpp"
#include "live/log.hpp"
#include "live/param_set.hpp"
#include "live/shard_set.hpp"
#include "live/style.hpp"
#include "render/control_panel.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/performer_screen.hpp"
#include "render/render_target.hpp"
#include "render/shard_editor.hpp"
#include "test_support.hpp"

// GCC takes the replaced pair for a mismatch where it inlines them (-Wmismatched-new-delete): they match.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// The main thread's heap allocations while `g_counting` (a steady frame of
// the performer's screen allocates nothing): this binary replaces the
// global operator new and delete.
namespace {
thread_local bool g_counting = false;
std::uint64_t g_news = 0;
}  // namespace

void* operator new(std::size_t bytes) {
  if (g_counting) ++g_news;
  if (void* p = std::malloc(bytes ? bytes : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t bytes) { return operator new(bytes); }
// The nothrow forms too: LLVM inside Mesa allocates with them and frees with
// plain delete, which must then pair with this malloc (AddressSanitizer checks).
void* operator new(std::size_t bytes, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_news;
  return std::malloc(bytes ? bytes : 1);
}
void* operator new[](std::size_t bytes, const std::nothrow_t& tag) noexcept { return operator new(bytes, tag); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace cubism {
namespace {

bool have_display() { return std::getenv("DISPLAY") != nullptr; }

// Asks this process's window titled `title` to close, as a window
// manager's close button does (WM_DELETE_WINDOW); false when there is none.
// At the end of the file: Xlib's macros stay out of the rest.
bool close_own_window(const char* title);
#define NEEDS_DISPLAY() \
  ASSERT_TRUE(have_display()) << "no X display: run the suite through `make test`, which starts Xvfb"

// The current context's window as last presented: its back buffer after
// the swap, which Mesa's software rasteriser keeps (a flip would leave the
// frame before, which shows the same: these pictures are still), RGB, row 0
// at the top. Unlike the X server's copy, other windows over it (tests
// side by side on one Xvfb) do not change it.
cv::Mat read_window(int width, int height) {
  cv::Mat rgba(height, width, CV_8UC4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
  cv::Mat flipped, rgb;
  cv::flip(rgba, flipped, 0);
  cv::cvtColor(flipped, rgb, cv::COLOR_RGBA2RGB);
  return rgb;
}

void fill(render::RenderTarget& target, float r, float g, float b) {
  glBindFramebuffer(GL_FRAMEBUFFER, target.framebuffer());
  glViewport(0, 0, target.width(), target.height());
  glDisable(GL_SCISSOR_TEST);
  glClearColor(r, g, b, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  target.invalidate();
}

// Pixels of `image` within `tolerance` of an RGB colour.
int count_colour(const cv::Mat& image, int r, int g, int b, int tolerance = 6) {
  int n = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      if (std::abs(p[0] - r) <= tolerance && std::abs(p[1] - g) <= tolerance && std::abs(p[2] - b) <= tolerance) ++n;
    }
  return n;
}

// Two windows as `live --control-monitor window` opens them: the output
// (no GUI) and the performer's screen beside it, sharing its objects.
struct PerformerFixture : ::testing::Test {
  void SetUp() override {
    NEEDS_DISPLAY();
    render::WindowOptions options;
    options.width = kWidth;
    options.height = kHeight;
    options.gui = false;
    options.vsync = false;
    std::string error;
    output = render::WindowContext::open(options, error);
    ASSERT_TRUE(output) << error;
    bool bad_input = false;
    render::ControlScreen screen;
    screen.kind = render::ControlScreen::Kind::window;
    performer = render::PerformerScreen::open(screen, *output, error, bad_input);
    ASSERT_TRUE(performer) << error;
    for (const live::StyleEntry& entry : live::style_catalog()) {
      styles.push_back(entry.make(1));
      styles.back()->declare(params);
      style_names.push_back(entry.name);
    }
    panel = std::make_unique<render::ControlPanel>(params);
    status.style = style_names[0];
    status.styles = style_names;
    status.presets = presets;
    status.bpm = 128.0;
    status.tempo_source = "tap";
    status.output_fps = 60.0;
    status.lookahead = 8;
    picture = std::make_unique<render::RenderTarget>(kWidth, kHeight);
    layer_a = std::make_unique<render::RenderTarget>(kWidth, kHeight);
    fill(*picture, 1.0f, 0.0f, 0.0f);  // what is shown: red
    fill(*layer_a, 0.0f, 1.0f, 0.0f);  // layer a: green
    view.previews[0] = {picture.get(), "shown", ""};
    view.previews[1] = {layer_a.get(), "layer a", ""};
    view.previews[2] = {nullptr, "layer b", "no layer b (--style-b)"};
    view.previews[3] = {nullptr, "cued", "nothing cued"};
    live::log_warning("a line for the performer's log");
    live::copy_recent_log(log);
    view.log = &log;
  }
  void TearDown() override {
    performer.reset();
    panel.reset();
    picture.reset();
    layer_a.reset();
    output.reset();
  }

  // One frame of both windows, as live draws them; `poll`: their events
  // first (a test that feeds input between the poll and the draw polls
  // itself: a window another test opens on the same X server sends this
  // one's pointer away, and its events would undo what was fed).
  void frame(bool poll = true) {
    if (poll) {
      output->poll();
      performer->window().poll();
    }
    output->make_current();
    picture->blit_to_window(kWidth, kHeight);
    output->begin_gui();
    output->end_frame();
    requests.clear();
    ASSERT_TRUE(performer->draw(view, *panel, params, status, requests, true));
  }

  static constexpr int kWidth = 320, kHeight = 240;
  std::unique_ptr<render::WindowContext> output;
  std::unique_ptr<render::PerformerScreen> performer;
  std::vector<std::unique_ptr<live::Style>> styles;
  live::ParamSet params;
  std::vector<std::string_view> style_names;
  std::vector<std::string> presets{"calm"};
  std::unique_ptr<render::ControlPanel> panel;
  render::PanelStatus status;
  render::PanelRequests requests;
  std::unique_ptr<render::RenderTarget> picture, layer_a;
  render::PerformerView view;
  live::RecentLog log;
};

// The output shows the picture, pixel for pixel; the performer's window
// the previews (the picture's own textures, scaled) and the panel, with
// every parameter of the active style and the shared ones, not three.
TEST_F(PerformerFixture, TheOutputShowsThePictureOnlyAndThePerformerThePanelAndPreviews) {
  for (int i = 0; i < 3; ++i) frame();
  output->make_current();
  const cv::Mat shown = read_window(kWidth, kHeight);
  EXPECT_EQ(count_colour(shown, 255, 0, 0, 0), kWidth * kHeight) << "the output window holds more than the picture";

  performer->window().make_current();
  int width = 0, height = 0;
  performer->window().framebuffer_size(width, height);
  const cv::Mat screen = read_window(width, height);
  output->make_current();
  if (const char* path = std::getenv("CUBISM_PERFORMER_PNG")) {  // a look at it (docs)
    cv::Mat bgr;
    cv::cvtColor(screen, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite(path, bgr);
  }
  // Each preview is at least a quarter of a 4:3 cell a tenth of 1280 pixels wide.
  const int least = 128 * 96 / 4;
  EXPECT_GT(count_colour(screen, 255, 0, 0), least) << "no preview of what is shown";
  EXPECT_GT(count_colour(screen, 0, 255, 0), least) << "no preview of layer a";

  int sliders = 0;
  for (live::ParamId id = 0; id < static_cast<live::ParamId>(params.size()); ++id) {
    const render::ControlPanel::Rect rect = panel->slider_rect(id);
    if (!rect.shown || rect.y0 > static_cast<float>(height)) continue;
    ++sliders;
    if (sliders > 1) continue;
    // A slider's frame is Dear ImGui's blue over the panel's background.
    const cv::Vec3b p = screen.at<cv::Vec3b>(static_cast<int>((rect.y0 + rect.y1) / 2), static_cast<int>(rect.x0) + 3);
    EXPECT_GT(p[2], p[0] + 20) << "no slider drawn where the panel says";
  }
  EXPECT_GT(sliders, 8) << "the performer's panel shows few parameters";
  // Only the active style's own section: no slider of another style's.
  for (live::ParamId id = 0; id < static_cast<live::ParamId>(params.size()); ++id) {
    const std::string& name = params.spec(id).name;
    for (std::size_t s = 1; s < style_names.size(); ++s) {
      if (name.rfind(std::string(style_names[s]) + ".", 0) == 0) {
        EXPECT_FALSE(panel->slider_rect(id).shown) << name << " of a style not shown";
      }
    }
  }
}

// A steady frame of both windows allocates nothing on the GL thread (Dear
// ImGui keeps its buffers; the log's tap is fixed lines).
TEST_F(PerformerFixture, ASteadyFrameAllocatesNothing) {
  for (int i = 0; i < 10; ++i) frame();
  g_news = 0;
  for (int i = 0; i < 20; ++i) {
    g_counting = true;
    live::copy_recent_log(log);
    frame();
    g_counting = false;
    live::log_info("a new line each frame");
  }
  EXPECT_EQ(g_news, 0u);
}

// A key typed into the focused preset field is the field's, from the first
// one (the frame that activates the field has not yet told io it wants the
// keyboard): no hotkey fires (n would switch the style). Outside a field
// the same key is a hotkey again.
TEST_F(PerformerFixture, TextTypedIntoAFocusedFieldFiresNoHotkey) {
  frame();
  const render::ControlPanel::Rect field = panel->preset_name_rect();
  ASSERT_TRUE(field.shown);
  render::WindowContext& window = performer->window();
  output->poll();
  window.poll();
  window.feed_pointer((field.x0 + field.x1) / 2, (field.y0 + field.y1) / 2, true);
  frame(false);  // the click activates the field
  window.feed_key_press(GLFW_KEY_N, 'n');
  window.poll();
  EXPECT_TRUE(window.keys_pressed().empty()) << "n typed into the field fired a hotkey";
  frame();
  window.feed_key_release(GLFW_KEY_N);
  for (const auto& [key, character] : {std::pair{GLFW_KEY_E, 'e'}, std::pair{GLFW_KEY_O, 'o'}}) {
    window.feed_key_press(key, static_cast<unsigned>(character));
    window.poll();
    EXPECT_TRUE(window.keys_pressed().empty()) << static_cast<char>(character) << " fired a hotkey";
    frame();
    window.feed_key_release(key);
  }
  window.feed_key_press(GLFW_KEY_ENTER, 0);
  frame();
  window.feed_key_release(GLFW_KEY_ENTER);
  ASSERT_TRUE(requests.save_preset.has_value()) << "Enter in the field saved nothing";
  EXPECT_EQ(*requests.save_preset, "neo");
  frame();  // Enter left the field
  frame();
  window.feed_key_press(GLFW_KEY_N, 'n');
  window.poll();
  ASSERT_EQ(window.keys_pressed().size(), 1u) << "outside a field n is a hotkey";
  EXPECT_EQ(window.keys_pressed()[0], GLFW_KEY_N);
}

// The shard editor on the performer's screen: a drag in the shown preview
// moves the vertex under it, in the picture's coordinates (the preview is
// the picture scaled), and its marks are drawn over the preview. A press
// beside the preview (on layer a's) edits nothing.
TEST_F(PerformerFixture, ADragInTheShownPreviewMovesAShardVertex) {
  live::ShardSet set;
  ASSERT_EQ(set.add_line(0.0, {0.25, 0.25}, {0.75, 0.75}), 0);
  render::ShardEditor editor(set, "unused.json");
  render::ShownPreview shown;
  view.over_shown = [&](const render::ShownPreview& preview) {
    shown = preview;
    editor.draw(0.0, {preview.x, preview.y, preview.width, preview.height}, {},
                {preview.draw_list, preview.hovered, preview.free_x, preview.free_y});
  };
  render::WindowContext& window = performer->window();
  window.feed_mouse(1.0f, 1.0f, false);
  frame();
  frame();
  ASSERT_TRUE(shown.has_picture);
  ASSERT_GT(shown.width, 40.0f);
  EXPECT_NEAR(shown.width / shown.height, static_cast<float>(kWidth) / kHeight, 0.02f)
      << "the preview is the picture scaled";
  auto at = [&](double u, double v) {
    return std::pair{shown.x + static_cast<float>(u) * shown.width, shown.y + static_cast<float>(v) * shown.height};
  };
  auto drag = [&](std::pair<float, float> from, std::pair<float, float> to) {
    window.feed_mouse(from.first, from.second, false);
    frame();
    window.feed_mouse(from.first, from.second, true);
    frame();
    for (int i = 1; i <= 4; ++i) {
      const float u = static_cast<float>(i) / 4.0f;
      window.feed_mouse(from.first + (to.first - from.first) * u, from.second + (to.second - from.second) * u, true);
      frame();
    }
    window.feed_mouse(to.first, to.second, false);
    frame();
  };
  // Beside the shown preview (layer a's, to its right): nothing moves.
  drag({shown.x + shown.width + 30.0f, shown.y + 0.75f * shown.height}, at(0.5, 0.9));
  EXPECT_FALSE(editor.take_changed()) << "a drag off the shown preview edited the set";
  drag(at(0.75, 0.75), at(0.5, 0.9));
  ASSERT_TRUE(editor.take_changed()) << "the drag in the preview moved nothing";
  const live::LineKey moved = editor.set().lines.at(0).at(0.0);
  const double pixel = 1.0 / shown.width;
  EXPECT_NEAR(moved.b.x, 0.5, 2 * pixel);
  EXPECT_NEAR(moved.b.y, 0.9, 2 * pixel);
  EXPECT_NEAR(moved.a.x, 0.25, 1e-9) << "the other end stays";
  EXPECT_NEAR(moved.a.y, 0.25, 1e-9);
  EXPECT_EQ(editor.selected_line(), 0);

  // The selected line is drawn (yellow) over the shown preview, within it.
  performer->window().make_current();
  int width = 0, height = 0;
  performer->window().framebuffer_size(width, height);
  const cv::Mat screen = read_window(width, height);
  output->make_current();
  const cv::Rect inside(static_cast<int>(shown.x), static_cast<int>(shown.y), static_cast<int>(shown.width),
                        static_cast<int>(shown.height));
  EXPECT_GT(count_colour(screen(inside), 255, 220, 0, 40), 20) << "no line drawn over the preview";
}

// The audio meter reads its levels from the view: "none" (no bar) until
// the show's audio input gives some, a bar then.
TEST_F(PerformerFixture, TheAudioMeterSaysNoneUntilItHasLevels) {
  auto meter_pixels = [&] {
    frame();
    performer->window().make_current();
    int width = 0, height = 0;
    performer->window().framebuffer_size(width, height);
    const cv::Mat screen = read_window(width, height);
    output->make_current();
    return count_colour(screen, 230, 179, 0, 8);  // Dear ImGui's dark style: the progress bar's fill (0.90, 0.70, 0)
  };
  EXPECT_FALSE(view.audio.present) << "an audio level nobody measured";
  const int without = meter_pixels();  // the panel's own marks of that colour
  view.audio = {};
  view.audio.present = true;
  view.audio.rms = 0.5f, view.audio.peak = 0.8f;
  const int levels = meter_pixels();
  EXPECT_GT(levels - without, 200) << "levels given, no bar";
  view.audio.low = 0.9f, view.audio.mid = 0.6f, view.audio.high = 0.3f;
  EXPECT_GT(meter_pixels() - levels, 200) << "bands given, no bars for them";
  view.audio = {};
  EXPECT_EQ(meter_pixels(), without) << "a meter without levels drew a bar";
}

// Unplugged: each window reacts to its own monitor's going (GLFW's monitor
// callback, which Dear ImGui's backend must not swallow). The performer's
// screen fullscreen on it goes windowed and says it lost it (the desk then
// gives the panel back to the output); the output, windowed, is left alone.
// The output fullscreen on it goes windowed, presents on and goes back when
// the monitor comes again.
TEST(ControlMonitor, EachWindowReactsToItsOwnMonitorGoing) {
  NEEDS_DISPLAY();
  auto monitor_watch = [] {
    GLFWmonitorfun watch = glfwSetMonitorCallback(nullptr);
    glfwSetMonitorCallback(watch);
    return watch;
  };
  std::string error;
  {
    render::WindowOptions options;
    options.width = 320;
    options.height = 240;
    options.gui = false;
    std::unique_ptr<render::WindowContext> output = render::WindowContext::open(options, error);
    ASSERT_TRUE(output) << error;
    render::ControlScreen screen;
    screen.kind = render::ControlScreen::Kind::monitor;
    screen.monitor = "0";
    bool bad_input = false;
    std::unique_ptr<render::PerformerScreen> performer =
        render::PerformerScreen::open(screen, *output, error, bad_input);
    ASSERT_TRUE(performer) << error;
    ASSERT_TRUE(performer->window().fullscreen());
    int count = 0;
    GLFWmonitor* monitor = glfwGetMonitors(&count)[0];
    const GLFWmonitorfun watch = monitor_watch();
    ASSERT_NE(watch, nullptr);
    watch(monitor, GLFW_DISCONNECTED);
    EXPECT_TRUE(performer->window().monitor_lost());
    EXPECT_FALSE(performer->window().fullscreen());
    EXPECT_FALSE(output->monitor_lost()) << "the output was not on it";
    watch(monitor, GLFW_CONNECTED);
    EXPECT_FALSE(performer->window().monitor_lost());
    EXPECT_TRUE(performer->window().fullscreen()) << "back on its monitor";
    performer.reset();
  }
  render::WindowOptions options;  // the output with the overlay's Dear ImGui, fullscreen on monitor 0
  options.width = 320;
  options.height = 240;
  options.monitor = "0";
  options.fullscreen = true;
  options.vsync = false;
  std::unique_ptr<render::WindowContext> output = render::WindowContext::open(options, error);
  ASSERT_TRUE(output) << error;
  ASSERT_TRUE(output->has_gui());
  int count = 0;
  GLFWmonitor* monitor = glfwGetMonitors(&count)[0];
  monitor_watch()(monitor, GLFW_DISCONNECTED);
  EXPECT_TRUE(output->monitor_lost()) << "the output did not see its monitor go";
  EXPECT_FALSE(output->fullscreen());
  render::RenderTarget picture(320, 240);
  fill(picture, 0.0f, 0.0f, 1.0f);
  output->make_current();
  int width = 0, height = 0;
  for (int i = 0; i < 3; ++i) {  // the window settles at its windowed size
    output->poll();
    output->framebuffer_size(width, height);
    picture.blit_to_window(width, height);
    output->begin_gui();
    output->end_frame();
  }
  EXPECT_EQ(count_colour(read_window(width, height), 0, 0, 255, 0), width * height) << "the output stopped presenting";
  monitor_watch()(monitor, GLFW_CONNECTED);
  EXPECT_TRUE(output->fullscreen()) << "the output did not go back";
}

// F1..F9 take the bank's inputs 0..8 and shift+F1..F9 cue them; the keys
// the window reports carry shift, and a shifted key that is not bound as
// such is the key's own (shift+1 still recalls the first preset).
TEST(InputKeys, FunctionKeysTakeAndShiftedFunctionKeysCueTheBanksInputs) {
  using controllers::KeyAction;
  EXPECT_EQ(controllers::action_for_key(GLFW_KEY_F1).action, KeyAction::take_input);
  EXPECT_EQ(controllers::action_for_key(GLFW_KEY_F1).index, 1);
  EXPECT_EQ(controllers::action_for_key(GLFW_KEY_F9).index, 9);
  const controllers::KeyPress cue = controllers::action_for_key(GLFW_KEY_F3 | controllers::key_shift);
  EXPECT_EQ(cue.action, KeyAction::cue_input);
  EXPECT_EQ(cue.index, 3);
  EXPECT_EQ(controllers::action_for_key(GLFW_KEY_F10).action, KeyAction::none);
  EXPECT_EQ(controllers::action_for_key(GLFW_KEY_F11).action, KeyAction::toggle_fullscreen);
  EXPECT_EQ(controllers::action_for_key('1').action, KeyAction::recall_preset);
  EXPECT_EQ(controllers::action_for_key('1' | controllers::key_shift).action, KeyAction::recall_preset);
  EXPECT_EQ(controllers::action_for_key('Q' | controllers::key_shift).action, KeyAction::quit);
  // No key is bound twice.
  const auto bindings = controllers::default_key_bindings();
  for (std::size_t i = 0; i < bindings.size(); ++i)
    for (std::size_t j = i + 1; j < bindings.size(); ++j)
      EXPECT_TRUE(bindings[i].last_key < bindings[j].key || bindings[j].last_key < bindings[i].key)
          << bindings[i].key_name << " and " << bindings[j].key_name << " overlap";
  EXPECT_NE(controllers::describe_key_bindings().find("shift+F1..F9: cue input 0..8"), std::string::npos);
}

TEST_F(PerformerFixture, AKeyPressedWithShiftComesWithTheShiftBit) {
  static_assert(controllers::key_shift == render::WindowContext::shift_bit);
  render::WindowContext& window = performer->window();
  frame();
  window.feed_key_press(GLFW_KEY_F2, 0, true);
  window.poll();
  ASSERT_EQ(window.keys_pressed().size(), 1u);
  EXPECT_EQ(window.keys_pressed()[0], GLFW_KEY_F2 | render::WindowContext::shift_bit);
  EXPECT_EQ(controllers::action_for_key(window.keys_pressed()[0]).action, controllers::KeyAction::cue_input);
  window.feed_key_release(GLFW_KEY_F2);
  window.feed_key_press(GLFW_KEY_F2, 0);
  window.poll();
  ASSERT_EQ(window.keys_pressed().size(), 1u);
  EXPECT_EQ(window.keys_pressed()[0], GLFW_KEY_F2);
  window.feed_key_release(GLFW_KEY_F2);
}

// The log's tap keeps the last lines in order, cut to its width.
TEST(RecentLog, KeepsTheLastLinesCutToTheirWidth) {
  live::RecentLog before;
  live::copy_recent_log(before);
  for (int i = 0; i < 30; ++i) live::log_warning("tap line " + std::to_string(i) + std::string(i == 29 ? 400 : 0, 'x'));
  live::RecentLog after;
  ASSERT_TRUE(live::copy_recent_log(after));
  EXPECT_EQ(after.written, before.written + 30);
  ASSERT_EQ(after.count, live::RecentLog::kLines);
  EXPECT_EQ(std::string(after.lines[after.count - 2].data()), "warning: tap line 28");
  EXPECT_EQ(std::string(after.lines[after.count - 1].data()).size(), live::RecentLog::kWidth - 1);
  EXPECT_FALSE(live::copy_recent_log(after)) << "nothing new was logged";
}

// End to end: `live --control-monitor window` presents every frame to an
// output window that holds exactly the picture; the overlay (as before)
// puts the panel over it. A monitor that is not there is bad input; with
// one monitor, one that is keeps the overlay.
struct OutputWindow {
  int frames = 0, equal = 0;  // of the frames after the first few (the still picture settles)
};

OutputWindow run_checking_output(const std::string& control_monitor) {
  test::TempFolder folder("control-monitor");
  app::SessionOptions o;
  o.input = "synth:halves";  // a still picture
  o.style = "mosaic";
  o.lookahead = 3;
  o.frames = 12;
  o.presets_folder = (folder.path() / "presets").string();
  o.bindings_file = (folder.path() / "bindings.toml").string();
  std::ofstream(o.bindings_file) << "# none\n";
  o.control_monitor = control_monitor;
  OutputWindow seen;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) {
    const capture::PixelBuffer& picture = r.target->read_back();
    const cv::Mat shown = read_window(picture.width, picture.height);  // the output's context is current
    if (r.k < 6) return;
    ++seen.frames;
    const cv::Mat expected(picture.height, picture.width, CV_8UC3, const_cast<std::uint8_t*>(picture.rgb.data()));
    cv::Mat difference;
    cv::absdiff(shown, expected, difference);
    if (cv::countNonZero(difference.reshape(1) > 2) == 0) ++seen.equal;
  });
  EXPECT_EQ(result.exit_code, 0) << result.error;
  return seen;
}

TEST(ControlMonitor, TheOutputWindowHasNoPanelPixels) {
  NEEDS_DISPLAY();
  const OutputWindow own = run_checking_output("window");
  EXPECT_EQ(own.frames, 6);
  EXPECT_EQ(own.equal, own.frames) << "the output window showed more than the picture";
  const OutputWindow overlay = run_checking_output("");
  EXPECT_EQ(overlay.frames, 6);
  EXPECT_EQ(overlay.equal, 0) << "the overlay's panel did not show (the check would see nothing)";
}

// The performer's screen closed mid-show (its close button): the output
// presents every frame on, one line says so, and the panel comes back over
// the picture (the output then holds more than the picture).
TEST(ControlMonitor, ClosingThePerformersScreenGivesThePanelBackAndTheShowGoesOn) {
  NEEDS_DISPLAY();
  test::TempFolder folder("control-monitor-close");
  app::SessionOptions o;
  o.input = "synth:halves";
  o.style = "mosaic";
  o.lookahead = 3;
  o.frames = 30;
  o.presets_folder = (folder.path() / "presets").string();
  o.bindings_file = (folder.path() / "bindings.toml").string();
  std::ofstream(o.bindings_file) << "# none\n";
  o.control_monitor = "window";
  int frames = 0, closed_at = -1;
  std::vector<bool> equal;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) {
    ++frames;
    const capture::PixelBuffer& picture = r.target->read_back();
    const cv::Mat shown = read_window(picture.width, picture.height);
    const cv::Mat expected(picture.height, picture.width, CV_8UC3, const_cast<std::uint8_t*>(picture.rgb.data()));
    cv::Mat difference;
    cv::absdiff(shown, expected, difference);
    equal.push_back(cv::countNonZero(difference.reshape(1) > 2) == 0);
    if (r.k == 10) {
      EXPECT_TRUE(close_own_window("Cubism: performer")) << "no performer's window to close";
      closed_at = static_cast<int>(r.k);
    }
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(result.stats.frames_out, 30) << "the output stopped";
  EXPECT_EQ(frames, 30);
  ASSERT_EQ(closed_at, 10);
  ASSERT_EQ(equal.size(), 30u);
  EXPECT_TRUE(equal[8] && equal[9]) << "before the close the output showed more than the picture";
  int overlay_frames = 0;
  for (std::size_t k = 20; k < equal.size(); ++k) overlay_frames += equal[k] ? 0 : 1;
  EXPECT_EQ(overlay_frames, 10) << "the panel did not come back over the picture";
  live::RecentLog log;
  live::copy_recent_log(log);
  int said = 0;
  for (std::size_t i = 0; i < log.count; ++i)
    if (std::string(log.lines[i].data()).find("the performer's screen was closed: the panel is over the picture now") !=
        std::string::npos)
      ++said;
  EXPECT_EQ(said, 1) << "the log should say it once";
}

TEST(ControlMonitor, AMissingMonitorIsBadInputAndTheOnlyOneKeepsTheOverlay) {
  NEEDS_DISPLAY();
  const test::CommandResult missing = test::run_cubism(
      "live --input synth:ball --frames 5 --control-monitor NoSuchMonitor --no-midi --osc-port -1");
  EXPECT_EQ(missing.status, 2) << missing.output;
  EXPECT_NE(missing.output.find("--control-monitor NoSuchMonitor: no such monitor"), std::string::npos)
      << missing.output;
  const test::CommandResult only = test::run_cubism(
      "live --input synth:ball --frames 5 --control-monitor 0 --no-midi --osc-port -1");
  EXPECT_EQ(only.status, 0) << only.output;
  EXPECT_NE(only.output.find("one monitor only; the panel stays over the picture"), std::string::npos) << only.output;
}

}  // namespace
}  // namespace cubism

// Xlib last: its macros (None, Bool, Status ...) would clash above.
#include <X11/Xatom.h>
#include <X11/Xlib.h>

namespace cubism {
namespace {

bool close_own_window(const char* title) {
  Display* display = XOpenDisplay(nullptr);
  if (!display) return false;
  const Atom pid_atom = XInternAtom(display, "_NET_WM_PID", False);
  const Atom protocols = XInternAtom(display, "WM_PROTOCOLS", False);
  const Atom delete_window = XInternAtom(display, "WM_DELETE_WINDOW", False);
  Window root = DefaultRootWindow(display), parent = 0;
  Window* children = nullptr;
  unsigned count = 0;
  bool sent = false;
  if (XQueryTree(display, root, &root, &parent, &children, &count)) {
    for (unsigned i = 0; i < count && !sent; ++i) {
      char* name = nullptr;
      if (!XFetchName(display, children[i], &name) || !name) continue;
      const bool titled = std::string(name) == title;
      XFree(name);
      if (!titled) continue;
      Atom type = 0;
      int format = 0;
      unsigned long items = 0, after = 0;
      unsigned char* data = nullptr;
      const bool ours = XGetWindowProperty(display, children[i], pid_atom, 0, 1, False, XA_CARDINAL, &type, &format,
                                           &items, &after, &data) == Success &&
                        data && items == 1 && static_cast<pid_t>(*reinterpret_cast<unsigned long*>(data)) == getpid();
      if (data) XFree(data);
      if (!ours) continue;  // another test's, on the same server
      XEvent event{};
      event.xclient.type = ClientMessage;
      event.xclient.window = children[i];
      event.xclient.message_type = protocols;
      event.xclient.format = 32;
      event.xclient.data.l[0] = static_cast<long>(delete_window);
      event.xclient.data.l[1] = CurrentTime;
      sent = XSendEvent(display, children[i], False, NoEventMask, &event) != 0;
    }
    if (children) XFree(children);
  }
  XSync(display, False);
  XCloseDisplay(display);
  return sent;
}

}  // namespace
}  // namespace cubism
