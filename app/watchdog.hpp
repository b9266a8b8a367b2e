// Telling a supervisor the show is alive: a heartbeat file rewritten every
// second with the frames presented so far (`live --heartbeat FILE`), and,
// under systemd (NOTIFY_SOCKET set, a unit with Type=notify and
// WatchdogSec), READY=1 at the first frame and WATCHDOG=1 every second
// while frames are presented, as datagrams to that socket (sd_notify's
// protocol, without libsystemd). A frozen frame loop stops the pings, and
// systemd restarts the service.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace cubism::app {

class Watchdog {
 public:
  explicit Watchdog(std::string heartbeat_file);
  // Frame loop, after each presented frame: cheap unless a second has passed.
  void presented(std::int64_t frames);
  // "" or why the last heartbeat could not be written (said once).
  std::string take_error();

 private:
  void notify(const char* message);

  std::string heartbeat_file_, partial_file_;
  std::string socket_;  // $NOTIFY_SOCKET, if any
  bool ready_sent_ = false;
  std::chrono::steady_clock::time_point next_{};
  std::string error_;
  bool error_said_ = false;
};

}  // namespace cubism::app
