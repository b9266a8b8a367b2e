// Files the program writes (live/output_file.hpp): a symlink writes its
// target, a pipe or a device is written in place, what cannot be written is
// refused before anything is made, and a partial is removed by a later run
// only once its owner is gone. And what messages echo (live/echo.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <vector>
#include <sstream>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "controllers/text_file.hpp"
#include "live/echo.hpp"
#include "live/output_file.hpp"
#include "live/shard_set.hpp"
#include "render/output.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

namespace fs = std::filesystem;

std::string read_all(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int partials_in(const fs::path& folder) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.path().filename().string().find(".partial") != std::string::npos) ++n;
  return n;
}

TEST(OutputFile, ASymlinkWritesItsTargetAndStaysALink) {
  test::TempFolder folder("output-file-link");
  const fs::path target = folder.path() / "target.json", link = folder.path() / "link.json";
  std::ofstream(target) << "old\n";
  fs::create_symlink(target, link);
  ASSERT_EQ(live::write_output_file(link, "new\n"), "");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link)));
  EXPECT_EQ(read_all(target), "new\n");
  // A dangling link: its target is made, as a shell's > makes it.
  const fs::path dangling = folder.path() / "dangling.json";
  fs::create_symlink("made.json", dangling);
  ASSERT_EQ(live::write_output_file(dangling, "made\n"), "");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dangling)));
  EXPECT_EQ(read_all(folder.path() / "made.json"), "made\n");
  EXPECT_EQ(partials_in(folder.path()), 0);
}

TEST(OutputFile, APipeIsWrittenInPlaceNeverRenamedOver) {
  test::TempFolder folder("output-file-fifo");
  const fs::path fifo = folder.path() / "stats.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);  // a reader there, not waited for
  ASSERT_GE(reader, 0);
  const std::string error = live::write_output_file(fifo, "{}\n");
  std::string read(64, '\0');
  const ssize_t got = ::read(reader, read.data(), read.size());
  read.resize(got > 0 ? static_cast<std::size_t>(got) : 0);
  ::close(reader);
  ASSERT_EQ(error, "");
  EXPECT_EQ(read, "{}\n");
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
  EXPECT_EQ(partials_in(folder.path()), 0);
  live::OutputFile target;
  EXPECT_NE(live::resolve_output_file(fifo, false, target), "") << "where devices are not allowed";
}

TEST(OutputFile, DevicesAreWrittenInPlace) {
  live::OutputFile null_device;
  ASSERT_EQ(live::resolve_output_file("/dev/null", true, null_device), "");
  ASSERT_TRUE(null_device.in_place);
  EXPECT_EQ(live::write_output_file("/dev/null", "{}\n"), "");
  EXPECT_TRUE(fs::is_character_file(fs::symlink_status("/dev/null")));
  const std::string full = live::write_output_file("/dev/full", "{}\n");
  EXPECT_NE(full.find("/dev/full"), std::string::npos) << full;
  EXPECT_TRUE(fs::is_character_file(fs::symlink_status("/dev/full")));
}

TEST(OutputFile, WhatCannotBeWrittenIsRefusedBeforeAnythingIsMade) {
  test::TempFolder folder("output-file-refused");
  live::OutputFile target;
  const std::string missing = live::resolve_output_file(folder.path() / "none" / "stats.json", true, target);
  EXPECT_NE(missing.find("no folder"), std::string::npos) << missing;
  const std::string dir = live::resolve_output_file(folder.path(), true, target);
  EXPECT_NE(dir.find("is a folder"), std::string::npos) << dir;
  EXPECT_NE(live::resolve_output_file("", true, target), "");
  fs::create_symlink("loop.json", folder.path() / "loop.json");
  EXPECT_NE(live::resolve_output_file(folder.path() / "loop.json", true, target), "");
  EXPECT_NE(live::write_output_file(folder.path(), "{}"), "");
  EXPECT_TRUE(fs::is_directory(folder.path()));
  EXPECT_EQ(partials_in(folder.path()), 0);
  // A long path is said cut.
  const std::string long_name = (folder.path() / std::string(200, 'x') / "s.json").string();
  const std::string cut = live::resolve_output_file(long_name, true, target);
  EXPECT_LT(cut.size(), 250u) << cut;
}

