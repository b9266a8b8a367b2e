// The command line: bad input exits with status 2 and one line naming what
// is wrong, leaving nothing half-written; help, version and styles work.
#include <gtest/gtest.h>

#include <cerrno>
#include <csignal>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <pty.h>
#include <sys/file.h>
#include <sys/stat.h>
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

struct BadInput {
  const char* what;
  std::string arguments;
  const char* message;  // must appear in the output
};

class CommandLineErrors : public ::testing::TestWithParam<BadInput> {};

TEST_P(CommandLineErrors, ExitWithStatusTwoAndNameWhatIsWrong) {
  test::TempFolder folder("cli");
  const BadInput& bad = GetParam();
  std::string arguments = bad.arguments;
  const std::string out = (folder.path() / "out.mp4").string();
  for (std::size_t at; (at = arguments.find("@OUT")) != std::string::npos;) arguments.replace(at, 4, out);
  for (std::size_t at; (at = arguments.find("@DIR")) != std::string::npos;) arguments.replace(at, 4, folder.path().string());
  std::ofstream(folder.path() / "garbage.mp4") << "this is not a video, only text that claims to be one\n";
  ::mkfifo((folder.path() / "device.mp4").c_str(), 0600);  // a node that is not a file, as /dev/null is
  const test::CommandResult result = test::run_cubism(arguments);
  EXPECT_EQ(result.status, 2) << bad.what << "\n" << result.output;
  EXPECT_NE(result.output.find(bad.message), std::string::npos) << bad.what << "\n" << result.output;
  // One line.
  EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
  // Nothing left that looks like a result, nor a partial one.
  EXPECT_FALSE(std::filesystem::exists(out)) << bad.what;
  for (const auto& entry : std::filesystem::directory_iterator(folder.path()))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << bad.what << ": " << entry.path();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CommandLineErrors,
    ::testing::Values(
        BadInput{"missing file", "render --input /nonexistent/clip.mp4 --style mosaic --out @OUT", "/nonexistent/clip.mp4"},
        BadInput{"undecodable file", "render --input @DIR/garbage.mp4 --style mosaic --out @OUT", "garbage.mp4"},
        BadInput{"unknown style", "render --input " + clip() + " --style cubist --out @OUT", "unknown style \"cubist\""},
        BadInput{"unknown parameter", "render --input " + clip() + " --set mosaic.zom=2 --out @OUT",
                 "unknown parameter \"mosaic.zom\""},
        BadInput{"out of range", "render --input " + clip() + " --set mosaic.zoom=40 --out @OUT",
                 "mosaic.zoom: 40 is out of range"},
        BadInput{"malformed size", "render --input " + clip() + " --size 640by480 --out @OUT", "malformed --size"},
        BadInput{"unknown synthetic scene", "render --input synth:unicorn --out @OUT", "unknown synthetic scene"},
        BadInput{"bad output name", "render --input " + clip() + " --out @DIR/out.avi", "expected a file ending in .mp4"},
        BadInput{"unknown option", "render --input " + clip() + " --out @OUT --colour red", "--colour"},
        BadInput{"unknown preset", "render --input " + clip() + " --presets @DIR --preset calm --out @OUT",
                 "no preset \"calm\" for mosaic"},
        BadInput{"malformed LFO", "render --input " + clip() + " --lfo mosaic.zoom=wobble --out @OUT",
                 "unknown shape \"wobble\""},
        BadInput{"unreadable atlas",
                 "render --input " + clip() + " --style impressionist --atlas @DIR/garbage.mp4 --out @OUT",
                 "garbage.mp4: not an image"},
        BadInput{"unknown overlay", "render --input " + clip() + " --show everything --out @OUT",
                 "--show everything: expected \"analysis\""},
        BadInput{"missing second input", "render --input " + clip() + " --input2 /nonexistent/b.mp4 --out @OUT",
                 "--input2: input \"/nonexistent/b.mp4\" does not exist"},
        BadInput{"LFO on an unknown parameter", "render --input " + clip() + " --lfo mosaic.zom=sine --out @OUT",
                 "unknown parameter \"mosaic.zom\""},
        // Values that were taken (status 0) and should not be.
        BadInput{"negative frames", "render --input " + clip() + " --frames -5 --out @OUT", "--frames -5"},
        BadInput{"no frames", "render --input " + clip() + " --frames 0 --out @OUT", "--frames 0"},
        BadInput{"empty out", "render --input " + clip() + " --out ''", "--out \"\""},
        BadInput{"negative seed", "render --input " + clip() + " --seed -1 --out @OUT", "\"-1\" is not a whole number"},
        BadInput{"seed beyond 64 bits", "render --input " + clip() + " --seed 99999999999999999999999 --out @OUT",
                 "is not a whole number"},
        BadInput{"missing atlas", "render --input " + clip() + " --style impressionist --atlas @DIR/none.png --out @OUT",
                 "--atlas \""},
        BadInput{"missing shader folder", "render --input " + clip() + " --shader-dir @DIR/none --out @OUT",
                 "--shader-dir \""},
        BadInput{"NaN fps", "render --input " + clip() + " --fps nan --out @OUT", "--fps \"nan\""},
        BadInput{"infinite fps", "render --input " + clip() + " --fps inf --out @OUT", "--fps \"inf\""},
        BadInput{"zero fps", "render --input " + clip() + " --fps 0 --out @OUT", "--fps \"0\""},
        BadInput{"negative fps", "render --input " + clip() + " --fps -1 --out @OUT", "--fps \"-1\""},
        BadInput{"NaN camera fps", "render --input " + clip() + " --camera-fps nan --out @OUT", "--camera-fps nan"},
        BadInput{"NaN LFO depth", "render --input " + clip() + " --lfo mosaic.zoom=sine:nan --out @OUT",
                 "depth must be 0..1"},
        BadInput{"NaN LFO division", "render --input " + clip() + " --lfo mosaic.zoom=sine:0.5:nan --out @OUT",
                 "division must be"},
        BadInput{"infinite LFO division", "render --input " + clip() + " --lfo mosaic.zoom=sine:0.5:inf --out @OUT",
                 "division must be"},
        BadInput{"zero size", "render --input " + clip() + " --size 0x0 --out @OUT", "malformed --size \"0x0\""},
        BadInput{"huge size", "render --input " + clip() + " --size 99999x99999 --out @OUT", "malformed --size"},
        BadInput{"OSC port beyond 65535", "live --input synth:ball --frames 3 --osc-port 70000", "--osc-port 70000"},
        BadInput{"OSC address not one", "live --input synth:ball --frames 3 --osc-bind garbage", "--osc-bind \"garbage\""},
        BadInput{"unknown MIDI API", "live --input synth:ball --frames 3 --midi-api garbage", "--midi-api \"garbage\""},
        BadInput{"live with no frames", "live --input synth:ball --frames 0", "--frames 0"},
        BadInput{"install with negative frames", "install --config @DIR/none.toml --frames -5", "--frames -5"},
        BadInput{"install with a missing shader folder", "install --config @DIR/none.toml --shader-dir @DIR/none",
                 "--shader-dir"},
        // Files that cannot be written: refused before the work (no mp4 is made).
        BadInput{"stats into a missing folder", "render --input " + clip() + " --stats @DIR/none/s.json --out @OUT",
                 "no folder"},
        BadInput{"stats into a folder", "render --input " + clip() + " --stats @DIR --out @OUT", "is a folder"},
        BadInput{"install stats into a missing folder",
                 "install --config @DIR/none.toml --stats @DIR/none/s.json", "no folder"},
        BadInput{"out onto a device", "render --input " + clip() + " --out @DIR/device.mp4", "is a device"}),
    [](const ::testing::TestParamInfo<BadInput>& info) {
      std::string name = info.param.what;
      std::replace(name.begin(), name.end(), ' ', '_');
      return name;
    });

