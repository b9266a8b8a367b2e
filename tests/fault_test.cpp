// Faults injected into a running show: an input that hangs, a disk that
// fills while recording (the output and the input), the whole process
// stopped for a second. Each asserts what a show machine needs: the show
// kept presenting frames (counted), what went wrong was said once (the
// log captured), nothing crashed, and what was recorded plays (ffprobe).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "app/session.hpp"
#include "render/gl.hpp"
#include "render/render_target.hpp"
#include "source_time.hpp"
#include "test_support.hpp"

namespace cubism::app {
namespace {

// What the process writes to stderr (the log) while one of these lives.
class StderrCapture {
 public:
  explicit StderrCapture(const std::filesystem::path& file) : file_(file) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    ::dup2(fd, 2);
    ::close(fd);
  }
  ~StderrCapture() { release(); }
  // Stops capturing; returns what was written.
  std::string release() {
    if (saved_ >= 0) {
      std::fflush(stderr);
      ::dup2(saved_, 2);
      ::close(saved_);
      saved_ = -1;
    }
    std::ifstream in(file_);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }

 private:
  std::filesystem::path file_;
  int saved_ = -1;
};

std::vector<std::string> lines_with(const std::string& text, const std::string& needle) {
  std::vector<std::string> found;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.find(needle) != std::string::npos) found.push_back(line);
  return found;
}

// Frames ffprobe decodes from `file`, or -1 when it cannot read it.
long playable_frames(const std::filesystem::path& file) {
  const std::string command = "ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames "
                              "-of csv=p=0 '" + file.string() + "' 2>/dev/null";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return -1;
  char buffer[64] = "";
  const bool read = std::fgets(buffer, sizeof buffer, pipe) != nullptr;
  const int status = ::pclose(pipe);
  if (!read || status != 0) return -1;
  return std::strtol(buffer, nullptr, 10);
}

