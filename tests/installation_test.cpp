// The installation: its config (good files, each malformed kind named by
// line and key), the schedule, the watch, and runs of a playlist that
// switch and crossfade at their frames, restart what fails and log it.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <unistd.h>
#include <fstream>
#include <regex>
#include <sstream>

#include "app/install_config.hpp"
#include "app/installation.hpp"
#include "app/output_health.hpp"
#include "capture/frame.hpp"
#include "capture/frame_source.hpp"
#include "capture/network_source.hpp"
#include "render/mapping.hpp"
#include "live/log.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism::app {
namespace {

std::string parse(const std::string& text, InstallConfig& config, const std::filesystem::path& folder = ".") {
  return parse_install_config(text, "site.toml", folder, config);
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

double mean_luma(const capture::PixelBuffer& picture) {
  double sum = 0.0;
  for (std::size_t i = 0; i + 2 < picture.rgb.size(); i += 3)
    sum += 0.299 * picture.rgb[i] + 0.587 * picture.rgb[i + 1] + 0.114 * picture.rgb[i + 2];
  return sum / (static_cast<double>(picture.rgb.size()) / 3.0);
}

TEST(InstallConfig, AGoodFileGivesEveryValueAndPathsFromItsFolder) {
  test::TempFolder folder("install-config");
  std::ofstream(folder.path() / "clip.mp4") << "x";
  InstallConfig config;
  const std::string error = parse(R"(
[output]
fullscreen = false
monitor = "HDMI"
size = "640x360"
fit = "crop"
fps = 50
heartbeat = "beat"
record = "show.mkv"
v4l2_out = "/dev/video10"

[playlist]
loop = false
crossfade = 1.5
lookahead = 8
past = 20
seed = 7

[[schedule]]
from = "22:00"
to = "02:00"
days = ["fri", "sat"]

[log]
file = "logs/site.log"
max_kb = 64
keep = 3

[watch]
black_seconds = 4
stuck_seconds = 6.5

[[scene]]
name = "street"
input = "clip.mp4"
style = "voronoi"
style_b = "mosaic"
set = ["voronoi.seeds=300", "mix.crossfade=0.5"]
duration = 30

[[scene]]
input = "synth:pan"
duration = 12.5
camera_size = "640x480"
camera_fps = 60
)", config, folder.path());
  ASSERT_EQ(error, "");
  EXPECT_FALSE(config.fullscreen);
  EXPECT_EQ(config.monitor, "HDMI");
  EXPECT_EQ(config.width, 640);
  EXPECT_EQ(config.height, 360);
  EXPECT_EQ(config.fit, "crop");
  EXPECT_EQ(config.fps, 50.0);
  EXPECT_EQ(config.heartbeat, (folder.path() / "beat").string());
  EXPECT_EQ(config.record, (folder.path() / "show.mkv").string());
  EXPECT_EQ(config.v4l2_out, "/dev/video10");
  EXPECT_FALSE(config.loop);
  EXPECT_EQ(config.crossfade, 1.5);
  EXPECT_EQ(config.lookahead, 8);
  EXPECT_EQ(config.past, 20);
  EXPECT_EQ(config.seed, 7u);
  ASSERT_EQ(config.schedule.size(), 1u);
  EXPECT_EQ(config.schedule[0].from_minute, 22 * 60);
  EXPECT_EQ(config.schedule[0].to_minute, 2 * 60);
  EXPECT_EQ(config.schedule[0].days, (1 << 4) | (1 << 5));
  EXPECT_EQ(config.log_file, (folder.path() / "logs/site.log").string());
  EXPECT_EQ(config.log_max_bytes, 64u * 1024u);
  EXPECT_EQ(config.log_keep, 3);
  EXPECT_EQ(config.black_seconds, 4.0);
  EXPECT_EQ(config.stuck_seconds, 6.5);
  EXPECT_EQ(config.absent_seconds, 2.0);  // the defaults stay
  ASSERT_EQ(config.scenes.size(), 2u);
  EXPECT_EQ(config.scenes[0].name, "street");
  EXPECT_EQ(config.scenes[0].input, (folder.path() / "clip.mp4").string());
  EXPECT_EQ(config.scenes[0].style, "voronoi");
  EXPECT_EQ(config.scenes[0].style_b, "mosaic");
  EXPECT_EQ(config.scenes[0].sets.size(), 2u);
  EXPECT_EQ(config.scenes[0].duration, 30.0);
  EXPECT_EQ(config.scenes[1].name, "scene 2");
  EXPECT_EQ(config.scenes[1].style, "mosaic");
  EXPECT_EQ(config.scenes[1].duration, 12.5);
  EXPECT_EQ(config.scenes[0].camera_size, "1280x720");  // the default
  EXPECT_EQ(config.scenes[1].camera_size, "640x480");
  EXPECT_EQ(config.scenes[1].camera_fps, 60.0);
}

TEST(InstallConfig, TheExampleInDocsIsGood) {
  InstallConfig config;
  const std::filesystem::path example = std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "installation.toml";
  EXPECT_EQ(load_install_config(example, config), "");
  EXPECT_GE(config.scenes.size(), 3u);
  EXPECT_FALSE(config.schedule.empty());
}

struct Malformed {
  const char* what;
  const char* text;
  const char* where;    // the message starts with this
  const char* names;    // and names this
};

class InstallConfigErrors : public testing::TestWithParam<Malformed> {};

TEST_P(InstallConfigErrors, AreRefusedNamingTheLineAndTheKey) {
  InstallConfig config;
  config.fps = 12.0;  // untouched on failure
  const std::string error = parse(GetParam().text, config);
  EXPECT_EQ(error.rfind(GetParam().where, 0), 0u) << error;
  EXPECT_NE(error.find(GetParam().names), std::string::npos) << error;
  EXPECT_EQ(config.fps, 12.0);
}

constexpr const char* kScene = "\n[[scene]]\ninput = \"synth:ball\"\nduration = 5\n";

INSTANTIATE_TEST_SUITE_P(
    EachKind, InstallConfigErrors,
    testing::Values(
        Malformed{"syntax", "[output]\nfps = = 3\n", "site.toml:2:", ""},
        Malformed{"unknown table key", "[output]\nsize = \"320x240\"\nfullscren = true\n", "site.toml:3:", "fullscren"},
        Malformed{"unknown top key", "outputs = 3\n", "site.toml:1:", "outputs"},
        Malformed{"type", "[output]\nfps = \"fast\"\n", "site.toml:2:", "output.fps"},
        Malformed{"range", "[playlist]\n\ncrossfade = -1\n", "site.toml:3:", "playlist.crossfade"},
        Malformed{"size", "[output]\nsize = \"big\"\n", "site.toml:2:", "output.size"},
        Malformed{"no scenes", "[output]\nfps = 30\n", "site.toml:1:", "no scenes"},
        Malformed{"no input", "[[scene]]\nstyle = \"mosaic\"\nduration = 3\n", "site.toml:1:", "no input"},
        Malformed{"no duration", "[[scene]]\ninput = \"synth:ball\"\n", "site.toml:1:", "no duration"},
        Malformed{"fit", "[output]\nfit = \"zoom\"\n", "site.toml:2:",
                  "output.fit: \"zoom\" is not letterbox, crop or stretch"},
        Malformed{"zero duration", "[[scene]]\ninput = \"synth:ball\"\nduration = 0\n", "site.toml:3:", "scene 1.duration"},
        Malformed{"style", "[[scene]]\ninput = \"synth:ball\"\nduration = 3\n[[scene]]\ninput = \"synth:pan\"\n"
                           "style = \"cubist\"\nduration = 3\n", "site.toml:6:", "scene 2.style"},
        Malformed{"parameter", "[[scene]]\ninput = \"synth:ball\"\nduration = 3\nset = [\"mosaic.zooom=2\"]\n",
                  "site.toml:4:", "mosaic.zooom"},
        Malformed{"value", "[[scene]]\ninput = \"synth:ball\"\nduration = 3\nset = [\"mix.master=7\"]\n",
                  "site.toml:4:", "mix.master"},
        Malformed{"file input", "[[scene]]\ninput = \"no-such-clip.mp4\"\nduration = 3\n", "site.toml:2:",
                  "no-such-clip.mp4"},
        Malformed{"synth input", "[[scene]]\ninput = \"synth:ball?speed=3\"\nduration = 3\n", "site.toml:2:",
                  "speed"},
        Malformed{"preset", "[playlist]\npresets = \"/nonexistent\"\n[[scene]]\ninput = \"synth:ball\"\n"
                            "preset = \"calm\"\nduration = 3\n", "site.toml:5:", "calm"},
        Malformed{"scene key", "[[scene]]\ninput = \"synth:ball\"\nduraton = 3\n", "site.toml:3:", "duraton"},
        Malformed{"schedule time", "[[schedule]]\nfrom = \"25:00\"\nto = \"03:00\"\n", "site.toml:2:", "schedule.from"},
        Malformed{"schedule day", "[[schedule]]\nfrom = \"10:00\"\nto = \"11:00\"\ndays = [\"mon\", \"funday\"]\n",
                  "site.toml:4:", "schedule.days"},
        Malformed{"no days", "[[schedule]]\nfrom = \"10:00\"\nto = \"11:00\"\ndays = []\n", "site.toml:4:",
                  "schedule.days: no days"},
        Malformed{"from at midnight", "[[schedule]]\nfrom = \"24:00\"\nto = \"03:00\"\n", "site.toml:2:",
                  "schedule.from"},
        Malformed{"camera size", "[[scene]]\ninput = \"v4l2:/dev/video0\"\nduration = 3\ncamera_size = \"hd\"\n",
                  "site.toml:4:", "scene 1.camera_size"},
        Malformed{"log keep", "[log]\nkeep = 0\n", "site.toml:2:", "log.keep"},
        Malformed{"stream url", "[output]\nstream = \"http://127.0.0.1:9000\"\n", "site.toml:2:",
                  "output.stream: \"http://127.0.0.1:9000\": expected srt://"},
        Malformed{"mapping file", "[output]\nmapping = \"/nonexistent/wall.toml\"\n", "site.toml:2:",
                  "output.mapping: /nonexistent/wall.toml: cannot read the mapping"}),
    [](const testing::TestParamInfo<Malformed>& info) {
      std::string name = info.param.what;
      for (char& c : name)
        if (c == ' ') c = '_';
      return name;
    });

// NaN passes `x < lo || x > hi`: every number of the file is checked so
// that NaN and the infinities are outside its range (an installation at
// fps = nan paced at -2147483648 fps).
TEST(InstallConfig, NanAndInfinityAreOutsideEveryRange) {
  struct Case {
    std::string text;
    const char* names;
  };
  const std::string scene = "[[scene]]\ninput = \"synth:ball\"\nduration = 5\n";
  std::vector<Case> cases;
  for (const char* bad : {"nan", "+inf", "-inf", "-nan"}) {
    const std::string v = bad;
    cases.push_back({"[output]\nfps = " + v + "\n" + scene, "output.fps: "});
    cases.push_back({"[playlist]\ncrossfade = " + v + "\n" + scene, "playlist.crossfade: "});
    for (const char* key : {"absent_seconds", "stuck_seconds", "black_seconds", "silent_seconds"})
      cases.push_back({"[watch]\n" + std::string(key) + " = " + v + "\n" + scene, key});
    cases.push_back({"[[scene]]\ninput = \"synth:ball\"\nduration = " + v + "\n", "scene 1.duration: "});
    cases.push_back({scene + "camera_fps = " + v + "\n", "scene 1.camera_fps: "});
  }
  for (const Case& c : cases) {
    InstallConfig config;
    const std::string error = parse(c.text, config);
    EXPECT_NE(error.find(c.names), std::string::npos) << error << "\nfor:\n" << c.text;
    EXPECT_NE(error.find(" is outside "), std::string::npos) << error;
  }
  InstallConfig config;
  const std::string huge = parse("[output]\nfps = 1e308\n" + scene, config);
  EXPECT_NE(huge.find("output.fps: 1e+308 is outside 1 .. 240"), std::string::npos) << "a number, not 309 digits: " << huge;
}

// A config made in code is checked as a file is: run_installation refuses a NaN rate before the first frame.
TEST(InstallConfig, AConfigMadeInCodeIsCheckedBeforeItRuns) {
  InstallConfig config;
  ASSERT_EQ(parse("[[scene]]\ninput = \"synth:ball\"\nduration = 5\n", config), "");
  EXPECT_EQ(check_install_numbers(config), "");
  config.fps = std::nan("");
  EXPECT_EQ(check_install_numbers(config), "output.fps: nan is outside 1 .. 240");
  InstallOptions options;
  options.config = config;
  options.paced = false;
  options.frames = 3;
  const InstallResult result = run_installation(options, nullptr);
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_EQ(result.error, "output.fps: nan is outside 1 .. 240");
  config.fps = 30.0;
  config.scenes[0].duration = INFINITY;
  EXPECT_EQ(check_install_numbers(config), "scene 1.duration: inf is outside 0.04 .. 604800");
}

// A path component over 255 bytes made std::filesystem::exists throw; now it is one line naming the key.
TEST(InstallConfig, APathThatCannotBeLookedAtIsOneLine) {
  const std::string long_name(300, 'a');
  for (const std::string& key : {std::string("input = \"") + long_name + "/clip.mp4\"",
                                 std::string("input = \"synth:ball\"\nshards = \"") + long_name + ".json\""}) {
    InstallConfig config;
    std::string error;
    EXPECT_NO_THROW(error = parse("[[scene]]\n" + key + "\nduration = 5\n", config, "/tmp")) << key;
    EXPECT_EQ(error.rfind("site.toml:", 0), 0u) << error;
    EXPECT_NE(error.find("File name too long"), std::string::npos) << error;
    EXPECT_NE(error.find("..."), std::string::npos) << "the path cut short: " << error;
    EXPECT_LT(error.size(), 400u) << error;
  }
  // A value quoted in a message is cut short, however long it was.
  InstallConfig config;
  const std::string error =
      parse("[[scene]]\ninput = \"synth:ball\"\nduration = 5\nstyle = \"" + std::string(1 << 20, 's') + "\"\n", config);
  EXPECT_NE(error.find("scene 1.style: unknown style \"sss"), std::string::npos) << error.substr(0, 200);
  EXPECT_LT(error.size(), 300u);
}

// A scene's preset whose file does not read says why, in the one line.
TEST(InstallConfig, ABrokenPresetIsNamedWithItsOwnError) {
  test::TempFolder folder("install-preset");
  std::filesystem::create_directories(folder.path() / "presets");
  std::ofstream(folder.path() / "presets" / "calm.toml") << "style = \"mosaic\"\nfade = nan\n[params]\n";
  InstallConfig config;
  const std::string error = parse(
      "[playlist]\npresets = \"presets\"\n[[scene]]\ninput = \"synth:ball\"\npreset = \"calm\"\nduration = 5\n", config,
      folder.path());
  EXPECT_EQ(error.rfind("site.toml:5:", 0), 0u) << error;
  EXPECT_NE(error.find("calm.toml:2:8: `fade` must be seconds"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

std::tm at(int weekday, int hour, int minute) {  // weekday: 0 Sunday, as std::tm
  std::tm t{};
  t.tm_wday = weekday;
  t.tm_hour = hour;
  t.tm_min = minute;
  return t;
}

TEST(Schedule, WindowsOpenOnTheirDaysAndRunPastMidnight) {
  EXPECT_TRUE(schedule_open({}, at(3, 4, 0)));  // no windows: always
  const std::vector<TimeWindow> day = {{9 * 60 + 30, 18 * 60, 0x1f}};  // weekdays 09:30-18:00
  EXPECT_FALSE(schedule_open(day, at(1, 9, 29)));
  EXPECT_TRUE(schedule_open(day, at(1, 9, 30)));
  EXPECT_TRUE(schedule_open(day, at(5, 17, 59)));
  EXPECT_FALSE(schedule_open(day, at(5, 18, 0)));
  EXPECT_FALSE(schedule_open(day, at(6, 12, 0)));  // Saturday
  const std::vector<TimeWindow> night = {{22 * 60, 2 * 60, 1 << 4}};  // Friday 22:00 to Saturday 02:00
  EXPECT_TRUE(schedule_open(night, at(5, 23, 0)));
  EXPECT_TRUE(schedule_open(night, at(6, 1, 59)));   // Saturday morning: Friday's window still
  EXPECT_FALSE(schedule_open(night, at(6, 2, 0)));
  EXPECT_FALSE(schedule_open(night, at(6, 23, 0)));  // Saturday night: not a Friday
  EXPECT_FALSE(schedule_open(night, at(5, 1, 0)));   // Friday morning: Thursday's would be, but it has none
}

// A local time with its date (the weekday the calendar's).
std::tm on(int year, int month, int day, int hour, int minute) {
  std::tm t{};
  t.tm_year = year - 1900;
  t.tm_mon = month - 1;
  t.tm_mday = day;
  t.tm_hour = hour;
  t.tm_min = minute;
  const std::chrono::year_month_day date{std::chrono::year(year), std::chrono::month(static_cast<unsigned>(month)),
                                         std::chrono::day(static_cast<unsigned>(day))};
  t.tm_wday = static_cast<int>(std::chrono::weekday(std::chrono::sys_days(date)).c_encoding());
  return t;
}

// What the log says of the schedule: when it next opens while closed, when
// it next closes while open, across days, weekends, midnight and the year.
TEST(Schedule, SaysWhenItOpensOrClosesNext) {
  const std::vector<TimeWindow> daily = {{10 * 60, 18 * 60, 0x7f}};
  EXPECT_EQ(on(2026, 12, 25, 20, 0).tm_wday, 5);  // a Friday
  EXPECT_EQ(describe_schedule(daily, on(2026, 12, 25, 20, 0)), "closed until 2026-12-26 10:00");
  EXPECT_EQ(describe_schedule(daily, on(2026, 12, 26, 9, 59)), "closed until 2026-12-26 10:00");
  EXPECT_EQ(describe_schedule(daily, on(2026, 12, 25, 12, 0)), "open until 2026-12-25 18:00");
  EXPECT_EQ(describe_schedule(daily, on(2026, 12, 31, 18, 0)), "closed until 2027-01-01 10:00");
  EXPECT_EQ(minutes_to_schedule_change(daily, on(2026, 12, 25, 17, 59)), 1);
  const std::vector<TimeWindow> weekdays = {{9 * 60 + 30, 18 * 60, 0x1f}};
  EXPECT_EQ(describe_schedule(weekdays, on(2026, 12, 25, 20, 0)), "closed until 2026-12-28 09:30");  // Monday
  const std::vector<TimeWindow> friday_night = {{22 * 60, 2 * 60, 1 << 4}};
  EXPECT_EQ(describe_schedule(friday_night, on(2026, 12, 25, 23, 0)), "open until 2026-12-26 02:00");
  EXPECT_EQ(describe_schedule(friday_night, on(2026, 12, 26, 2, 0)), "closed until 2027-01-01 22:00");
  // Windows that meet are one opening; one that never closes says so.
  const std::vector<TimeWindow> joined = {{10 * 60, 14 * 60, 0x7f}, {14 * 60, 18 * 60, 0x7f}};
  EXPECT_EQ(describe_schedule(joined, on(2026, 12, 25, 11, 0)), "open until 2026-12-25 18:00");
  EXPECT_EQ(describe_schedule({{0, 24 * 60, 0x7f}}, on(2026, 12, 25, 11, 0)), "open, never closing");
  EXPECT_EQ(minutes_to_schedule_change({}, on(2026, 12, 25, 11, 0)), -1);
}

HealthSample look_at(double now, std::uint64_t picture, std::uint64_t input, double luma = 0.5, bool master = true,
                     double input_luma = 0.5) {
  HealthSample s;
  s.now = now;
  s.has_picture = true;
  s.input_arrived = true;
  s.picture_checksum = picture;
  s.picture_luma = luma;
  s.input_checksum = input;
  s.input_luma = input_luma;
  s.master_on = master;
  return s;
}

TEST(OutputHealth, NamesAStuckABlackAnAbsentAndASilentSceneAndNothingElse) {
  OutputHealth health({2.0, 10.0, 10.0, 5.0});
  health.reset(0.0);
  // The same picture while the input changes: stuck after 10 s, not before.
  for (int i = 0; i < 40; ++i) EXPECT_EQ(health.look(look_at(i * 0.25, 7, i)), HealthVerdict::fine) << i;
  EXPECT_EQ(health.look(look_at(10.0, 7, 40)), HealthVerdict::stuck);
  // The same picture of the same input (a still scene): fine however long.
  health.reset(0.0);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(health.look(look_at(i * 0.25, 7, 3)), HealthVerdict::fine) << i;
  // Black while the master is up and the input is not: after 10 s.
  health.reset(0.0);
  for (int i = 0; i < 40; ++i) EXPECT_EQ(health.look(look_at(i * 0.25, i, i, 0.0)), HealthVerdict::fine) << i;
  EXPECT_EQ(health.look(look_at(10.0, 40, 40, 0.0)), HealthVerdict::black);
  // Black by the master fader, or of a black input: fine.
  health.reset(0.0);
  for (int i = 0; i < 60; ++i) EXPECT_EQ(health.look(look_at(i * 0.25, i, i, 0.0, false)), HealthVerdict::fine);
  health.reset(0.0);
  for (int i = 0; i < 60; ++i) EXPECT_EQ(health.look(look_at(i * 0.25, i, i, 0.0, true, 0.0)), HealthVerdict::fine);
  // A black moment that ends starts the count again.
  health.reset(0.0);
  for (int i = 0; i < 30; ++i) health.look(look_at(i * 0.25, i, i, 0.0));
  EXPECT_EQ(health.look(look_at(7.5, 100, 100, 0.5)), HealthVerdict::fine);
  EXPECT_EQ(health.look(look_at(12.0, 101, 101, 0.0)), HealthVerdict::fine);
  // No picture: absent after 2 s.
  health.reset(0.0);
  HealthSample none;
  none.input_arrived = true;
  none.now = 1.75;
  EXPECT_EQ(health.look(none), HealthVerdict::fine);
  none.now = 2.0;
  EXPECT_EQ(health.look(none), HealthVerdict::absent);
  // Pictures, but no input frame for 5 s: silent.
  health.reset(0.0);
  HealthSample held = look_at(1.0, 1, 1);
  EXPECT_EQ(health.look(held), HealthVerdict::fine);
  held.input_arrived = false;
  held.now = 5.5;
  EXPECT_EQ(health.look(held), HealthVerdict::fine);
  held.now = 6.0;
  EXPECT_EQ(health.look(held), HealthVerdict::silent);
}

TEST(Log, AFileGetsTimestampedLinesAndRotatesKeepingSoMany) {
  test::TempFolder folder("install-log");
  const std::string path = (folder.path() / "site.log").string();
  ASSERT_EQ(live::log_to_file(path, 1000, 2), "");
  for (int i = 0; i < 100; ++i) live::log_error("line " + std::to_string(i) + " of the log, some forty bytes");
  live::log_to_file("", 0, 0);
  const std::string newest = read_file(path);
  EXPECT_TRUE(std::regex_search(newest, std::regex(R"(^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3} error: line \d+)")))
      << newest;
  EXPECT_NE(newest.find("line 99 "), std::string::npos);
  EXPECT_LE(std::filesystem::file_size(path), 1000u);
  const std::string older = (folder.path() / "site.1.log").string(), oldest = (folder.path() / "site.2.log").string();
  EXPECT_TRUE(std::filesystem::exists(older));
  EXPECT_TRUE(std::filesystem::exists(oldest));
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "site.3.log"));  // the oldest let go
  EXPECT_LE(std::filesystem::file_size(oldest), 1000u);
  // Newest to oldest: site.log, site.1.log, site.2.log, each line numbered below the file before's.
  auto first_line_number = [&](const std::string& file) {
    const std::string text = read_file(file);
    const std::size_t at = text.find("line ");
    return std::stoi(text.substr(at + 5));
  };
  EXPECT_GT(first_line_number(path), first_line_number(older));
  EXPECT_GT(first_line_number(older), first_line_number(oldest));
}

// A log file that can no longer be written (its folder turned into a file,
// found at a rotation) is said once on stderr, where the lines go on; the file
// is tried again before each line and comes back once it can be written.
TEST(Log, ALostFileIsSaidOnceAndTriedAgain) {
  test::TempFolder folder("install-log-lost");
  const std::filesystem::path logs = folder.path() / "logs";
  const std::string path = (logs / "site.log").string();
  ASSERT_EQ(live::log_to_file(path, 200, 1), "");
  live::log_error("before the loss");
  std::filesystem::remove_all(logs);
  std::ofstream(logs.string()) << "not a folder\n";
  testing::internal::CaptureStderr();
  for (int i = 0; i < 10; ++i) live::log_error("lost line " + std::to_string(i) + " of the log, some forty bytes");
  const std::string said = testing::internal::GetCapturedStderr();
  std::filesystem::remove(logs);
  std::filesystem::create_directory(logs);
  live::log_error("after the loss");
  live::log_to_file("", 0, 0);
  const std::string lost = "cubism: error: log file " + path + " cannot be written";
  const std::size_t first = said.find(lost);
  ASSERT_NE(first, std::string::npos) << said;
  EXPECT_EQ(said.find(lost, first + 1), std::string::npos) << "said more than once: " << said;
  EXPECT_NE(said.find("cubism: error: lost line 9 of the log"), std::string::npos) << said;
  const std::string back = read_file(path);
  EXPECT_NE(back.find(" error: after the loss"), std::string::npos) << back;
  EXPECT_EQ(back.find("lost line"), std::string::npos) << back;
}

// A playlist of flat scenes, told apart by their light: black (the master
// down), white (brightness up) and mid grey (no contrast).
InstallOptions flat_playlist() {
  InstallOptions options;
  options.window = false;
  options.paced = false;
  InstallConfig& c = options.config;
  c.width = 160;
  c.height = 120;
  c.fps = 25.0;
  c.crossfade = 0.16;  // 4 frames
  c.lookahead = 2;
  c.past = 4;
  const char* sets[3] = {"mix.master=0", "post.brightness=1", "post.contrast=0"};
  for (int i = 0; i < 3; ++i) {
    SceneConfig scene;
    scene.input = "synth:ball?size=160x120";
    scene.style = "mosaic";
    scene.sets = {sets[i]};
    scene.duration = 0.4;  // 10 frames
    scene.name = "flat " + std::to_string(i + 1);
    c.scenes.push_back(scene);
  }
  return options;
}

TEST(Installation, AThreeScenePlaylistSwitchesAtItsFramesAndCrossfades) {
  InstallOptions options = flat_playlist();
  options.frames = 75;
  const double level[3] = {0.0, 255.0, 127.5};
  int checked = 0;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    // Turns of 10 frames; each next scene fades in over the 4 frames after its
    // turn begins, at 1/5 .. 4/5, and looping brings the first one back.
    const std::int64_t k = frame.k;
    const int turn = static_cast<int>(k < 10 ? 0 : (k - 10) / 10 + 1);
    const std::int64_t into_turn = k < 10 ? k : (k - 10) % 10;
    const int shown = turn % 3, outgoing = (turn + 2) % 3;
    const bool fading = turn > 0 && into_turn < 4;
    if (fading) {
      EXPECT_EQ(frame.scene, outgoing) << k;
      EXPECT_EQ(frame.incoming, shown) << k;
      EXPECT_NEAR(frame.fade, (into_turn + 1) / 5.0, 1e-6) << k;
    } else {
      EXPECT_EQ(frame.scene, shown) << k;
      EXPECT_EQ(frame.incoming, -1) << k;
    }
    const double expected = fading ? level[outgoing] + (level[shown] - level[outgoing]) * (into_turn + 1) / 5.0
                                   : level[shown];
    EXPECT_NEAR(mean_luma(frame.picture->read_back()), expected, 3.0) << "frame " << k;
    ++checked;
  });
  EXPECT_EQ(result.exit_code, 0) << result.error;
  EXPECT_EQ(checked, 75);
  EXPECT_EQ(result.scene_starts, 8);  // turns begin at 0, 10, ..., 70
  EXPECT_EQ(result.restarts, 0);
}

TEST(Installation, TheShowIsRecordedAsItIsPresented) {
  test::TempFolder folder("install-record");
  InstallOptions options = flat_playlist();
  options.config.record = (folder.path() / "show.mkv").string();
  options.frames = 40;
  const InstallResult result = run_installation(options);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_GT(result.recorded, 0);
  EXPECT_EQ(result.recorded + result.record_dropped, 40);  // offered every frame, never waited for
  std::string error;
  auto replay = capture::make_source(options.config.record, {}, error);
  ASSERT_TRUE(replay) << error;
  ASSERT_EQ(replay->open(), "");
  std::int64_t frames = 0;
  while (replay->next(std::chrono::seconds(1)).status == capture::NextStatus::frame) ++frames;
  EXPECT_EQ(frames, result.recorded);
  // A recording that cannot be made is refused at start.
  options.config.record = "/nonexistent/folder/show.mkv";
  EXPECT_EQ(run_installation(options).exit_code, 2);
  // So is a v4l2loopback device that is not there, naming it.
  options.config.record.clear();
  options.config.v4l2_out = "/dev/video-cubism-none";
  const InstallResult missing = run_installation(options);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.error.find("/dev/video-cubism-none"), std::string::npos) << missing.error;
}

