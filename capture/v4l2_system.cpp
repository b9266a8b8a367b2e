// The system's V4L2 device layer: see v4l2_device.hpp.
#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>

#include "capture/v4l2_device.hpp"

namespace cubism::capture {
namespace {

class SystemV4l2 final : public V4l2Device {
 public:
  ~SystemV4l2() override { close(); }

  int open(const std::string& path) override {
    close();
    fd_ = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    return fd_ < 0 ? errno : 0;
  }
  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int ioctl(unsigned long request, void* argument) override {
    if (fd_ < 0) return EBADF;
    int result;
    do result = ::ioctl(fd_, request, argument);
    while (result < 0 && errno == EINTR);
    return result < 0 ? errno : 0;
  }
  void* map(std::size_t length, std::int64_t offset) override {
    void* address = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(offset));
    return address == MAP_FAILED ? nullptr : address;
  }
  void unmap(void* address, std::size_t length) override { ::munmap(address, length); }
  int wait(int timeout_ms) override {
    pollfd p{fd_, POLLIN, 0};
    int result;
    do result = ::poll(&p, 1, timeout_ms);
    while (result < 0 && errno == EINTR);
    if (result < 0) return -errno;
    if (result == 0) return 0;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) return -ENODEV;  // the device went away
    return 1;
  }
  long write(const void* data, std::size_t size) override {
    if (fd_ < 0) return -EBADF;
    ssize_t written;
    do written = ::write(fd_, data, size);
    while (written < 0 && errno == EINTR);
    return written < 0 ? -errno : static_cast<long>(written);
  }
  std::vector<std::string> nodes() override {
    std::vector<std::string> found;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator("/dev", ec)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("video", 0) == 0) found.push_back(entry.path().string());
    }
    std::sort(found.begin(), found.end());
    return found;
  }

 private:
  int fd_ = -1;
};

}  // namespace

std::unique_ptr<V4l2Device> make_system_v4l2() { return std::make_unique<SystemV4l2>(); }

}  // namespace cubism::capture
