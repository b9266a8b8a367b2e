// Watchdog: see watchdog.hpp.
#include "app/watchdog.hpp"

#include "live/output_file.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace cubism::app {

Watchdog::Watchdog(std::string heartbeat_file) : heartbeat_file_(std::move(heartbeat_file)) {
  // A symlink's target is what is renamed over, never the link (checked writable before the show: check_options).
  if (live::OutputFile target; !heartbeat_file_.empty() && live::resolve_output_file(heartbeat_file_, false, target).empty())
    heartbeat_file_ = target.path.string();
  if (!heartbeat_file_.empty()) partial_file_ = heartbeat_file_ + ".partial";
  if (const char* socket = std::getenv("NOTIFY_SOCKET"); socket && *socket) socket_ = socket;
}

void Watchdog::notify(const char* message) {
  if (socket_.empty()) return;
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  if (socket_.size() >= sizeof address.sun_path) return;
  std::memcpy(address.sun_path, socket_.c_str(), socket_.size());
  if (address.sun_path[0] == '@') address.sun_path[0] = '\0';  // an abstract socket
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  const auto length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + socket_.size());
  ::sendto(fd, message, std::strlen(message), MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(&address), length);
  ::close(fd);
}

void Watchdog::presented(std::int64_t frames) {
  const auto now = std::chrono::steady_clock::now();
  if (!ready_sent_) {
    notify("READY=1");
    ready_sent_ = true;
  } else if (now < next_) {
    return;
  }
  next_ = now + std::chrono::seconds(1);
  notify("WATCHDOG=1");
  if (heartbeat_file_.empty()) return;
  // Written beside and renamed over, so a reader never sees half a line;
  // with the names made once and the line in a buffer on the stack, nothing is allocated.
  char line[96];
  const long long seconds =
      std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  const int length = std::snprintf(line, sizeof line, "frames %lld time %lld\n", static_cast<long long>(frames), seconds);
  const int fd = ::open(partial_file_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  bool written = fd >= 0 && length > 0 && ::write(fd, line, static_cast<std::size_t>(length)) == length;
  if (fd >= 0) written = ::close(fd) == 0 && written;
  if ((!written || ::rename(partial_file_.c_str(), heartbeat_file_.c_str()) != 0) && error_.empty())
    error_ = "--heartbeat " + heartbeat_file_ + ": " + std::strerror(errno);
}

std::string Watchdog::take_error() {
  if (error_said_ || error_.empty()) return {};
  error_said_ = true;
  return error_;
}

}  // namespace cubism::app