// A small filesystem of its own (tmpfs), filled but for `room` bytes: the
// disk that fills while recording. Needs root (mount); unmounted at the end.
class FullDisk {
 public:
  FullDisk(const std::filesystem::path& at, std::size_t room) : at_(at) {
    if (::mount("tmpfs", at.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=4m") != 0) {
      error_ = std::string("mount tmpfs: ") + std::strerror(errno);
      return;
    }
    mounted_ = true;
    const std::filesystem::path filler = at / "filler";
    const int fd = ::open(filler.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    std::vector<char> block(4096, 'x');
    off_t size = 0;
    while (::write(fd, block.data(), block.size()) == static_cast<ssize_t>(block.size())) size += 4096;
    if (::ftruncate(fd, size > static_cast<off_t>(room) ? size - static_cast<off_t>(room) : 0) != 0)
      error_ = std::string("ftruncate: ") + std::strerror(errno);
    ::close(fd);
  }
  ~FullDisk() {
    if (mounted_) ::umount2(at_.c_str(), MNT_DETACH);
  }
  const std::string& error() const { return error_; }

 private:
  std::filesystem::path at_;
  bool mounted_ = false;
  std::string error_;
};

// A real full disk needs a mount, so root: `make test` and CI run as root
// (the package check installs with apt), and there a disk that cannot be
// made fails the test. Run by hand as another user, the test is skipped,
// saying so; the input recorder's write errors are still tested without
// root (record_input_test, under a file-size limit), the output
// recorder's only here.
#define REQUIRE_FULL_DISK(disk)                                                                           \
  do {                                                                                                    \
    if (!(disk).error().empty() && ::geteuid() != 0)                                                      \
      GTEST_SKIP() << "a full disk needs root to mount a small tmpfs (" << (disk).error() << ")";        \
    ASSERT_EQ((disk).error(), "");                                                                        \
  } while (0)

SessionOptions headless(const std::string& input, std::int64_t frames) {
  SessionOptions o;
  o.input = input;
  o.style = "mosaic";
  o.window = false;
  o.frames = frames;
  o.presets_folder = "/nonexistent";
  return o;
}

// An input that stops delivering for two seconds mid-show (as a network
// camera or a stuck read does): the show presents its held picture all the
// while, says once that the input is quiet, and goes on when frames return.
TEST(FaultInjection, AnInputThatHangsHoldsThePictureSaysSoOnceAndTheShowGoesOn) {
  test::TempFolder folder("fault-hang");
  SessionOptions o = headless("synth:ball?size=160x120&fps=50&stall_after=40&stall_seconds=2", -1);
  o.lookahead = 3;
  std::int64_t presented = 0;
  double last_t = -1.0, t_before_stall = -1.0;
  bool went_back = false, time_went_back = false;
  StderrCapture log(folder.path() / "log");
  const SessionResult result = run_live(o, [&](FrameReport& r) {
    ++presented;
    if (r.t < last_t) time_went_back = true;
    if (r.t > 36.0 && t_before_stall < 0) t_before_stall = r.t;
    if (r.t >= 60.0) went_back = true;  // frames after the stall: the input came back
    last_t = r.t;
    if (went_back && r.t >= 80.0) r.quit = true;
  });
  const std::string said = log.release();
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_TRUE(went_back) << "the show went on past the stall";
  EXPECT_FALSE(time_went_back);
  EXPECT_GE(presented, 60);
  EXPECT_GT(result.stats.held, 0) << "the held picture was presented while the input was quiet";
  EXPECT_EQ(lines_with(said, "no input frame").size(), 1u) << said;
}

// The disk fills while the output is recorded: the recording stops there,
// closed so that what was written plays; the show presents every frame it
// was asked for; the failure is one line.
TEST(FaultInjection, ADiskThatFillsWhileRecordingTheOutputStopsTheRecordingOnceAndTheShowGoesOn) {
  test::TempFolder folder("fault-full-output");
  const std::filesystem::path disk_at = folder.path() / "disk";
  std::filesystem::create_directory(disk_at);
  FullDisk disk(disk_at, 48 * 1024);
  REQUIRE_FULL_DISK(disk);
  SessionOptions o = headless("synth:ball?size=320x240&fps=100", 300);
  o.record_output = (disk_at / "show.mkv").string();
  std::int64_t presented = 0;
  StderrCapture log(folder.path() / "log");
  const SessionResult result = run_live(o, [&](FrameReport&) { ++presented; });
  const std::string said = log.release();
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(presented, 300) << "the show went on";
  EXPECT_GT(result.stats.output_recorded, 0);
  EXPECT_LT(result.stats.output_recorded, 300) << "the disk was full before the end";
  const std::vector<std::string> failures = lines_with(said, "No space left on device");
  EXPECT_EQ(failures.size(), 1u) << said;
  const long frames = playable_frames(o.record_output);
  EXPECT_GT(frames, 0) << "what was written plays";
  EXPECT_LE(frames, result.stats.output_recorded);
}

// The disk fills while the input is recorded (--record-input): the same.
TEST(FaultInjection, ADiskThatFillsWhileRecordingTheInputStopsTheRecordingOnceAndTheShowGoesOn) {
  test::TempFolder folder("fault-full-input");
  const std::filesystem::path disk_at = folder.path() / "disk";
  std::filesystem::create_directory(disk_at);
  FullDisk disk(disk_at, 256 * 1024);
  REQUIRE_FULL_DISK(disk);
  SessionOptions o = headless("synth:ball?size=160x120&fps=100", 200);
  o.record_input = (disk_at / "input.mkv").string();
  std::int64_t presented = 0;
  StderrCapture log(folder.path() / "log");
  const SessionResult result = run_live(o, [&](FrameReport&) { ++presented; });
  const std::string said = log.release();
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(presented, 200) << "the show went on";
  EXPECT_EQ(lines_with(said, "No space left on device").size(), 1u) << said;
  // What was written plays: the finished file, or the partial one left for inspection.
  std::filesystem::path written = o.record_input;
  if (!std::filesystem::exists(written)) written += ".partial.mkv";
  const long frames = playable_frames(written);
  EXPECT_GT(frames, 0) << "what was written plays: " << written << "\n" << said;
}

// A framebuffer that cannot be made mid-show (one beyond the GL limits,
// asked for on the GL thread in the middle of ten frames in a row): the
// show presents every frame it was asked for, the failure is said (at most
// once a second, with a count of the frames since), and the frames after
// it are drawn as before.
TEST(FaultInjection, AFramebufferThatCannotBeMadeMidShowIsSaidAndTheShowGoesOn) {
  test::TempFolder folder("fault-framebuffer");
  SessionOptions o = headless("synth:ball?size=160x120&fps=25", 60);
  std::int64_t presented = 0, failed = 0;
  std::chrono::steady_clock::time_point first_failure, last_failure;
  StderrCapture log(folder.path() / "log");
  const SessionResult result = run_live(o, [&](FrameReport& r) {
    ++presented;
    if (r.k >= 20 && r.k < 30) {
      GLint limit = 0;
      glGetIntegerv(GL_MAX_TEXTURE_SIZE, &limit);
      last_failure = std::chrono::steady_clock::now();
      if (failed++ == 0) first_failure = last_failure;
      render::RenderTarget beyond(limit + 1, 16);  // throws
    }
  });
  const std::string said = log.release();
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(presented, 60) << "the show went on";
  EXPECT_EQ(failed, 10);
  const std::size_t lines = lines_with(said, "cannot make an offscreen").size();
  const double seconds = std::chrono::duration<double>(last_failure - first_failure).count();
  EXPECT_GE(lines, 1u) << said;
  EXPECT_LE(lines, 1u + static_cast<std::size_t>(seconds)) << "at most once a second\n" << said;
}

const std::vector<std::string> kIdentity = {
    "mosaic.grid_x=1",       "mosaic.grid_y=1",      "mosaic.scale=1",      "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none"};

// The whole process stopped for a second (SIGSTOP, then SIGCONT from a
// child, as a busy machine or a swap storm stops it): afterwards every
// presented frame still shows the time the engine sliced, inside the
// look-ahead window. The cube's time base is the source's: a stall (and the
// capture queue's drops while the analysis catches up) skips frames, each
// stood in for by the frame before it; it never shifts the frames after.
TEST(FaultInjection, AStallOfTheWholeProcessSkipsFramesAndNeverShiftsTheirTime) {
  SessionOptions o = headless("synth:index?fps=50", 150);
  o.sets = kIdentity;
  o.lookahead = 3;
  o.past = 5;
  o.grow_past = false;  // a cube of 9 exactly: mosaic's range would grow it
  std::vector<test::ShownFrame> shown;
  pid_t stopper = -1;
  const SessionResult result = run_live(o, [&](FrameReport& r) {
    shown.push_back(test::shown_frame(r));
    if (r.k == 40) {
      const pid_t parent = ::getpid();
      stopper = ::fork();
      if (stopper == 0) {  // only async-signal-safe calls here
        ::kill(parent, SIGSTOP);
        const timespec second{1, 0};
        ::nanosleep(&second, nullptr);
        ::kill(parent, SIGCONT);
        ::_exit(0);
      }
    }
  });
  ASSERT_GT(stopper, 0);
  int status = 0;
  ASSERT_EQ(::waitpid(stopper, &status, 0), stopper);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(shown.size(), 150u);
  test::expect_source_time(shown, o.lookahead, result.stats);
}

}  // namespace
}  // namespace cubism::app
