// An installation (`cubism install --config FILE`): a playlist of scenes,
// each its own input, style and preset, played for weeks with nobody near.
// One GL context and one set of shaders for the whole run; each scene is an
// engine and a cube of its own, started just before its turn and crossfaded
// into the one before it. The schedule fades the show to black outside its
// hours (the scenes closed, the camera free) and back. The watch
// (output_health.hpp) restarts a scene whose picture goes missing, stuck
// or black, or whose input fails; the picture holds meanwhile. Every start,
// restart and error goes to the log with a timestamp.
//
// Time: a scene's duration and the crossfade count output frames at
// output.fps, so the playlist is exactly where its frame count says, and a
// test's "frame k" is the show's. Paced, the frames come at that rate (and
// missed deadlines are counted); unpaced, as fast as they can be made, each
// scene stepped frame for frame with its input (render's clock), for tests
// and rehearsals. The watch's seconds are the wall clock's paced, the
// frames' unpaced.
#pragma once

#include <cstdint>
#include <ctime>
#include <functional>
#include <string>

#include "app/install_config.hpp"

namespace cubism::render {
class RenderTarget;
}

namespace cubism::app {

struct InstallOptions {
  InstallConfig config;
  bool window = true;          // false: headless (tests)
  bool paced = true;           // false: unpaced, stepped (see above)
  std::int64_t frames = -1;    // stop after this many output frames; -1: never (or a playlist without loop ends)
  std::string shader_dir;
  std::function<std::tm()> local_time;  // the schedule's clock; default: the system's local time
};

// What the loop reports after presenting each frame.
struct InstallFrame {
  std::int64_t k = 0;
  int scene = -1;      // the scene shown (the outgoing one while a crossfade runs); -1: none (the schedule's closed)
  int incoming = -1;   // the scene fading in, or -1
  float fade = 0.0f;   // the incoming scene's share
  float master = 1.0f; // the schedule's fade: 0 closed, 1 open
  render::RenderTarget* picture = nullptr;
  bool quit = false;   // set by the callee to stop after this frame
};

struct InstallResult {
  int exit_code = 0;   // 0 ok, 2 bad input (the window's monitor, the log file), 1 failure
  std::string error;
  std::int64_t frames_out = 0;
  std::int64_t scene_starts = 0;   // scenes begun on their turn
  std::int64_t restarts = 0;       // scenes restarted by the watch or after their input failed
  std::int64_t missed_deadlines = 0;
  std::int64_t recorded = 0, record_dropped = 0;      // output.record
  std::int64_t v4l2_written = 0, v4l2_dropped = 0;    // output.v4l2_out
};

InstallResult run_installation(const InstallOptions& options, const std::function<void(InstallFrame&)>& on_frame = {});

}  // namespace cubism::app
