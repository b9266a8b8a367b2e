// The v4l2loopback output: see v4l2_output.hpp.
#include "render/v4l2_output.hpp"

#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "capture/built_without.hpp"

#ifndef CUBISM_WITH_V4L2
#error "CUBISM_WITH_V4L2 (0 or 1) comes from CMakeLists.txt"
#endif

namespace cubism::render {
namespace {

std::uint8_t clamp_byte(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

}  // namespace

void rgb_to_yuyv(const capture::PixelBuffer& rgb, std::uint8_t* yuyv) {
  // Y = 16 + (66 R + 129 G + 25 B) / 256, Cb = 128 + (-38 R - 74 G + 112 B) / 256, Cr = 128 + (112 R - 94 G - 18 B) / 256.
  for (int y = 0; y < rgb.height; ++y) {
    const std::uint8_t* p = rgb.pixel(0, y);
    std::uint8_t* out = yuyv + static_cast<std::size_t>(y) * rgb.width * 2;
    for (int x = 0; x + 1 < rgb.width; x += 2, p += 6, out += 4) {
      const int r0 = p[0], g0 = p[1], b0 = p[2], r1 = p[3], g1 = p[4], b1 = p[5];
      const int r = r0 + r1, g = g0 + g1, b = b0 + b1;  // the pair's sum, for its shared chroma
      out[0] = clamp_byte(16 + ((66 * r0 + 129 * g0 + 25 * b0 + 128) >> 8));
      out[1] = clamp_byte(128 + ((-38 * r - 74 * g + 112 * b + 256) >> 9));
      out[2] = clamp_byte(16 + ((66 * r1 + 129 * g1 + 25 * b1 + 128) >> 8));
      out[3] = clamp_byte(128 + ((112 * r - 94 * g - 18 * b + 256) >> 9));
    }
  }
}

V4l2Output::V4l2Output(std::string path, std::unique_ptr<capture::V4l2Device> device)
    : path_(std::move(path)), device_(std::move(device)) {}

std::string V4l2Output::configure() {
  // Built without V4L2: no loopback output, refused at begin() (status 2) as a missing device is.
  if (!CUBISM_WITH_V4L2) return "--v4l2-out " + path_ + ": " + capture::built_without("V4L2", "CUBISM_WITH_V4L2");
  if (const int error = device_->open(path_); error != 0) {
    if (error == ENOENT || error == ENODEV || error == ENXIO)
      return "--v4l2-out " + path_ + ": no such device (load v4l2loopback: sudo modprobe v4l2loopback devices=1 "
             "video_nr=" + (path_.rfind("/dev/video", 0) == 0 ? path_.substr(10) : std::string("N")) +
             " exclusive_caps=1 card_label=Cubism)";
    if (error == EBUSY) return "--v4l2-out " + path_ + ": busy (another program writes to it)";
    if (error == EACCES || error == EPERM) return "--v4l2-out " + path_ + ": no permission (is this user in the video group?)";
    return "--v4l2-out " + path_ + ": " + std::strerror(error);
  }
  v4l2_capability caps{};
  const int queried = device_->ioctl(VIDIOC_QUERYCAP, &caps);
  const std::uint32_t c = (caps.capabilities & V4L2_CAP_DEVICE_CAPS) ? caps.device_caps : caps.capabilities;
  // v4l2loopback with exclusive_caps says OUTPUT until a producer writes; without, both.
  if (queried != 0 || !(c & V4L2_CAP_VIDEO_OUTPUT)) {
    device_->close();
    return "--v4l2-out " + path_ + ": not a video output (is it a v4l2loopback device?)";
  }
  for (const std::uint32_t wanted : {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_RGB24}) {
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    f.fmt.pix.width = static_cast<std::uint32_t>(width_);
    f.fmt.pix.height = static_cast<std::uint32_t>(height_);
    f.fmt.pix.pixelformat = wanted;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    f.fmt.pix.bytesperline = static_cast<std::uint32_t>(width_ * (wanted == V4L2_PIX_FMT_YUYV ? 2 : 3));
    f.fmt.pix.sizeimage = f.fmt.pix.bytesperline * static_cast<std::uint32_t>(height_);
    f.fmt.pix.colorspace = V4L2_COLORSPACE_SMPTE170M;
    const int error = device_->ioctl(VIDIOC_S_FMT, &f);
    if (error == EBUSY) {
      device_->close();
      return "--v4l2-out " + path_ + ": busy (its format is held by another program)";
    }
    const std::size_t frame_bytes = static_cast<std::size_t>(width_) * height_ * (wanted == V4L2_PIX_FMT_YUYV ? 2 : 3);
    if (error == 0 && f.fmt.pix.pixelformat == wanted && static_cast<int>(f.fmt.pix.width) == width_ &&
        static_cast<int>(f.fmt.pix.height) == height_ &&
        (f.fmt.pix.bytesperline == 0 || f.fmt.pix.bytesperline == static_cast<std::uint32_t>(frame_bytes / height_))) {
      format_ = wanted;
      bytes_.assign(frame_bytes, 0);  // packed rows, as written
      return {};
    }
  }
  device_->close();
  return "--v4l2-out " + path_ + ": takes neither YUYV nor RGB24 at " + std::to_string(width_) + "x" + std::to_string(height_);
}

V4l2Output::~V4l2Output() {
  if (device_) device_->close();
}

OutputStatus V4l2Output::begin(const OutputFormat& format) {
  width_ = format.width;
  height_ = format.height;
  lost_ = false;
  if (width_ % 2)
    return OutputStatus::bad_input("--v4l2-out " + path_ + ": YUYV needs an even width, got " + std::to_string(width_));
  if (std::string error = configure(); !error.empty()) return OutputStatus::bad_input(std::move(error));
  return {};
}

OutputStatus V4l2Output::write(const capture::PixelBuffer& frame, std::int64_t) {
  if (lost_) {
    if (std::chrono::steady_clock::now() < next_attempt_) return OutputStatus::dropped_frame();
    if (!configure().empty()) {
      next_attempt_ = std::chrono::steady_clock::now() + std::chrono::seconds(1);
      return OutputStatus::dropped_frame();
    }
    lost_ = false;
    ++reopened_;
  }
  if (format_ == V4L2_PIX_FMT_YUYV) rgb_to_yuyv(frame, bytes_.data());
  else std::copy(frame.rgb.begin(), frame.rgb.end(), bytes_.begin());
  const long result = device_->write(bytes_.data(), bytes_.size());
  if (result == static_cast<long>(bytes_.size())) return {};
  if (result == -EAGAIN || result >= 0) return OutputStatus::dropped_frame();  // no room just now (a consumer behind): the next frame tries again
  device_->close();  // gone (ENODEV) or broken: reopened in a second
  lost_ = true;
  next_attempt_ = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  return OutputStatus::dropped_frame();
}

OutputStatus V4l2Output::finish() {
  device_->close();
  return {};
}

void V4l2Output::abort() { device_->close(); }

std::string V4l2Output::open(int width, int height) {
  const OutputStatus status = begin(OutputFormat{width, height, 0.0});
  return status.failed() ? status.message : std::string();
}

void V4l2Output::write(const capture::PixelBuffer& frame) {
  count_offered();
  count(write(frame, 0));
}

}  // namespace cubism::render