std::string read_all(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(CommandLine, AHugeValueIsEchoedCutToOneShortLine) {
  const std::string big(100'000, 'a');  // a single argument may hold 128 kB
  for (const std::string& arguments :
       {"render --input " + clip() + " --style " + big + " --out /tmp/never.mp4",
        "render --input " + big + " --out /tmp/never.mp4", "render --input " + clip() + " --size " + big + " --out /tmp/never.mp4",
        "render --input " + clip() + " --out " + big, "render --input " + clip() + " --out /tmp/never.mp4 --" + big}) {
    const test::CommandResult result = test::run_cubism(arguments);
    EXPECT_EQ(result.status, 2) << result.output.substr(0, 300);
    EXPECT_LT(result.output.size(), 400u) << result.output.substr(0, 300);
    EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output.substr(0, 300);
    EXPECT_NE(result.output.find("aaa..."), std::string::npos) << result.output.substr(0, 300);
  }
}

// --stats and --out that are symlinks write their targets; a pipe (as
// /dev/null or /dev/stdout are nodes, not files) is written in place.
TEST(CommandLine, OutputPathsThatAreLinksOrNodesAreWrittenThroughNeverReplaced) {
  test::TempFolder folder("cli-paths");
  const std::filesystem::path stats = folder.path() / "stats.json", stats_link = folder.path() / "stats-link.json";
  const std::filesystem::path mp4 = folder.path() / "real.mp4", mp4_link = folder.path() / "link.mp4";
  std::ofstream(stats) << "old\n";
  std::filesystem::create_symlink(stats, stats_link);
  std::filesystem::create_symlink(mp4, mp4_link);  // dangling: made through, as a shell makes it
  const std::string input = " --input 'synth:ball?frames=4&size=64x48' ";
  const test::CommandResult linked =
      test::run_cubism("render -q" + input + "--out " + mp4_link.string() + " --stats " + stats_link.string());
  ASSERT_EQ(linked.status, 0) << linked.output;
  EXPECT_TRUE(std::filesystem::is_symlink(std::filesystem::symlink_status(stats_link)));
  EXPECT_TRUE(std::filesystem::is_symlink(std::filesystem::symlink_status(mp4_link)));
  EXPECT_EQ(nlohmann::json::parse(read_all(stats), nullptr, false).value("frames_out", -1), 4) << read_all(stats);
  EXPECT_GT(std::filesystem::file_size(mp4), 0u);

  const std::filesystem::path fifo = folder.path() / "stats.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Read end open first (without waiting for a writer): the stats fit the pipe's buffer.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  const test::CommandResult piped =
      test::run_cubism("render -q" + input + "--out " + (folder.path() / "b.mp4").string() + " --stats " + fifo.string());
  std::string read(1 << 16, '\0');
  const ssize_t got = ::read(reader, read.data(), read.size());
  read.resize(got > 0 ? static_cast<std::size_t>(got) : 0);
  ::close(reader);
  EXPECT_EQ(piped.status, 0) << piped.output;
  ASSERT_TRUE(std::filesystem::is_fifo(std::filesystem::symlink_status(fifo))) << "the pipe was replaced";
  EXPECT_EQ(nlohmann::json::parse(read, nullptr, false).value("frames_out", -1), 4) << read;
  // Only once a pipe was written through and kept: the machine's /dev/null, the same.
  const test::CommandResult nulled =
      test::run_cubism("render -q" + input + "--out " + (folder.path() / "c.mp4").string() + " --stats /dev/null");
  EXPECT_EQ(nulled.status, 0) << nulled.output;
  EXPECT_TRUE(std::filesystem::is_character_file(std::filesystem::symlink_status("/dev/null")));
  for (const auto& entry : std::filesystem::directory_iterator(folder.path()))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
}

// A render cut off leaves OUT.partial-PID.mp4; the next render to OUT removes
// it once no process holds it, and never one that a running render holds.
TEST(CommandLine, ARenderRemovesStalePartialsAndKeepsARunningOnes) {
  test::TempFolder folder("cli-partials");
  const std::filesystem::path out = folder.path() / "out.mp4";
  auto partial_of = [&](pid_t pid) { return folder.path() / ("out.mp4.partial-" + std::to_string(pid) + ".mp4"); };
  // A dead process's: a child that made its partial and was gone without removing it.
  const pid_t dead = ::fork();
  if (dead == 0) {
    std::ofstream(partial_of(::getpid())) << "half a video";
    ::_exit(0);
  }
  ASSERT_GT(dead, 0);
  ASSERT_EQ(::waitpid(dead, nullptr, 0), dead);
  ASSERT_TRUE(std::filesystem::exists(partial_of(dead)));
  // A running one's: a child that holds its partial's lock until told.
  int release[2], ready[2];
  ASSERT_EQ(::pipe(release), 0);
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t running = ::fork();
  if (running == 0) {
    const int fd = ::open(partial_of(::getpid()).c_str(), O_WRONLY | O_CREAT | O_EXCL, 0666);
    const char made = fd >= 0 && ::flock(fd, LOCK_EX) == 0 ? 'y' : 'n';
    if (::write(ready[1], &made, 1) != 1) ::_exit(3);
    char go = 0;
    if (::read(release[0], &go, 1) < 0) ::_exit(4);
    ::_exit(0);
  }
  ASSERT_GT(running, 0);
  char made = 0;
  ASSERT_EQ(::read(ready[0], &made, 1), 1);
  ASSERT_EQ(made, 'y');

  const test::CommandResult result =
      test::run_cubism("render -q --input 'synth:ball?frames=4&size=64x48' --out " + out.string());
  ASSERT_EQ(::write(release[1], "g", 1), 1);
  ASSERT_EQ(::waitpid(running, nullptr, 0), running);
  for (int fd : {release[0], release[1], ready[0], ready[1]}) ::close(fd);
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_TRUE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(partial_of(dead))) << "the dead render's partial is left";
  EXPECT_TRUE(std::filesystem::exists(partial_of(running))) << "the running render's partial was removed";
}

TEST(CommandLine, HelpAndVersion) {
  for (const char* command : {"--help", "live --help", "render --help", "styles --help", "devices --help", "install --help"}) {
    const test::CommandResult result = test::run_cubism(command);
    EXPECT_EQ(result.status, 0) << command;
    EXPECT_NE(result.output.find("Usage"), std::string::npos) << command;
  }
  const test::CommandResult version = test::run_cubism("--version");
  EXPECT_EQ(version.status, 0);
  EXPECT_EQ(version.output.rfind("cubism ", 0), 0u) << version.output;
  const test::CommandResult short_version = test::run_cubism("-V");
  EXPECT_EQ(short_version.status, 0);
  EXPECT_EQ(short_version.output, version.output);
}

// `cubism help [COMMAND]` prints what `cubism [COMMAND] --help` prints; an
// unknown COMMAND is one line naming the commands there are.
TEST(CommandLine, HelpCommandPrintsTheTopHelpOrACommandsHelp) {
  const test::CommandResult top = test::run_cubism("help");
  EXPECT_EQ(top.status, 0) << top.output;
  EXPECT_EQ(top.output, test::run_cubism("--help").output);
  EXPECT_NE(top.output.find("Usage: cubism [OPTIONS] [SUBCOMMAND]"), std::string::npos) << top.output;
  EXPECT_NE(top.output.find("-V,--version"), std::string::npos) << top.output;
  for (const char* command : {"live", "render", "install", "styles", "devices", "help"}) {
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

TEST(CommandLine, InstallChecksAConfigAndRefusesAMalformedOneNamingLineAndKey) {
  test::TempFolder folder("cli-install");
  const std::filesystem::path good = std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "installation.toml";
  const test::CommandResult checked = test::run_cubism("install --check --config " + good.string());
  EXPECT_EQ(checked.status, 0) << checked.output;
  EXPECT_NE(checked.output.find("3 scenes, good"), std::string::npos) << checked.output;
  const std::filesystem::path bad = folder.path() / "site.toml";
  std::ofstream(bad) << "[output]\nfps = 30\n\n[[scene]]\ninput = \"synth:ball\"\nstyle = \"cubist\"\nduration = 5\n";
  // Refused at start, before any window: status 2, one line.
  const test::CommandResult refused = test::run_cubism("install --config " + bad.string());
  EXPECT_EQ(refused.status, 2) << refused.output;
  EXPECT_NE(refused.output.find(bad.string() + ":6:"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("scene 1.style: unknown style \"cubist\""), std::string::npos) << refused.output;
  EXPECT_EQ(std::count(refused.output.begin(), refused.output.end(), '\n'), 1) << refused.output;
  // A short one, unpaced, in a window: it plays and says what it did.
  const std::filesystem::path two = folder.path() / "two.toml";
  std::ofstream(two) << "[output]\nsize = \"160x120\"\nfps = 25\n[playlist]\ncrossfade = 0.08\n"
                     << "[[scene]]\ninput = \"synth:ball?size=160x120\"\nduration = 0.4\n"
                     << "[[scene]]\ninput = \"synth:pan?size=160x120\"\nstyle = \"voronoi\"\nduration = 0.4\n";
  const std::string stats = (folder.path() / "stats.json").string();
  const test::CommandResult played =
      test::run_cubism("install --windowed --unpaced --frames 45 --stats " + stats + " --config " + two.string());
  EXPECT_EQ(played.status, 0) << played.output;
  std::ifstream in(stats);
  const nlohmann::json json = nlohmann::json::parse(in, nullptr, false);
  EXPECT_EQ(json.value("frames_out", -1), 45) << played.output;
  EXPECT_EQ(json.value("scene_turns", -1), 5) << played.output;  // turns begin at 0, 10, 20, 30, 40
  EXPECT_EQ(json.value("restarts", -1), 0);
  const test::CommandResult missing = test::run_cubism("install --config " + (folder.path() / "none.toml").string());
  EXPECT_EQ(missing.status, 2) << missing.output;
  EXPECT_NE(missing.output.find("none.toml: cannot be read"), std::string::npos) << missing.output;
}

TEST(CommandLine, DevicesListsMidiAndHidAndSaysWhatIsMissing) {
  const test::CommandResult result = test::run_cubism("devices");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("MIDI (ALSA sequencer):"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("MIDI (JACK):"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("HID (vendor:product"), std::string::npos) << result.output;
  EXPECT_EQ(result.output.find("MidiInJack::initialize: JACK server not running?\n\n"), std::string::npos)
      << "RtMidi's own stderr chatter is kept out: " << result.output;
}

TEST(CommandLine, StylesListsEveryParameterAsJson) {
  const test::CommandResult result = test::run_cubism("styles --json");
  ASSERT_EQ(result.status, 0) << result.output;
  const nlohmann::json styles = nlohmann::json::parse(result.output);
  ASSERT_TRUE(styles.is_array());
  const nlohmann::json* mosaic = nullptr;
  for (const nlohmann::json& style : styles)
    if (style["name"] == "mosaic") mosaic = &style;
  ASSERT_NE(mosaic, nullptr);
  std::set<std::string> names;
  for (const nlohmann::json& p : (*mosaic)["parameters"]) {
    names.insert(p["name"].get<std::string>());
    for (const char* field : {"type", "min", "max", "default", "read", "description"})
      EXPECT_TRUE(p.contains(field)) << p["name"] << " lacks " << field;
  }
  for (const char* name : {"mosaic.grid_x", "mosaic.grid_y", "mosaic.scale", "mosaic.scale.var", "mosaic.offset_x",
                           "mosaic.offset_x.var", "mosaic.offset_y", "mosaic.offset_y.var", "mosaic.rotation",
                           "mosaic.rotation.var", "mosaic.zoom", "mosaic.zoom.var", "mosaic.time_offset",
                           "mosaic.time_offset.var", "mosaic.gap_fill", "mosaic.texture"})
    EXPECT_TRUE(names.count(name)) << name;
  // The mix section beside the styles: the crossfader and the post controls.
  std::set<std::string> mix, sections;
  for (const nlohmann::json& section : styles) {
    sections.insert(section["name"].get<std::string>());
    if (section["name"] == "mix")
      for (const nlohmann::json& p : section["parameters"]) mix.insert(p["name"].get<std::string>());
  }
  EXPECT_TRUE(sections.count("timeslice"));
  for (const char* name : {"mix.crossfade", "mix.blend", "mix.switch_time", "mix.master", "post.brightness",
                           "post.contrast", "post.saturation", "post.freeze_release"})
    EXPECT_TRUE(mix.count(name)) << name;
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

TEST(CommandLine, RenderWritesAnMp4WithEveryFrameAndAPngFolder) {
  test::TempFolder folder("cli-out");
  const std::string mp4 = (folder.path() / "mosaic.mp4").string();
  const test::CommandResult video = test::run_cubism("render -q --input synth:ball?frames=12 --out " + mp4);
  ASSERT_EQ(video.status, 0) << video.output;
  ASSERT_TRUE(std::filesystem::exists(mp4));
  const test::CommandResult probe = test::run_cubism("render -q --input " + mp4 + " --out " +
                                                     (folder.path() / "pngs/").string() + " --size 160x120");
  ASSERT_EQ(probe.status, 0) << probe.output;
  for (int k = 0; k < 12; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", k);
    EXPECT_TRUE(std::filesystem::exists(folder.path() / "pngs" / name)) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "pngs" / "frame_00012.png"));
  EXPECT_EQ(test::read_png(folder.path() / "pngs" / "frame_00000.png").width, 160);
}

// -q is quiet for an MP4 render of a file: neither the decoder nor libx264
// nor the mp4 muxer says anything of its own. FFmpeg's lines come at -v
// and after (through the program's log, each "cubism: ..."), never raw.
TEST(CommandLine, QuietIsQuietForAnMp4RenderAndFfmpegSpeaksThroughTheLog) {
  test::TempFolder folder("cli-quiet");
  const std::string render = "render --input " + clip() + " --style mosaic --frames 10 --out ";
  const test::CommandResult quiet = test::run_cubism("-q " + render + (folder.path() / "q.mp4").string());
  EXPECT_EQ(quiet.status, 0) << quiet.output;
  EXPECT_EQ(quiet.output, "") << "-q said something";
  const test::CommandResult plain = test::run_cubism(render + (folder.path() / "n.mp4").string());
  EXPECT_EQ(plain.status, 0) << plain.output;
  EXPECT_EQ(plain.output.find("libx264"), std::string::npos) << plain.output;
  EXPECT_EQ(plain.output.find("x264 ["), std::string::npos) << plain.output;
  const test::CommandResult chatty = test::run_cubism("-vv " + render + (folder.path() / "v.mp4").string());
  EXPECT_EQ(chatty.status, 0) << chatty.output;
  EXPECT_NE(chatty.output.find("cubism: debug: ffmpeg: [libx264 @"), std::string::npos) << chatty.output;
  std::istringstream lines(chatty.output);
  for (std::string line; std::getline(lines, line);)
    EXPECT_EQ(line.rfind("cubism: ", 0), 0u) << "a line not through the log: " << line;
  EXPECT_TRUE(std::filesystem::exists(folder.path() / "q.mp4"));
  // -v: the program's info and the libraries' warnings, not libx264's info ("using cpu capabilities").
  const test::CommandResult verbose = test::run_cubism("-v " + render + (folder.path() / "w.mp4").string());
  EXPECT_EQ(verbose.status, 0) << verbose.output;
  EXPECT_NE(verbose.output.find("cubism: past: "), std::string::npos) << verbose.output;
  EXPECT_EQ(verbose.output.find("libx264"), std::string::npos) << verbose.output;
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
