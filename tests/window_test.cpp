// The live window under a real X server (make test starts Xvfb): it opens,
// presents the asked number of frames and exits cleanly.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "render/gl_context.hpp"
#include "render/output.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

TEST(LiveWindow, PresentsNFramesAndQuits) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  test::TempFolder folder("window");
  const std::string stats = (folder.path() / "stats.json").string();
  const test::CommandResult result =
      test::run_cubism("live -v --input synth:ball --style mosaic --frames 20 --lookahead 3 --stats " + stats);
  EXPECT_EQ(result.status, 0) << result.output;
  std::ifstream in(stats);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"frames_out\": 20"), std::string::npos) << text;
}

TEST(LiveWindow, ABrokenShaderFolderStillPlays) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  test::TempFolder folder("window-shaders");
  std::ofstream(folder.path() / "sprite.frag") << "#version 330 core\nvoid main() { broken }\n";
  const test::CommandResult result = test::run_cubism("live --input synth:ball --frames 5 --shader-dir " +
                                                      folder.path().string());
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("sprite.frag"), std::string::npos) << result.output;
}

// Fullscreen on a monitor named by index or by part of its name; one that
// is not there is bad input naming it and the monitors there are.
TEST(LiveWindow, FullscreenOnAChosenMonitorAndAMissingOneSaysSo) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  const test::CommandResult by_index = test::run_cubism("live --input synth:ball --frames 5 --monitor 0 --no-midi --osc-port -1");
  EXPECT_EQ(by_index.status, 0) << by_index.output;
  const test::CommandResult missing = test::run_cubism("live --input synth:ball --frames 5 --monitor NoSuchMonitor --no-midi --osc-port -1");
  EXPECT_EQ(missing.status, 2) << missing.output;
  EXPECT_NE(missing.output.find("--monitor NoSuchMonitor: no such monitor (there is 0: "), std::string::npos) << missing.output;
}

// Fullscreen hides the cursor, frame after frame (the GUI layer must not
// bring it back), except while something over the picture wants it; a
// window shows it.
TEST(LiveWindow, FullscreenHidesTheCursorUnlessThePanelWantsIt) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  render::WindowOptions options;
  options.width = 320;
  options.height = 240;
  options.fullscreen = true;
  std::string error;
  auto window = render::WindowContext::open(options, error);
  ASSERT_TRUE(window) << error;
  render::RenderTarget picture(320, 240);
  render::WindowOutput output(*window);
  auto present = [&](int frames) {
    for (int i = 0; i < frames; ++i) {
      window->poll();
      ASSERT_EQ(output.present(picture), "");
    }
  };
  present(3);
  EXPECT_TRUE(window->cursor_hidden());
  window->want_cursor(true);  // the panel is up
  present(2);
  EXPECT_FALSE(window->cursor_hidden());
  window->want_cursor(false);
  present(2);
  EXPECT_TRUE(window->cursor_hidden());
  window->set_fullscreen(false);
  present(2);
  EXPECT_FALSE(window->cursor_hidden());
}

}  // namespace
}  // namespace cubism