TEST(Installation, OnceThroughStopsAfterTheLastTurn) {
  InstallOptions options = flat_playlist();
  options.config.loop = false;
  const InstallResult result = run_installation(options);
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_EQ(result.frames_out, 30);  // three turns of 10 (each fade in is the start of its turn)
}

// The log lines of `text` that say `what`, each timestamped.
int logged(const std::string& text, const std::string& what) {
  int count = 0;
  std::istringstream lines(text);
  const std::regex stamped(R"(^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3} .*)");
  for (std::string line; std::getline(lines, line);)
    if (line.find(what) != std::string::npos && std::regex_match(line, stamped)) ++count;
  return count;
}

TEST(Installation, ASourceThatFailsMidSceneIsRestartedAndLoggedAndThePictureHolds) {
  test::TempFolder folder("install-fail");
  InstallOptions options = flat_playlist();
  options.config.scenes.resize(1);
  options.config.scenes[0].input = "synth:ball?size=160x120&fail_after=15";
  options.config.scenes[0].sets = {};
  options.config.scenes[0].duration = 100.0;
  options.config.log_file = (folder.path() / "site.log").string();
  options.frames = 150;  // 6 s
  int dark = 0;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    if (mean_luma(frame.picture->read_back()) < 10.0) ++dark;  // the ball scene is never this dark
  });
  EXPECT_EQ(result.exit_code, 0) << result.error;
  // Each run fails half a second in: restarted at once the first time,
  // then after 2 s, then (past the end) 4 s.
  EXPECT_EQ(result.restarts, 3);
  EXPECT_EQ(dark, 0);  // the last picture held while the scene was down
  const std::string log = read_file(options.config.log_file);
  EXPECT_EQ(logged(log, "error: scene 1 (flat 1): synthetic input \"synth:ball?size=160x120&fail_after=15\" failed "
                        "after 15 frames (fail_after): restarting"),
            3)
      << log;
  EXPECT_EQ(logged(log, "(fail_after): restarting in 2.0 s"), 1) << log;
  EXPECT_EQ(logged(log, "(fail_after): restarting in 4.0 s"), 1) << log;
  EXPECT_EQ(logged(log, "warning: restarted scene 1 (flat 1): synth:ball"), 2) << log;
}

