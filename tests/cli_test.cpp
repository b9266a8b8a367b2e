// The command line: bad input exits with status 2 and one line naming what
// is wrong, leaving nothing half-written; help, version and styles work.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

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

}  // namespace
}  // namespace cubism