// A child that makes a partial of `final_path`, holds it until `release` is
// written to, and exits without removing it.
pid_t hold_partial(const fs::path& final_path, int (&release)[2], int (&ready)[2]) {
  if (::pipe(release) != 0 || ::pipe(ready) != 0) return -1;
  const pid_t child = ::fork();
  if (child == 0) {
    live::PartialFile partial;
    const char made = partial.create(final_path, ".mp4").empty() ? 'y' : 'n';
    if (::write(ready[1], &made, 1) != 1) ::_exit(3);
    char go = 0;
    if (::read(release[0], &go, 1) < 0) ::_exit(4);
    ::_exit(0);  // as a killed render: its partial stays
  }
  return child;
}

TEST(PartialFile, AStalePartialIsRemovedAndALiveOneKept) {
  test::TempFolder folder("output-file-partials");
  const fs::path out = folder.path() / "out.mp4";
  int release[2], ready[2];
  const pid_t child = hold_partial(out, release, ready);
  ASSERT_GT(child, 0);
  char made = 0;
  ASSERT_EQ(::read(ready[0], &made, 1), 1);
  ASSERT_EQ(made, 'y');
  const fs::path held = folder.path() / ("out.mp4.partial-" + std::to_string(child) + ".mp4");
  ASSERT_TRUE(fs::exists(held));
  // Held by a running process: kept, by a later render's cleaning and by its own partial.
  EXPECT_EQ(live::remove_stale_partials(out, ".mp4"), 0);
  {
    live::PartialFile mine;
    ASSERT_EQ(mine.create(out, ".mp4"), "");
    EXPECT_TRUE(fs::exists(held));
  }
  // Its process gone: removed.
  ASSERT_EQ(::write(release[1], "g", 1), 1);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  for (int fd : {release[0], release[1], ready[0], ready[1]}) ::close(fd);
  ASSERT_TRUE(fs::exists(held));
  EXPECT_EQ(live::remove_stale_partials(out, ".mp4"), 1);
  EXPECT_FALSE(fs::exists(held));
  // Names not of the form are never touched; nor is a lockless one whose pid runs (this process's).
  std::ofstream(folder.path() / "out.mp4.partial-x.mp4") << "";
  std::ofstream(folder.path() / "other.mp4.partial-1.mp4") << "";
  std::ofstream(folder.path() / ("out.mp4.partial-" + std::to_string(::getpid()) + ".mp4")) << "";
  EXPECT_EQ(live::remove_stale_partials(out, ".mp4"), 0);
  EXPECT_EQ(partials_in(folder.path()), 3);
}

TEST(PartialFile, CommitMovesOverTheFinalNameAndDiscardRemoves) {
  test::TempFolder folder("output-file-commit");
  const fs::path out = folder.path() / "s.json";
  {
    live::PartialFile partial;
    ASSERT_EQ(partial.create(out), "");
    ASSERT_EQ(::write(partial.fd(), "x", 1), 1);
    ASSERT_EQ(partial.commit(), "");
  }
  EXPECT_EQ(read_all(out), "x");
  {
    live::PartialFile partial;
    ASSERT_EQ(partial.create(out), "");
  }  // not committed: gone
  EXPECT_EQ(read_all(out), "x");
  EXPECT_EQ(partials_in(folder.path()), 0);
}

TEST(Echo, LongValuesAreCutAndKeptOnOneLine) {
  const std::string big(10'000'000, 'a');
  EXPECT_EQ(live::shortened(big), std::string(80, 'a') + "...");
  EXPECT_EQ(live::quoted("ok"), "\"ok\"");
  EXPECT_EQ(live::shortened("a\nb\x01"), "a\\nb\\x01");
  EXPECT_EQ(live::escaped("a\tb\x7F\n"), "a\\tb\\x7F\\n");  // nothing cut, only escaped
  // Not cut inside a UTF-8 character: 79 bytes, then a two-byte one across the limit.
  const std::string accents = std::string(79, 'e') + "\xC3\xA9" + "tail";
  EXPECT_EQ(live::shortened(accents), std::string(79, 'e') + "...");
  const std::string message = "the following argument was not expected: --" + big + " (see --help)";
  const std::string line = live::one_line(message);
  EXPECT_LT(line.size(), 200u);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("(see --help)"), std::string::npos);
}

