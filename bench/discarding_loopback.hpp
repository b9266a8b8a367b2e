// A fake v4l2loopback node for the benchmarks: a consumer that keeps up,
// every format set taken, every frame written whole.
#pragma once

#include <linux/videodev2.h>

#include <cerrno>
#include <string>
#include <vector>

#include "capture/v4l2_device.hpp"

namespace cubism::bench {

class DiscardingLoopback final : public capture::V4l2Device {
 public:
  int open(const std::string&) override { return 0; }
  void close() override {}
  int ioctl(unsigned long request, void* argument) override {
    if (request == VIDIOC_QUERYCAP) {
      auto* caps = static_cast<v4l2_capability*>(argument);
      *caps = {};
      caps->device_caps = V4L2_CAP_VIDEO_OUTPUT;
      caps->capabilities = caps->device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    return request == VIDIOC_S_FMT ? 0 : ENOTTY;
  }
  void* map(std::size_t, std::int64_t) override { return nullptr; }
  void unmap(void*, std::size_t) override {}
  int wait(int) override { return 0; }
  long write(const void*, std::size_t size) override { return static_cast<long>(size); }
  std::vector<std::string> nodes() override { return {"/dev/video10"}; }
};

}  // namespace cubism::bench