TEST(Installation, ABlackAndAStuckPictureAreCaughtAndTheSceneRestarted) {
  test::TempFolder folder("install-watch");
  for (const char* set : {"post.brightness=-1", "post.contrast=0"}) {
    InstallOptions options = flat_playlist();
    options.config.scenes.resize(1);
    options.config.scenes[0].sets = {set};
    options.config.scenes[0].duration = 100.0;
    options.config.black_seconds = 1.0;
    options.config.stuck_seconds = 1.0;
    options.config.log_file = (folder.path() / "site.log").string();
    options.frames = 100;  // 4 s
    const InstallResult result = run_installation(options);
    EXPECT_GE(result.restarts, 2) << set;
    EXPECT_LE(result.restarts, 4) << set;
    const std::string log = read_file(options.config.log_file);
    const char* verdict = set[5] == 'b' ? "a black picture for 1.0 s" : "the same picture for 1.0 s";
    EXPECT_EQ(logged(log, verdict), result.restarts) << log;
    std::filesystem::remove(options.config.log_file);
  }
  // Black on purpose (the master down) is left alone.
  InstallOptions options = flat_playlist();
  options.config.scenes.resize(1);
  options.config.scenes[0].duration = 100.0;
  options.config.black_seconds = 1.0;
  options.frames = 100;
  EXPECT_EQ(run_installation(options).restarts, 0);
}