// The other files the program writes whole: the controllers' text files
// (bindings, presets), a shard set saved from the editor, a snapshot PNG.
// Each goes through write_output_file: a symlink writes its target, a pipe
// or a device is written where it is (never renamed over), and what cannot
// be written is one line naming it.
struct WholeFileWriter {
  const char* what;
  std::function<std::string(const fs::path&)> write;  // "" or the one line
};
std::vector<WholeFileWriter> whole_file_writers() {
  return {
      {"text file", [](const fs::path& path) { return controllers::write_text_file_atomically(path, "a = 1\n"); }},
      {"shard set", [](const fs::path& path) { return live::ShardSet::example().save(path); }},
      {"snapshot",
       [](const fs::path& path) {
         render::SnapshotOutput snapshot;
         capture::PixelBuffer pixels;
         pixels.resize(8, 6);
         std::fill(pixels.rgb.begin(), pixels.rgb.end(), std::uint8_t{200});
         if (render::OutputStatus begun = snapshot.begin(render::OutputFormat{8, 6, 25.0}); begun.failed())
           return begun.message;
         snapshot.request(path);
         if (!snapshot.wants_frame(0)) return std::string("the snapshot wanted no frame");
         const render::OutputStatus written = snapshot.write(pixels, 0);
         return written.ok() ? std::string() : written.message;
       }},
  };
}

TEST(WholeFiles, ASymlinkIsWrittenThroughAndAPipeOrDeviceIsNeverReplaced) {
  for (const WholeFileWriter& writer : whole_file_writers()) {
    SCOPED_TRACE(writer.what);
    test::TempFolder folder("whole-file");
    const fs::path target = folder.path() / "target.out", link = folder.path() / "link.out";
    std::ofstream(target) << "old\n";
    fs::create_symlink(target, link);
    ASSERT_EQ(writer.write(link), "");
    EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link))) << "the link was replaced";
    EXPECT_NE(read_all(target), "old\n");
    EXPECT_GT(fs::file_size(target), 4u);
    EXPECT_EQ(partials_in(folder.path()), 0);
    // A pipe with a reader there (not waited for): written into, kept.
    const fs::path fifo = folder.path() / "out.fifo";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
    ASSERT_GE(reader, 0);
    const std::string piped = writer.write(fifo);
    std::string read(1 << 16, '\0');
    const ssize_t got = ::read(reader, read.data(), read.size());
    ::close(reader);
    if (!fs::is_fifo(fs::symlink_status(fifo))) {  // then /dev/null is not tried
      ADD_FAILURE() << "the pipe was replaced";
      continue;
    }
    EXPECT_EQ(piped, "");
    EXPECT_GT(got, 0);
    EXPECT_EQ(partials_in(folder.path()), 0);
    // The machine's /dev/null: written, still the device.
    EXPECT_EQ(writer.write("/dev/null"), "");
    EXPECT_TRUE(fs::is_character_file(fs::symlink_status("/dev/null")));
  }
}

TEST(WholeFiles, WhatCannotBeWrittenIsOneLineNamingIt) {
  for (const WholeFileWriter& writer : whole_file_writers()) {
    SCOPED_TRACE(writer.what);
    test::TempFolder folder("whole-file-refused");
    // A "folder" that is a file (no process may make names in it, root neither).
    const fs::path file = folder.path() / "plain";
    std::ofstream(file) << "x";
    std::vector<fs::path> refused = {file / "out.json", folder.path(), "/dev/full"};
    // A folder without write permission (root writes into it all the same).
    const fs::path locked = folder.path() / "locked";
    fs::create_directory(locked);
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    if (::geteuid() != 0) refused.push_back(locked / "out.json");
    for (const fs::path& path : refused) {
      const std::string error = writer.write(path);
      EXPECT_NE(error, "") << path;
      EXPECT_EQ(error.find('\n'), std::string::npos) << error;
      EXPECT_LT(error.size(), 400u) << error;
      EXPECT_NE(error.find(live::shortened(path.string())), std::string::npos) << error;
    }
    fs::permissions(locked, fs::perms::owner_all);
    EXPECT_TRUE(fs::is_directory(folder.path()));
    EXPECT_EQ(read_all(file), "x");
    EXPECT_EQ(partials_in(folder.path()), 0);
    EXPECT_TRUE(fs::is_character_file(fs::symlink_status("/dev/full")));
  }
}

}  // namespace
}  // namespace cubism
