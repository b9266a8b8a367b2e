// The progress line of a long `render`: frames, fps, time left. Drawn on
// stderr only when it is a terminal and the run was not asked to be quiet.
#pragma once

#include <cstdint>
#include <string>

namespace cubism::app {

class ProgressBar {
 public:
  // total < 0: unknown, shows frames and fps only.
  ProgressBar(bool wanted, std::int64_t total);
  // Ends the line if finish() was not called (a run cut short by an exception).
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // `done` frames written `elapsed_seconds` after the run's start: redrawn
  // at most ten times a second (and at the last frame).
  void update(std::int64_t done, double elapsed_seconds);
  // Ends the line with a newline, once, if one was drawn; what follows
  // (the next message, the shell's prompt) starts on a line of its own. A
  // SIGINT or SIGTERM while the bar is up (one bar at a time) ends the line
  // too, then takes its default action.
  void finish();

  // The line update() draws for `done` at `elapsed_seconds` (no carriage
  // return), and what it learns from it. The rate, and with it the time
  // left, is measured from the first frame on (the first frame's time is
  // the start-up's: shaders, the first decode), and only once a second and
  // a frame have passed since it: until then the fps and time left read "--"
  // (the last frame's line: the rate since the first, however short the run).
  std::string line(std::int64_t done, double elapsed_seconds);

 private:
  bool active_;
  std::int64_t total_;
  double last_drawn_ = -1.0;
  bool ended_ = false;
  // The first frame seen: the rate is measured from it.
  std::int64_t first_done_ = -1;
  double first_elapsed_ = 0.0;
};

// "m:ss", or "h:mm:ss" from an hour on; negative or not finite: "--:--".
std::string format_duration(double seconds);

}  // namespace cubism::app