TEST(Installation, TheScheduleFadesTheShowOutAndBackFromTheFirstScene) {
  InstallOptions options = flat_playlist();
  options.config.scenes.erase(options.config.scenes.begin());  // white, grey
  options.config.schedule = {{10 * 60, 11 * 60, 0x7f}};
  std::int64_t k = 0;
  // Open for frames 0..14, closed 15..29, open again from 30.
  options.local_time = [&] { return at(2, k >= 15 && k < 30 ? 12 : 10, 30); };
  options.frames = 45;
  std::vector<InstallFrame> frames;
  std::vector<double> lumas;
  run_installation(options, [&](InstallFrame& frame) {
    frames.push_back(frame);
    lumas.push_back(mean_luma(frame.picture->read_back()));
    k = frame.k + 1;  // the clock the next frame reads
  });
  ASSERT_EQ(frames.size(), 45u);
  EXPECT_EQ(frames[14].master, 1.0f);
  EXPECT_NEAR(frames[15].master, 0.75f, 1e-6);  // 4 frames down
  EXPECT_NEAR(lumas[15], 0.75 * 127.5, 3.0);    // scene 2's turn began at 10: grey
  EXPECT_EQ(frames[18].master, 0.0f);
  EXPECT_EQ(frames[20].scene, -1);  // closed: no scene runs
  EXPECT_NEAR(lumas[20], 0.0, 0.5);
  EXPECT_NEAR(frames[30].master, 0.25f, 1e-6);  // and up again
  EXPECT_EQ(frames[30].scene, 0);               // from the first scene
  EXPECT_NEAR(lumas[30], 0.25 * 255.0, 3.0);
  EXPECT_EQ(frames[33].master, 1.0f);
  EXPECT_NEAR(lumas[35], 255.0, 3.0);
}

