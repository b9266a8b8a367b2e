// A long installation compressed for CI: 160x120, 20,000 frames, a scene
// change every 10 frames (2,000 of them, each a crossfade), the log at -v
// into a file that rotates. Nothing may grow: the peak resident memory at
// the end is within 5% of the peak after the first 1,000 frames, and the
// log stays within its files. Its own executable, so the memory it reads
// is this run's alone.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "app/installation.hpp"
#include "live/log.hpp"
#include "test_support.hpp"

namespace cubism::app {
namespace {

// VmHWM of this process in kB: the peak resident memory so far.
long peak_resident_kb() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

TEST(InstallationSoak, TwentyThousandFramesAndTwoThousandSceneChangesKeepMemoryAndLogFlat) {
  test::TempFolder folder("install-soak");
  InstallOptions options;
  options.window = false;
  options.paced = false;
  options.frames = 20000;
  InstallConfig& c = options.config;
  c.width = 160;
  c.height = 120;
  c.fps = 25.0;
  c.crossfade = 0.04;  // a frame
  c.lookahead = 2;
  c.past = 2;
  c.log_file = (folder.path() / "site.log").string();
  c.log_max_bytes = 16 * 1024;
  c.log_keep = 2;
  SceneConfig ball;
  ball.input = "synth:ball?size=160x120";
  ball.duration = 0.4;  // 10 frames
  SceneConfig index = ball;
  index.input = "synth:index?size=160x120";
  index.sets = {"post.saturation=0.5"};  // through the mixer's own pictures
  ball.name = "ball";
  index.name = "index";
  c.scenes = {ball, index};

  const live::LogLevel level = live::log_level();
  live::set_log_level(live::LogLevel::info);  // every scene's start is logged
  long after_first_thousand = -1;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    if (frame.k == 999) after_first_thousand = peak_resident_kb();
  });
  live::set_log_level(level);
  const long at_end = peak_resident_kb();

  EXPECT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(result.frames_out, 20000);
  EXPECT_EQ(result.scene_starts, 2000);
  EXPECT_EQ(result.restarts, 0);
  ASSERT_GT(after_first_thousand, 0);
  RecordProperty("peak_kb_after_1000", std::to_string(after_first_thousand));
  RecordProperty("peak_kb_at_end", std::to_string(at_end));
  std::printf("peak resident memory: %ld kB after 1,000 frames, %ld kB after 20,000\n", after_first_thousand, at_end);
  EXPECT_LE(at_end, after_first_thousand * 105 / 100);
  // The log rotated and kept to its files (site.log, site.1.log, site.2.log).
  for (const char* name : {"site.log", "site.1.log", "site.2.log"}) {
    const std::filesystem::path file = folder.path() / name;
    ASSERT_TRUE(std::filesystem::exists(file)) << file;
    EXPECT_LE(std::filesystem::file_size(file), c.log_max_bytes) << file;
  }
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "site.3.log"));
}

}  // namespace
}  // namespace cubism::app
