// The command line: bad input exits with status 2 and one line naming what
// is wrong, leaving nothing half-written; help, version and styles work.
#include <gtest/gtest.h>

#include <fstream>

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
  const test::CommandResult result = test::run_cubism(arguments);
  EXPECT_EQ(result.status, 2) << bad.what << "\n" << result.output;
  EXPECT_NE(result.output.find(bad.message), std::string::npos) << bad.what << "\n" << result.output;
  // One line.
  EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
  // Nothing left that looks like a result.
  EXPECT_FALSE(std::filesystem::exists(out)) << bad.what;
  EXPECT_FALSE(std::filesystem::exists(out + ".partial.mp4")) << bad.what;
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
                 "unknown parameter \"mosaic.zom\""}),
    [](const ::testing::TestParamInfo<BadInput>& info) {
      std::string name = info.param.what;
      std::replace(name.begin(), name.end(), ' ', '_');
      return name;
    });

TEST(CommandLine, HelpAndVersion) {
  for (const char* command : {"--help", "live --help", "render --help", "styles --help", "devices --help", "install --help"}) {
    const test::CommandResult result = test::run_cubism(command);
    EXPECT_EQ(result.status, 0) << command;
    EXPECT_NE(result.output.find("Usage"), std::string::npos) << command;
  }
  const test::CommandResult version = test::run_cubism("--version");
  EXPECT_EQ(version.status, 0);
  EXPECT_EQ(version.output.rfind("cubism ", 0), 0u) << version.output;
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

}  // namespace
}  // namespace cubism