// An installation started outside its hours says until when it is closed;
// each opening and closing says when the next change comes, in local time.
TEST(Installation, TheScheduleSaysWhenItClosesAndWhenItOpensNext) {
  test::TempFolder folder("install-schedule");
  InstallOptions options = flat_playlist();
  options.config.scenes.resize(1);
  options.config.scenes[0].duration = 100.0;
  options.config.schedule = {{10 * 60, 18 * 60, 0x7f}};
  options.config.log_file = (folder.path() / "site.log").string();
  std::int64_t k = 0;
  // Closed for frames 0..4, open 5..19 (Saturday 10:00), closed from 20 (18:00).
  options.local_time = [&] { return k < 5 ? on(2026, 12, 26, 9, 58) : k < 20 ? on(2026, 12, 26, 10, 0) : on(2026, 12, 26, 18, 0); };
  options.frames = 30;
  std::vector<int> scenes;
  run_installation(options, [&](InstallFrame& frame) {
    scenes.push_back(frame.scene);
    k = frame.k + 1;
  });
  ASSERT_EQ(scenes.size(), 30u);
  EXPECT_EQ(scenes[2], -1);  // closed at the start: nothing plays
  EXPECT_EQ(scenes[10], 0);
  const std::string log = read_file(options.config.log_file);
  EXPECT_EQ(logged(log, "warning: installation: 1 scenes, 160x120 at 25 fps, looped, on a schedule (closed until 2026-12-26 10:00), "), 1) << log;
  EXPECT_EQ(logged(log, "warning: schedule: open until 2026-12-26 18:00: the show begins"), 1) << log;
  EXPECT_EQ(logged(log, "warning: schedule: closed until 2026-12-27 10:00: the show fades out"), 1) << log;
  EXPECT_EQ(logged(log, "schedule: "), 2) << log;  // nothing said between the changes
}

