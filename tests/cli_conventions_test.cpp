// The command line's conventions: `cubism help [COMMAND]`, a parse error's
// hint to --help, a render of an endless input refused, `styles` in aligned
// columns and STYLE alone with choices by name, the libraries' log levels,
// and the progress bar (its line, and on a pseudo-terminal). Beside
// cli_test, so that each stays well inside ctest's time limit on a loaded machine.
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "app/progress_bar.hpp"
#include "capture/source_log.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

std::string clip() { return (test::recordings_folder() / "testsrc-320x240.mp4").string(); }

// `cubism help [COMMAND]` prints what `cubism [COMMAND] --help` prints; an
// unknown COMMAND is one line naming the commands there are.
TEST(CommandLine, HelpCommandPrintsTheTopHelpOrACommandsHelp) {
  const test::CommandResult top = test::run_cubism("help");
  EXPECT_EQ(top.status, 0) << top.output;
  EXPECT_EQ(top.output, test::run_cubism("--help").output);
  EXPECT_NE(top.output.find("Usage: cubism [OPTIONS] [SUBCOMMAND]"), std::string::npos) << top.output;
  EXPECT_NE(top.output.find("-V,--version"), std::string::npos) << top.output;
  for (const char* command : {"render", "styles", "help"}) {
    const test::CommandResult help = test::run_cubism(std::string("help ") + command);
    EXPECT_EQ(help.status, 0) << command << "\n" << help.output;
    EXPECT_EQ(help.output, test::run_cubism(std::string(command) + " --help").output) << command;
    EXPECT_NE(help.output.find(std::string("Usage: cubism ") + command), std::string::npos) << help.output;
  }
  const test::CommandResult unknown = test::run_cubism("help rendr");
  EXPECT_EQ(unknown.status, 2);
  EXPECT_EQ(unknown.output,
            "cubism: help: unknown command \"rendr\" (commands: live, render, install, styles, devices, help)\n");
}

// A command line CLI11 cannot read: its one line, and which --help to see.
TEST(CommandLine, AParseErrorSaysWhichHelpToSee) {
  struct Case {
    std::string arguments, line;
  };
  for (const Case& c : std::vector<Case>{
           {"rendr", "cubism: The following argument was not expected: rendr (see `cubism --help`)\n"},
           {"--colour red", "cubism: The following arguments were not expected: red --colour (see `cubism --help`)\n"},
           {"render --input " + clip() + " --out /tmp/never.mp4 --quality best",
            "cubism: --quality: best not in {auto,fixed} (see `cubism render --help`)\n"},
           {"render --input " + clip(), "cubism: --out is required (see `cubism render --help`)\n"},
           {"styles --jsn", "cubism: The following argument was not expected: --jsn (see `cubism styles --help`)\n"},
           {"install --config", "cubism: --config: 1 required TEXT missing (see `cubism install --help`)\n"},
       }) {
    const test::CommandResult result = test::run_cubism(c.arguments);
    EXPECT_EQ(result.status, 2) << c.arguments;
    EXPECT_EQ(result.output, c.line) << c.arguments;
  }
  // The hint survives a huge argument cut short.
  const test::CommandResult huge = test::run_cubism("render --out /tmp/never.mp4 --" + std::string(5000, 'a'));
  EXPECT_EQ(huge.status, 2);
  EXPECT_NE(huge.output.find("aaa... (see `cubism render --help`)\n"), std::string::npos) << huge.output.substr(0, 300);
}


