// V4L2 left out (CUBISM_WITH_V4L2=OFF): the interface of v4l2_source.hpp and
// v4l2_device.hpp without the V4L2 camera source. `v4l2:` inputs are refused
// with one line, no camera is listed (so none is chosen by default), and the
// system's device opens nothing (the v4l2loopback output refuses on its own).
#include <cerrno>

#include "capture/built_without.hpp"
#include "capture/v4l2_source.hpp"

namespace cubism::capture {

namespace {

// Every call fails as a device that is not there does.
class NoV4l2 final : public V4l2Device {
 public:
  int open(const std::string&) override { return ENODEV; }
  void close() override {}
  int ioctl(unsigned long, void*) override { return ENODEV; }
  void* map(std::size_t, std::int64_t) override { return nullptr; }
  void unmap(void*, std::size_t) override {}
  int wait(int) override { return -ENODEV; }
  long write(const void*, std::size_t) override { return -ENODEV; }
  std::vector<std::string> nodes() override { return {}; }
};

}  // namespace

std::unique_ptr<V4l2Device> make_system_v4l2() { return std::make_unique<NoV4l2>(); }

std::unique_ptr<FrameSource> make_v4l2_source(const std::string& target, const SourceOptions&, std::string& error) {
  error = "v4l2:" + target + ": " + built_without("V4L2", "CUBISM_WITH_V4L2");
  return nullptr;
}

std::string fourcc_name(std::uint32_t fourcc) {
  std::string name;
  for (int i = 0; i < 4; ++i) name += static_cast<char>((fourcc >> (8 * i)) & 0xff);
  return name;
}

std::vector<CameraMode> list_camera_modes(V4l2Device&) { return {}; }

bool choose_camera_mode(const std::vector<CameraMode>&, const CameraRequest&, CameraMode&) { return false; }

std::vector<CameraListing> list_v4l2_cameras(V4l2Device&) { return {}; }

}  // namespace cubism::capture
