// Frames to a v4l2loopback device (`live --v4l2-out /dev/videoN`), for OBS
// or a video call to take as a camera: the output format set on the
// device (YUYV, else RGB24 if that is all it takes), each frame written
// whole. Consumers come and go on their own side: a write with no room
// (EAGAIN) is a dropped frame, counted; a device that vanishes is reopened
// every second and its format set again. write() never blocks the show;
// an OutputSet runs it on a thread of its own, off the frame loop.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.hpp"
#include "capture/v4l2_device.hpp"
#include "render/output.hpp"

namespace cubism::render {

class V4l2Output final : public Output {
 public:
  using Output::begin;
  using Output::present;
  V4l2Output(std::string path, std::unique_ptr<capture::V4l2Device> device);
  ~V4l2Output() override;

  Needs needs() const override { return Needs::pixels; }
  // bad_input: one line naming the device and what is wrong (missing
  // module, busy, not an output, no format it takes, an odd width).
  OutputStatus begin(const OutputFormat& format) override;
  // Its own thread: converts and writes one frame; never blocks. ok:
  // written; dropped: no room (a consumer behind) or the device away.
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  OutputStatus finish() override;
  void abort() override;

  // Transitional, for the app's frame loops until they feed an OutputSet:
  // at start, "" or what is wrong (status 2); then write() on the frame loop.
  std::string open(int width, int height);
  void write(const capture::PixelBuffer& frame);

  std::uint32_t format() const { return format_.load(); }  // V4L2_PIX_FMT_YUYV or V4L2_PIX_FMT_RGB24
  std::int64_t written() const { return counts().written; }
  std::int64_t dropped() const { return counts().dropped; }
  std::int64_t reopened() const { return reopened_.load(); }

 private:
  std::string configure();

  std::string path_;
  std::unique_ptr<capture::V4l2Device> device_;
  int width_ = 0, height_ = 0;
  std::atomic<std::uint32_t> format_ = 0;
  std::vector<std::uint8_t> bytes_;
  bool lost_ = false;
  std::chrono::steady_clock::time_point next_attempt_{};
  std::atomic<std::int64_t> reopened_ = 0;
};

// RGB to YUYV, BT.601 limited range, each pair's chroma their mean. `yuyv` holds width * height * 2 bytes.
void rgb_to_yuyv(const capture::PixelBuffer& rgb, std::uint8_t* yuyv);

}  // namespace cubism::render