// A render whose input has no end of its own is refused before any work,
// unless --frames says how long.
TEST(CommandLine, ARenderOfAnEndlessInputNeedsFrames) {
  test::TempFolder folder("cli-endless");
  const std::string out = (folder.path() / "out.mp4").string();
  const std::string deck = (folder.path() / "deck.toml").string();
  std::ofstream(deck) << "[[scene]]\nname = \"camera\"\ninput = \"v4l2:/dev/video9\"\n";
  struct Case {
    std::string arguments, line;
  };
  for (const Case& c : std::vector<Case>{
           {"render --input synth:ball --out " + out,
            "cubism: --input \"synth:ball\" is endless (a synth: scene without frames=N): give --frames N\n"},
           {"render --input 'synth:pan?size=64x48&fps=30' --out " + out,
            "cubism: --input \"synth:pan?size=64x48&fps=30\" is endless (a synth: scene without frames=N): give "
            "--frames N\n"},
           {"render --input v4l2:/dev/video0 --out " + out,
            "cubism: --input \"v4l2:/dev/video0\" is a camera, endless: give --frames N\n"},
           {"render --input libcamera:0 --out " + out,
            "cubism: --input \"libcamera:0\" is a camera, endless: give --frames N\n"},
           {"render --input rtsp://camera.local/stream --out " + out,
            "cubism: --input \"rtsp://camera.local/stream\" is a network stream, maybe endless: give --frames N\n"},
           {"render --deck " + deck + " --out " + out,
            "cubism: the deck's input 0 \"v4l2:/dev/video9\" is a camera, endless: give --frames N\n"},
           // Input 0 of a bank says how long.
           {"render --input synth:ball --input " + clip() + " --out " + out,
            "cubism: --input \"synth:ball\" is endless (a synth: scene without frames=N): give --frames N\n"},
       }) {
    const test::CommandResult result = test::run_cubism(c.arguments);
    EXPECT_EQ(result.status, 2) << c.arguments;
    EXPECT_EQ(result.output, c.line) << c.arguments;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
  // With an end: frames=N, --frames, a file; a malformed synth: URI is the render's to name.
  for (const std::string& arguments :
       {"render -q --input 'synth:ball?frames=3&size=64x48' --out " + out,
        "render -q --input 'synth:ball?size=64x48' --frames 3 --out " + out,
        "render -q --input " + clip() + " --frames 3 --out " + out}) {
    const test::CommandResult result = test::run_cubism(arguments);
    EXPECT_EQ(result.status, 0) << arguments << "\n" << result.output;
    EXPECT_EQ(result.output, "") << arguments;
  }
  const test::CommandResult malformed = test::run_cubism("render --input 'synth:ball?frames=0' --out " + out);
  EXPECT_EQ(malformed.status, 2);
  EXPECT_NE(malformed.output.find("frames must be a whole number >= 1"), std::string::npos) << malformed.output;
}


// Splits a `cubism styles` row at its runs of two or more spaces: the
// columns and where each starts.
std::vector<std::pair<std::size_t, std::string>> columns_of(const std::string& row) {
  std::vector<std::pair<std::size_t, std::string>> columns;
  std::size_t at = row.find_first_not_of(' ');
  while (at != std::string::npos) {
    std::size_t end = row.find("  ", at);
    if (end == std::string::npos) end = row.size();
    columns.emplace_back(at, row.substr(at, end - at));
    at = row.find_first_not_of(' ', end);
  }
  return columns;
}

// `cubism styles`: each section's rows in columns that start at the same
// place on every row, however long a name (impressionist's are); STYLE
// alone; an unknown one named with those there are.
TEST(CommandLine, StylesListsInAlignedColumnsAndShowsOneStyle) {
  const test::CommandResult json_result = test::run_cubism("styles --json");
  ASSERT_EQ(json_result.status, 0);
  const nlohmann::json sections = nlohmann::json::parse(json_result.output);
  const test::CommandResult all = test::run_cubism("styles");
  ASSERT_EQ(all.status, 0) << all.output;
  std::istringstream lines(all.output);
  std::string line;
  for (const nlohmann::json& section : sections) {
    ASSERT_TRUE(std::getline(lines, line));
    EXPECT_EQ(line, section["name"].get<std::string>() + ": " + section["description"].get<std::string>());
    std::vector<std::size_t> starts;
    for (const nlohmann::json& p : section["parameters"]) {
      ASSERT_TRUE(std::getline(lines, line));
      const auto columns = columns_of(line);
      ASSERT_GE(columns.size(), 6u) << line;
      EXPECT_EQ(columns[0].first, 2u) << line;
      EXPECT_EQ(columns[0].second, p["name"].get<std::string>()) << line;
      EXPECT_EQ(columns[1].second, p["type"].get<std::string>()) << line;
      EXPECT_EQ(columns[3].second.rfind("default ", 0), 0u) << line;
      EXPECT_EQ(columns[4].second, p["read"].get<std::string>()) << line;
      std::vector<std::size_t> here;
      for (std::size_t c = 0; c < 5; ++c) here.push_back(columns[c].first);
      here.push_back(line.size() - p["description"].get<std::string>().size());
      EXPECT_EQ(line.substr(here[5]), p["description"].get<std::string>()) << line;
      if (starts.empty()) starts = here;
      EXPECT_EQ(here, starts) << section["name"] << ": " << line;
    }
  }
  EXPECT_FALSE(std::getline(lines, line)) << line;

  const test::CommandResult mosaic = test::run_cubism("styles mosaic");
  EXPECT_EQ(mosaic.status, 0);
  EXPECT_EQ(mosaic.output.rfind("mosaic: Hockney photo mosaic", 0), 0u) << mosaic.output;
  EXPECT_NE(mosaic.output.find("\n  mosaic.texture "), std::string::npos) << mosaic.output;
  EXPECT_EQ(mosaic.output.find("voronoi"), std::string::npos) << mosaic.output;
  EXPECT_EQ(std::count(mosaic.output.begin(), mosaic.output.end(), '\n'),
            1 + static_cast<long>(sections[0]["parameters"].size()));
  const test::CommandResult mix = test::run_cubism("styles mix");
  EXPECT_EQ(mix.status, 0);
  EXPECT_EQ(mix.output.rfind("mix: ", 0), 0u) << mix.output;
  const test::CommandResult one = test::run_cubism("styles voronoi --json");
  ASSERT_EQ(one.status, 0);
  const nlohmann::json voronoi = nlohmann::json::parse(one.output);
  ASSERT_TRUE(voronoi.is_object());
  EXPECT_EQ(voronoi["name"], "voronoi");
  for (const nlohmann::json& section : sections)
    if (section["name"] == "voronoi") {
      EXPECT_EQ(voronoi, section);
    }

  const test::CommandResult unknown = test::run_cubism("styles cubist");
  EXPECT_EQ(unknown.status, 2);
  EXPECT_EQ(unknown.output,
            "cubism: unknown style \"cubist\" (styles: mosaic, impressionist, voronoi, mondrian, shards, timeslice; "
            "shared sections: analysis, camera, mix, transport)\n");
}

// A choice's default, min and max are indices into its choices; given by name too.
TEST(CommandLine, StylesJsonNamesAChoicesDefault) {
  const test::CommandResult result = test::run_cubism("styles --json");
  ASSERT_EQ(result.status, 0);
  int choices = 0;
  for (const nlohmann::json& section : nlohmann::json::parse(result.output))
    for (const nlohmann::json& p : section["parameters"]) {
      if (p["type"] != "choice") {
        EXPECT_FALSE(p.contains("default_choice")) << p["name"];
        continue;
      }
      ++choices;
      const auto& names = p["choices"];
      EXPECT_EQ(p["default_choice"], names.at(p["default"].get<std::size_t>())) << p["name"];
      EXPECT_EQ(p["min_choice"], names.at(p["min"].get<std::size_t>())) << p["name"];
      EXPECT_EQ(p["max_choice"], names.at(p["max"].get<std::size_t>())) << p["name"];
      if (p["name"] == "mosaic.texture") {
        EXPECT_EQ(p["default_choice"], "border");
        EXPECT_EQ(p["default"], 1.0);
      }
    }
  EXPECT_GT(choices, 5);
}


// OpenCV writes to stderr itself: its level follows -q / -v / -vv.
TEST(CommandLine, OpenCvsLogLevelFollowsTheProgramsLevel) {
  namespace logging = cv::utils::logging;
  const logging::LogLevel before = logging::getLogLevel();
  capture::set_library_log_level(capture::LibraryLogLevel::errors);
  EXPECT_EQ(logging::getLogLevel(), logging::LOG_LEVEL_ERROR);
  capture::set_library_log_level(capture::LibraryLogLevel::warnings);
  EXPECT_EQ(logging::getLogLevel(), logging::LOG_LEVEL_WARNING);
  capture::set_library_log_level(capture::LibraryLogLevel::info);
  EXPECT_EQ(logging::getLogLevel(), logging::LOG_LEVEL_INFO);
  logging::setLogLevel(before);
}

// The progress line: no rate and no time left from the first frame (its
// time is the start-up's), nor until a second has passed since it.
TEST(ProgressBar, TheFirstEstimateWaitsForASecondOfFrames) {
  app::ProgressBar bar(false, 100);
  EXPECT_EQ(bar.line(1, 3.0), "[>                             ] 1/100 frames      -- fps  --:-- left");
  EXPECT_EQ(bar.line(2, 3.05), "[>                             ] 2/100 frames      -- fps  --:-- left");
  EXPECT_EQ(bar.line(10, 3.9), "[===>                          ] 10/100 frames      -- fps  --:-- left");
  // 24 frames in the second after the first: 24 fps, 75 frames left.
  EXPECT_EQ(bar.line(25, 4.0), "[=======>                      ] 25/100 frames    24.0 fps   0:03 left");
  EXPECT_EQ(bar.line(50, 5.0), "[===============>              ] 50/100 frames    24.5 fps   0:02 left");
  EXPECT_EQ(bar.line(100, 6.0), "[==============================] 100/100 frames    33.0 fps   0:00 left");
  // A short run's last line has the rate it had.
  app::ProgressBar quick(false, 4);
  EXPECT_EQ(quick.line(1, 0.5), "[=======>                      ] 1/4 frames      -- fps  --:-- left");
  EXPECT_EQ(quick.line(4, 0.6), "[==============================] 4/4 frames    30.0 fps   0:00 left");
  app::ProgressBar open_ended(false, -1);
  EXPECT_EQ(open_ended.line(1, 0.2), "1 frames      -- fps");
  EXPECT_EQ(open_ended.line(11, 1.2), "11 frames    10.0 fps");
  EXPECT_EQ(app::format_duration(0), "0:00");
  EXPECT_EQ(app::format_duration(59.6), "1:00");
  EXPECT_EQ(app::format_duration(3725), "1:02:05");
  EXPECT_EQ(app::format_duration(-1), "--:--");
  EXPECT_EQ(app::format_duration(std::numeric_limits<double>::infinity()), "--:--");
}

// Runs the binary on a pseudo-terminal (stderr a TTY, as a shell's), returns
// what it wrote there; once it has written `interrupt_at`, it gets a SIGINT
// (Ctrl-C). Status: its exit status, -1 when a signal ended it.
test::CommandResult run_on_terminal(const std::vector<std::string>& arguments, const std::string& interrupt_at = "") {
  std::vector<char*> argv;
  std::string binary = CUBISM_BINARY;
  argv.push_back(binary.data());
  std::vector<std::string> copies = arguments;
  for (std::string& a : copies) argv.push_back(a.data());
  argv.push_back(nullptr);
  int terminal = -1;
  const pid_t child = ::forkpty(&terminal, nullptr, nullptr, nullptr);
  if (child == 0) {
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  test::CommandResult result;
  if (child < 0) return result;
  char chunk[4096];
  bool interrupted = false;
  for (;;) {
    const ssize_t got = ::read(terminal, chunk, sizeof chunk);
    if (got > 0) {
      result.output.append(chunk, static_cast<std::size_t>(got));
      if (!interrupted && !interrupt_at.empty() && result.output.find(interrupt_at) != std::string::npos) {
        ::kill(child, SIGINT);
        interrupted = true;
      }
    } else if (got < 0 && errno == EINTR) continue;
    else break;  // EIO once the child's side is closed
  }
  ::close(terminal);
  int status = 0;
  ::waitpid(child, &status, 0);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// On a terminal a render draws its bar, the first frame's without an
// estimate, and ends the line, also when the render fails part way.
TEST(CommandLine, TheProgressBarOnATerminalStartsWithoutAnEstimateAndEndsItsLine) {
  test::TempFolder folder("cli-progress");
  const std::string out = (folder.path() / "out.mp4").string();
  const test::CommandResult done = run_on_terminal({"render", "--input", "synth:ball?frames=40&size=64x48", "--out", out});
  ASSERT_EQ(done.status, 0) << done.output;
  EXPECT_EQ(done.output.rfind("\r[>                             ] 1/40 frames      -- fps  --:-- left\x1b[K", 0), 0u)
      << done.output;
  const std::string last = "] 40/40 frames";
  const std::size_t at = done.output.rfind(last);
  ASSERT_NE(at, std::string::npos) << done.output;
  // The last frame's line, then the newline (the tty's \r\n).
  EXPECT_TRUE(done.output.ends_with(" 0:00 left\x1b[K\r\n")) << done.output;
  EXPECT_EQ(done.output.find('\n'), done.output.size() - 1) << "one line in all: " << done.output;

  const test::CommandResult failed =
      run_on_terminal({"render", "--input", "synth:ball?frames=40&size=64x48&fail_after=5", "--out", out});
  EXPECT_EQ(failed.status, 0) << failed.output;
  const std::size_t warning = failed.output.find("cubism: warning: ");
  ASSERT_NE(warning, std::string::npos) << failed.output;
  EXPECT_EQ(failed.output.substr(warning - 5, 5), "\x1b[K\r\n") << "the bar's line was not ended: " << failed.output;

  // Ctrl-C mid-render: the line ends before the signal ends the render.
  const test::CommandResult interrupted =
      run_on_terminal({"render", "--input", "synth:ball?frames=100000&size=64x48", "--out", out}, "/100000 frames");
  EXPECT_EQ(interrupted.status, -1) << interrupted.output;
  EXPECT_TRUE(interrupted.output.ends_with(" left\x1b[K\r\n")) << interrupted.output;
  EXPECT_EQ(std::count(interrupted.output.begin(), interrupted.output.end(), '\n'), 1);

  const test::CommandResult quiet = run_on_terminal({"-q", "render", "--input", "synth:ball?frames=40&size=64x48", "--out", out});
  EXPECT_EQ(quiet.status, 0);
  EXPECT_EQ(quiet.output, "") << "-q drew: " << quiet.output;
}

}  // namespace
}  // namespace cubism