// A scene whose input has another aspect than the output is fitted to it:
// letterboxed (the default) between black bars, cropped to fill it, or stretched.
TEST(Installation, AScenesPictureIsFittedToTheOutput) {
  for (const char* fit : {"letterbox", "crop", "stretch"}) {
    InstallOptions options = flat_playlist();
    options.config.scenes.erase(options.config.scenes.begin());  // white (and grey, not reached)
    options.config.width = 320;                                  // 8:3, the input 4:3 (160x120)
    options.config.fit = fit;
    options.frames = 3;
    capture::PixelBuffer last;
    run_installation(options, [&](InstallFrame& frame) { last = frame.picture->read_back(); });
    ASSERT_EQ(last.width, 320) << fit;
    ASSERT_EQ(last.height, 120) << fit;
    const bool bars = std::string_view(fit) == "letterbox";
    for (int x = 0; x < 320; ++x) {
      const bool in_bar = bars && (x < 80 || x >= 240);
      for (int y : {0, 60, 119}) {
        ASSERT_EQ(last.pixel(x, y)[1], in_bar ? 0 : 255) << fit << " at " << x << ", " << y;
      }
    }
  }
  InstallOptions options = flat_playlist();
  options.config.fit = "zoom";
  EXPECT_EQ(run_installation(options).error, "output.fit: \"zoom\" is not letterbox, crop or stretch");
}

