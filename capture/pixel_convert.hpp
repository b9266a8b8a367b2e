// Camera pixel formats to RGB8: YUYV (4:2:2) and NV12 (4:2:0), BT.601
// limited range (the formats V4L2 webcams deliver) through OpenCV's SIMD
// conversions (an odd size: our own integer loop), and MJPEG through
// libjpeg-turbo. The caller sizes `out` (PixelBuffer::resize).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "capture/frame.hpp"

namespace cubism::capture {

// YUYV: Y0 U Y1 V for each pair of pixels; `stride` bytes a row (>= 2 * width).
void yuyv_to_rgb(const std::uint8_t* yuyv, std::size_t stride, int width, int height, PixelBuffer& out);
// NV12: a full-resolution Y plane, then interleaved U V at half resolution both ways.
void nv12_to_rgb(const std::uint8_t* y_plane, std::size_t y_stride, const std::uint8_t* uv_plane, std::size_t uv_stride,
                 int width, int height, PixelBuffer& out);

// One pixel, BT.601 limited range, in floating point: the reference the fast paths are tested against.
void ycbcr_to_rgb_reference(double y, double cb, double cr, std::uint8_t rgb[3]);

// Decodes JPEG (MJPEG frames) into `out`, resizing it to the picture's size.
// Returns "" or one line saying what is wrong (a corrupt frame; the caller drops it).
class JpegDecoder {
 public:
  JpegDecoder();
  ~JpegDecoder();
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;
  std::string decode(const std::uint8_t* data, std::size_t size, PixelBuffer& out);

 private:
  void* handle_ = nullptr;  // tjhandle
};

}  // namespace cubism::capture
