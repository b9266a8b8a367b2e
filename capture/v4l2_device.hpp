// The kernel side of a V4L2 camera, as narrow as the V4L2 source needs:
// open a node, ioctl, map a buffer, wait for a frame, list the nodes. The
// system's implementation calls open(2)/ioctl(2)/mmap(2)/poll(2) on
// /dev/videoN; tests implement it with a scripted fake device that keeps
// to the kernel's documented behaviour (EINVAL past the end of an
// enumeration, the nearest size from S_FMT, EAGAIN from a non-blocking
// DQBUF with nothing ready, ENODEV once the device is gone).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cubism::capture {

class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  // Opens a device node read-write, non-blocking: 0 or an errno.
  virtual int open(const std::string& path) = 0;
  virtual void close() = 0;
  // An ioctl on the open device: 0 or an errno (EINTR already retried).
  virtual int ioctl(unsigned long request, void* argument) = 0;
  // Maps `length` bytes of a buffer at `offset` (VIDIOC_QUERYBUF's m.offset); nullptr if it cannot.
  virtual void* map(std::size_t length, std::int64_t offset) = 0;
  virtual void unmap(void* address, std::size_t length) = 0;
  // Waits up to timeout_ms for a filled buffer: 1 ready, 0 timeout, or an errno (negated).
  virtual int wait(int timeout_ms) = 0;
  // Writes a whole frame to an output device (v4l2loopback): bytes written, or an errno (negated).
  virtual long write(const void* data, std::size_t size) = 0;
  // The capture nodes there are now (/dev/video*, sorted), to find a camera again by its identity.
  virtual std::vector<std::string> nodes() = 0;
};

std::unique_ptr<V4l2Device> make_system_v4l2();

}  // namespace cubism::capture
