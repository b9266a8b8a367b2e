// Frames to a v4l2loopback device (`live --v4l2-out /dev/videoN`), for OBS
// or a video call to take as a camera: the output format set on the
// device (YUYV, else RGB24 if that is all it takes), each frame written
// whole. Consumers come and go on their own side: a write with no room
// (EAGAIN) is a dropped frame, counted; a device that vanishes is reopened
// every second and its format set again. write() never blocks the show.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.hpp"
#include "capture/v4l2_device.hpp"

namespace cubism::render {

class V4l2Output {
 public:
  V4l2Output(std::string path, std::unique_ptr<capture::V4l2Device> device);

  // At start: "" or one line naming the device and what is wrong (missing
  // module, busy, not an output, no format it takes): status 2.
  std::string open(int width, int height);
  // Frame loop: converts and writes one frame; never blocks.
  void write(const capture::PixelBuffer& frame);

  std::uint32_t format() const { return format_; }  // V4L2_PIX_FMT_YUYV or V4L2_PIX_FMT_RGB24
  std::int64_t written() const { return written_; }
  std::int64_t dropped() const { return dropped_; }
  std::int64_t reopened() const { return reopened_; }

 private:
  std::string configure();

  std::string path_;
  std::unique_ptr<capture::V4l2Device> device_;
  int width_ = 0, height_ = 0;
  std::uint32_t format_ = 0;
  std::vector<std::uint8_t> bytes_;
  bool lost_ = false;
  std::chrono::steady_clock::time_point next_attempt_{};
  std::int64_t written_ = 0, dropped_ = 0, reopened_ = 0;
};

// RGB to YUYV, BT.601 limited range, each pair's chroma their mean. `yuyv` holds width * height * 2 bytes.
void rgb_to_yuyv(const capture::PixelBuffer& rgb, std::uint8_t* yuyv);

}  // namespace cubism::render
