// An installation's configuration (`cubism install --config FILE`, TOML):
// the output, a playlist of scenes, the hours it plays, the log and the
// watch on the picture. docs/formats.md shows a whole file; in short:
//
//   [output]
//   fullscreen = true            # false: a window of `size`
//   monitor = "HDMI"             # an index or part of a name (`cubism devices`)
//   size = "1280x720"            # the picture's size
//   fit = "letterbox"            # a scene of another aspect: letterbox (black bars), crop or stretch
//   fps = 30                     # the output rate: scene times count its frames
//   heartbeat = "/run/cubism/heartbeat"
//   v4l2_out = "/dev/video10"    # optional: also to a v4l2loopback device
//   record = "show.mkv"          # optional: also recorded (H.264, MKV or MP4)
//   stream = "srt://0.0.0.0:9000?mode=listener"  # optional: also sent (as live --stream-out)
//   mapping = "wall.toml"        # optional: the output mapping (as live --mapping), read again on change
//
//   [playlist]
//   loop = true                  # false: once through, then stop
//   crossfade = 2.0              # seconds, scene into scene
//   presets = "presets"          # the presets folder (beside this file)
//
//   [[schedule]]                 # none: always on
//   from = "09:30"               # local time; `to` before `from` runs past midnight
//   to = "18:00"
//   days = ["mon", "tue", "wed", "thu", "fri"]   # default: every day
//
//   [log]
//   file = "cubism.log"          # timestamped lines, rotated
//   max_kb = 1024
//   keep = 5                     # cubism.1.log .. cubism.5.log
//
//   [watch]
//   absent_seconds = 2           # no picture from the scene this long: restart it
//   stuck_seconds = 10           # the same picture while the input changes
//   black_seconds = 10           # black while mix.master > 0 and the input is not
//   silent_seconds = 10          # no input frame this long
//
//   [controls]
//   peers = ["192.168.1.21:9000"]  # other instances' OSC ports: every control change is forwarded there
//
//   [[scene]]
//   name = "street"              # for the log (default: scene N)
//   input = "v4l2:/dev/video0"   # any input URI
//   style = "mosaic"
//   style_b = "voronoi"          # optional: layer b
//   preset = "calm"              # optional: a preset of the style
//   shards = "set.json"          # optional: a shard set
//   set = ["mosaic.zoom=1.2"]    # optional: NAME=VALUE, after the preset
//   camera_size = "1280x720"     # a camera's mode: the nearest it has
//   camera_fps = 30
//   duration = 60                # seconds
//
// Relative paths are taken from the file's folder. Anything malformed is
// one message "FILE:LINE:COLUMN: what", naming the key.
#pragma once

#include <cstdint>
#include <ctime>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace cubism::app {

struct SceneConfig {
  std::string name;
  std::string input;
  std::string style = "mosaic";
  std::string style_b;
  std::string preset;
  std::string shards;
  std::vector<std::string> sets;
  double duration = 0.0;  // seconds
  std::string camera_size = "1280x720";  // what a camera input is asked for (the first scene to open it decides)
  double camera_fps = 30.0;
};

// A time-of-day window, minutes after local midnight; `to` <= `from` runs past midnight.
struct TimeWindow {
  int from_minute = 0;
  int to_minute = 0;
  std::uint8_t days = 0x7f;  // bit 0 Monday .. bit 6 Sunday: the days a window opens on
};

struct InstallConfig {
  // [output]
  bool fullscreen = true;
  std::string monitor;
  int width = 1280, height = 720;
  std::string fit = "letterbox";  // a scene's input of another aspect: letterbox, crop or stretch (render::fit_named)
  double fps = 30.0;
  std::string heartbeat;
  std::string v4l2_out;  // a v4l2loopback node the picture is written to as well
  std::string record;    // a file the picture is recorded to as well (H.264 in MKV or MP4)
  std::string stream;    // a stream URL the picture is sent to as well (render::check_stream_url)
  std::string mapping;   // an output mapping file (render/mapping.hpp): the picture through it before the outputs
  // [playlist]
  bool loop = true;
  double crossfade = 2.0;
  std::string presets_folder;  // empty: the XDG default
  int lookahead = 10, past = 30;
  std::uint64_t seed = 1;
  // [[schedule]]
  std::vector<TimeWindow> schedule;
  // [log]
  std::string log_file;  // empty: stderr only
  std::uint64_t log_max_bytes = 1024 * 1024;
  int log_keep = 5;
  // [watch]
  double absent_seconds = 2.0, stuck_seconds = 10.0, black_seconds = 10.0, silent_seconds = 10.0;
  // [controls]
  std::vector<std::string> peers;  // "HOST:PORT" each (checked): live --osc-forward's peers (Controls::add_osc_forward)
  std::vector<SceneConfig> scenes;
};

// Parses and checks `text` (named `name` in messages; relative paths from
// `folder`): every key known and of its type, every style, parameter and
// preset there, every file input present. "" or "NAME:LINE:COLUMN: what".
std::string parse_install_config(std::string_view text, std::string_view name, const std::filesystem::path& folder,
                                 InstallConfig& out);
std::string load_install_config(const std::filesystem::path& path, InstallConfig& out);
// The numbers of a config made in code, checked as parse_install_config
// checks them from a file (finite, within their ranges): "" or one line
// "output.fps: nan is outside 1 .. 240".
std::string check_install_numbers(const InstallConfig& config);

// Whether the schedule lets the show play at local time `now` (no windows: always).
bool schedule_open(const std::vector<TimeWindow>& schedule, const std::tm& now);

// The minutes from `now` (its minute, not its seconds) to the first minute
// the schedule is not as it is at `now` (the next opening while closed, the
// next closing while open), looked for up to eight days ahead; -1 when it
// never changes (no windows, or windows that join up into every minute).
int minutes_to_schedule_change(const std::vector<TimeWindow>& schedule, const std::tm& now);
// The local wall-clock time `minutes` after `now`'s minute, "YYYY-MM-DD HH:MM":
// the calendar's arithmetic on `now`'s date and clock (the schedule's windows
// are wall-clock times, so a change of daylight saving moves nothing).
std::string local_time_after(const std::tm& now, int minutes);
// What the log says of the schedule at `now`: "open until 2026-12-25 18:00",
// "closed until 2026-12-26 10:00", or "open, never closing" / "closed, never opening".
std::string describe_schedule(const std::vector<TimeWindow>& schedule, const std::tm& now);

}  // namespace cubism::app
