// Where the shipped data is found (live/data_paths.hpp): beside the program
// in any prefix, then (only for a program in the build tree) the source
// folder, then under $XDG_DATA_DIRS; and the clip played when no input is
// named (app::default_input). The installed program itself, moved and run
// from elsewhere, is tests/install_test.sh's.
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "app/session.hpp"
#include "live/data_paths.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using cubism::live::data_search;
using cubism::live::find_data;

// Sets (or, with no value, unsets) a variable for a scope.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, std::optional<std::string> value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) ::setenv(name, value->c_str(), 1);
    else ::unsetenv(name);
  }
  ~ScopedEnvironment() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

void touch(const fs::path& file) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << "x";
}

TEST(DataPaths, AProgramInAnyPrefixFindsItsDataBesideItself) {
  cubism::test::TempFolder prefix("data-prefix");
  touch(prefix.path() / "share" / "cubism" / "recordings" / "street-640x480.mp4");
  const ScopedEnvironment xdg("XDG_DATA_DIRS", (prefix.path() / "nothing").string());
  const fs::path program = prefix.path() / "bin" / "cubism";
  EXPECT_EQ(find_data("recordings/street-640x480.mp4", program),
            prefix.path() / "share" / "cubism" / "recordings" / "street-640x480.mp4");
  EXPECT_EQ(find_data("recordings", program), prefix.path() / "share" / "cubism" / "recordings");
  // Outside the build tree, what is not beside the program is not taken from the source folder.
  EXPECT_TRUE(find_data("presets", program).empty());
  for (const fs::path& place : data_search("presets", program))
    EXPECT_NE(place, fs::path(CUBISM_TEST_DATA).parent_path() / "presets") << place;
}

TEST(DataPaths, ThenUnderEachXdgDataDirInOrderRelativeEntriesIgnored) {
  cubism::test::TempFolder root("data-xdg");
  const fs::path first = root.path() / "first", second = root.path() / "second";
  touch(second / "cubism" / "presets" / "calm.toml");
  const ScopedEnvironment xdg("XDG_DATA_DIRS", first.string() + "::relative/share:" + second.string() + ":");
  const fs::path program = root.path() / "bin" / "cubism";
  EXPECT_EQ(find_data("presets", program), second / "cubism" / "presets");
  touch(first / "cubism" / "presets" / "calm.toml");
  EXPECT_EQ(find_data("presets", program), first / "cubism" / "presets");
  touch(root.path() / "share" / "cubism" / "presets" / "calm.toml");
  EXPECT_EQ(find_data("presets", program), root.path() / "share" / "cubism" / "presets");

  const std::vector<fs::path> places = data_search("presets", program);
  ASSERT_EQ(places.size(), 3u);
  EXPECT_EQ(places[0], root.path() / "share" / "cubism" / "presets");
  EXPECT_EQ(places[1], first / "cubism" / "presets");
  EXPECT_EQ(places[2], second / "cubism" / "presets");
}

TEST(DataPaths, XdgDataDirsUnsetMeansUsrLocalShareThenUsrShare) {
  const ScopedEnvironment xdg("XDG_DATA_DIRS", std::nullopt);
  const std::vector<fs::path> places = data_search("presets", "/opt/cubism/bin/cubism");
  ASSERT_EQ(places.size(), 3u);
  EXPECT_EQ(places[0], fs::path("/opt/cubism/share/cubism/presets"));
  EXPECT_EQ(places[1], fs::path("/usr/local/share/cubism/presets"));
  EXPECT_EQ(places[2], fs::path("/usr/share/cubism/presets"));
}

// This test's own program lies in the build tree: the source folder's data, after what is beside it.
TEST(DataPaths, AProgramInTheBuildTreeReadsTheSourceFolder) {
  cubism::test::TempFolder empty("data-none");
  const ScopedEnvironment xdg("XDG_DATA_DIRS", empty.path().string());
  const fs::path source_recordings = cubism::test::recordings_folder();
  EXPECT_TRUE(fs::equivalent(find_data("recordings"), source_recordings));
  EXPECT_TRUE(fs::equivalent(find_data("recordings", CUBISM_BINARY), source_recordings));
  EXPECT_TRUE(fs::equivalent(find_data("presets"), source_recordings.parent_path() / "presets"));
}

TEST(DefaultInput, TheBundledStreetClipElseCubismRecordingsElseSynthetic) {
  {
    const ScopedEnvironment recordings("CUBISM_RECORDINGS", std::nullopt);
    EXPECT_TRUE(fs::equivalent(cubism::app::default_input(), cubism::test::recordings_folder() / "street-640x480.mp4"));
  }
  cubism::test::TempFolder folder("data-recordings");
  const ScopedEnvironment recordings("CUBISM_RECORDINGS", folder.path().string());
  EXPECT_EQ(cubism::app::default_input(), "synth:ball");
  touch(folder.path() / "testsrc-320x240.mp4");
  EXPECT_EQ(cubism::app::default_input(), (folder.path() / "testsrc-320x240.mp4").string());
  touch(folder.path() / "ball-320x240.mp4");
  EXPECT_EQ(cubism::app::default_input(), (folder.path() / "ball-320x240.mp4").string());
}

}  // namespace