TEST(Installation, PacedTheScenesRunOnTheirOwnThreadsAndStillTurnAtTheirFrames) {
  InstallOptions options = flat_playlist();
  options.paced = true;
  options.config.scenes.erase(options.config.scenes.begin());  // white, grey
  options.config.scenes[0].duration = 0.8;                     // 20 frames
  options.frames = 30;  // the grey turn ends at 30
  std::vector<InstallFrame> frames;
  std::vector<double> lumas;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    frames.push_back(frame);
    lumas.push_back(mean_luma(frame.picture->read_back()));
  });
  ASSERT_EQ(frames.size(), 30u);
  for (std::size_t k = 0; k < 30; ++k) {
    EXPECT_EQ(frames[k].scene, k < 24 ? 0 : 1) << k;
    EXPECT_EQ(frames[k].incoming, k >= 20 && k < 24 ? 1 : -1) << k;
  }
  // The first scene opened a second early: white once its look-ahead filled, grey after the fade.
  EXPECT_NEAR(lumas[19], 255.0, 3.0);
  EXPECT_NEAR(lumas[29], 127.5, 3.0);
  EXPECT_EQ(result.restarts, 0);
}

// Two scenes on the one camera (a synthetic scene that, like a camera, is
// busy to a second open): they share it, so the next opens beside the one
// showing, they crossfade, and no turn reopens it.
TEST(Installation, PacedScenesOnOneCameraShareItAndCrossfade) {
  test::TempFolder folder("install-camera");
  InstallOptions options = flat_playlist();
  options.paced = true;
  options.config.scenes.erase(options.config.scenes.begin());  // white, grey
  for (SceneConfig& scene : options.config.scenes) {
    scene.input = "synth:ball?size=160x120&exclusive=1";
    scene.duration = 0.8;  // 20 frames
  }
  options.config.log_file = (folder.path() / "site.log").string();
  options.frames = 50;
  std::vector<double> lumas;
  std::vector<float> fades;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    lumas.push_back(mean_luma(frame.picture->read_back()));
    fades.push_back(frame.fade);
  });
  EXPECT_EQ(result.restarts, 0);
  EXPECT_EQ(result.scene_starts, 3);  // turns at 0, 20, 40
  const std::string log = read_file(options.config.log_file);
  EXPECT_EQ(log.find("busy"), std::string::npos) << log;
  ASSERT_EQ(lumas.size(), 50u);
  EXPECT_NEAR(lumas[19], 255.0, 3.0);  // white
  EXPECT_NEAR(fades[21], 0.4f, 1e-6);  // the grey one drew in its fade: it had the camera too
  EXPECT_NEAR(lumas[21], 255.0 + (127.5 - 255.0) * 0.4, 4.0);
  EXPECT_NEAR(lumas[39], 127.5, 3.0);  // grey
  // Each scene on its own opens the camera, and the second is refused, as a camera would refuse it.
  std::string error;
  auto first = capture::make_source("synth:ball?size=160x120&exclusive=1", {}, error);
  auto second = capture::make_source("synth:ball?size=160x120&exclusive=1", {}, error);
  ASSERT_EQ(first->open(), "");
  EXPECT_NE(second->open().find("busy"), std::string::npos);
  first->close();
  EXPECT_EQ(second->open(), "");
}

TEST(Installation, PacedASceneWithoutPicturesOrInputIsRestarted) {
  test::TempFolder folder("install-absent");
  for (const char* input : {"synth:ball?size=160x120&stall_after=0", "synth:ball?size=160x120&stall_after=5"}) {
    InstallOptions options = flat_playlist();
    options.paced = true;
    options.config.scenes.resize(1);
    options.config.scenes[0].input = input;
    options.config.scenes[0].sets = {};
    options.config.scenes[0].duration = 100.0;
    options.config.absent_seconds = 0.5;
    options.config.silent_seconds = 0.5;
    options.config.log_file = (folder.path() / "site.log").string();
    options.frames = 60;  // 2.4 s
    const InstallResult result = run_installation(options);
    EXPECT_GE(result.restarts, 2) << input;
    const std::string log = read_file(options.config.log_file);
    const bool never = std::string(input).ends_with("=0");
    EXPECT_EQ(logged(log, never ? "no picture for 0.5 s: restarting" : "no input frame for 0.5 s: restarting"),
              result.restarts)
        << log;
    std::filesystem::remove(options.config.log_file);
  }
}

}  // namespace
}  // namespace cubism::app

namespace cubism::app {
namespace {

// [output] mapping and stream are read, the mapping's path from the file's folder; a broken mapping is the
// config's error, naming the mapping file's own line.
TEST(InstallConfig, ReadsTheMappingAndTheStream) {
  test::TempFolder folder("install-mapping-config");
  std::ofstream(folder.path() / "wall.toml") << "[corner_pin]\ncorners = [[0.1, 0], [1, 0], [1, 1], [0, 1]]\n";
  InstallConfig config;
  ASSERT_EQ(parse("[output]\nmapping = \"wall.toml\"\nstream = \"udp://127.0.0.1:9000\"\n" + std::string(kScene), config,
                  folder.path()),
            "");
  EXPECT_EQ(config.mapping, (folder.path() / "wall.toml").string());
  EXPECT_EQ(config.stream, "udp://127.0.0.1:9000");
  std::ofstream(folder.path() / "wall.toml") << "[corner_pin]\ncorners = [[0, 0], [1, 0]]\n";
  const std::string error = parse("[output]\nmapping = \"wall.toml\"\n" + std::string(kScene), config, folder.path());
  EXPECT_EQ(error, "site.toml:2:11: output.mapping: " + (folder.path() / "wall.toml").string() +
                       ":2:11: corner_pin.corners: 2 points, expected 4")
      << error;
}

// Whether output pixel (x, y)'s centre is inside the convex quad `q` (0..1
// of a width x height output) by more than `margin` pixels (1), outside by
// more (0), or near its edge (-1).
int inside_quad(const std::array<render::MapPoint, 4>& q, int x, int y, int width, int height, double margin) {
  double nearest = 1e9;
  bool inside = true;
  for (std::size_t i = 0; i < 4; ++i) {
    const render::MapPoint a{q[i].x * width, q[i].y * height}, b{q[(i + 1) % 4].x * width, q[(i + 1) % 4].y * height};
    const double ex = b.x - a.x, ey = b.y - a.y, length = std::hypot(ex, ey);
    const double side = (ex * (y + 0.5 - a.y) - ey * (x + 0.5 - a.x)) / length;  // > 0: inside (clockwise, y down)
    inside = inside && side > 0.0;
    nearest = std::min(nearest, std::abs(side));
  }
  if (nearest < margin) return -1;
  return inside ? 1 : 0;
}

const std::array<render::MapPoint, 4> kPin{{{0.15, 0.1}, {0.9, 0.05}, {0.8, 0.95}, {0.05, 0.85}}};

std::string pin_file(const test::TempFolder& folder) {
  const std::filesystem::path file = folder.path() / "pin.toml";
  std::ofstream(file) << "[corner_pin]\ncorners = [[0.15, 0.1], [0.9, 0.05], [0.8, 0.95], [0.05, 0.85]]\n";
  return file.string();
}

// A white scene through a corner pin: every pixel well inside the pin's quad
// is white, every one well outside black (what the outputs got: the report's picture).
TEST(Installation, ACornerPinMapsThePictureTheOutputsGet) {
  test::TempFolder folder("install-mapping");
  InstallOptions options = flat_playlist();
  options.config.scenes.erase(options.config.scenes.begin());  // white first
  options.config.mapping = pin_file(folder);
  options.frames = 3;
  capture::PixelBuffer last;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) { last = frame.picture->read_back(); });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(last.width, 160);
  int inside = 0, outside = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const int where = inside_quad(kPin, x, y, 160, 120, 1.5);
      if (where < 0) continue;
      ASSERT_EQ(last.pixel(x, y)[1], where ? 255 : 0) << x << ", " << y;
      ++(where ? inside : outside);
    }
  EXPECT_GT(inside, 8000);
  EXPECT_GT(outside, 1500);
}

// The mapping file changed while the installation plays: its watcher reads
// it and the outputs get the new mapping (here the identity: the corner
// the pin left black lights up). Each frame waits a little until then.
TEST(Installation, AChangedMappingFileIsReadAgain) {
  test::TempFolder folder("install-mapping-reload");
  InstallOptions options = flat_playlist();
  options.config.scenes.erase(options.config.scenes.begin());
  options.config.scenes.resize(1);  // white, on and on
  options.config.scenes[0].duration = 1000.0;
  options.config.mapping = pin_file(folder);
  options.frames = 3000;  // at most
  bool dark_first = false, lit_later = false;
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    frame.picture->invalidate();  // (read this frame, not a copy from before)
    const bool lit = frame.picture->read_back().pixel(2, 2)[1] > 128;
    if (frame.k == 2) {
      dark_first = !lit;
      std::ofstream(options.config.mapping) << "[corner_pin]\ncorners = [[0, 0], [1, 0], [1, 1], [0, 1]]\n";
      std::filesystem::last_write_time(options.config.mapping,
                                       std::filesystem::last_write_time(options.config.mapping) + std::chrono::seconds(5));
    } else if (frame.k > 2 && lit) {
      lit_later = true;
      frame.quit = true;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  EXPECT_TRUE(dark_first);
  EXPECT_TRUE(lit_later) << "the changed mapping never reached the outputs";
}

// [output] stream = udp://127.0.0.1:PORT: a receiver on the port gets the
// installation's pictures, mapped (white inside the pin, black outside).
// The installation runs unpaced until the receiver has its frames (each of
// its frames waits a little while none arrived: nothing is timed).
TEST(Installation, TheMappedPictureIsStreamed) {
  test::TempFolder folder("install-stream");
  const std::string url = "udp://127.0.0.1:" + std::to_string(20000 + static_cast<int>(getpid() % 20000) + 11);
  InstallOptions options = flat_playlist();
  options.config.scenes.erase(options.config.scenes.begin());
  options.config.scenes.resize(1);  // white, on and on
  options.config.scenes[0].duration = 1000.0;
  options.config.mapping = pin_file(folder);
  options.config.stream = url;
  options.frames = 5000;  // at most
  std::atomic<int> received{0};
  std::atomic<bool> done{false};
  capture::PixelBuffer picture;
  std::string receive_error;
  std::thread receiver([&] {
    capture::SourceOptions source_options;
    std::unique_ptr<capture::NetworkSource> source;
    for (int tries = 0; tries < 3 && !done; ++tries) {  // each waits up to kFirstPictureMs: a loaded machine starts slowly
      source = std::make_unique<capture::NetworkSource>(url, source_options);
      if ((receive_error = source->open()).empty()) break;
    }
    if (!receive_error.empty()) {
      done = true;
      return;
    }
    while (!done && received < 10) {
      capture::NextResult next = source->next(std::chrono::milliseconds(100));
      if (next.status != capture::NextStatus::frame) continue;
      if (received + 1 == 10) picture = *next.frame.pixels;
      ++received;
    }
    done = true;
  });
  const InstallResult result = run_installation(options, [&](InstallFrame& frame) {
    if (done) frame.quit = true;
    else std::this_thread::sleep_for(std::chrono::milliseconds(10));
  });
  done = true;
  receiver.join();
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(receive_error, "");
  ASSERT_EQ(received.load(), 10) << "the stream never arrived";
  ASSERT_EQ(picture.width, 160);
  ASSERT_EQ(picture.height, 120);
  int checked = 0;
  for (int y = 0; y < 120; y += 3)
    for (int x = 0; x < 160; x += 3) {
      const int where = inside_quad(kPin, x, y, 160, 120, 4.0);  // H.264's 4:2:0 blurs the edge by a pixel or two
      if (where < 0) continue;
      EXPECT_NEAR(picture.pixel(x, y)[1], where ? 255 : 0, 40) << x << ", " << y;
      ++checked;
    }
  EXPECT_GT(checked, 1000);
}

}  // namespace
}  // namespace cubism::app
