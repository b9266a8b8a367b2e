// Pixel conversions: see pixel_convert.hpp.
#include "capture/pixel_convert.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <turbojpeg.h>

namespace cubism::capture {
namespace {

// BT.601 limited range in 16.16 fixed point: R = 1.164 (Y - 16) + 1.596 (Cr - 128), and so on.
constexpr int kY = 76309;     // 1.164383 * 65536
constexpr int kRv = 104597;   // 1.596027
constexpr int kGu = 25675;    // 0.391762
constexpr int kGv = 53279;    // 0.812968
constexpr int kBu = 132201;   // 2.017232
constexpr int kRound = 1 << 15;

inline std::uint8_t clamp_byte(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

inline void to_rgb(int y, int u, int v, std::uint8_t* out) {
  const int c = (y - 16) * kY + kRound;
  const int d = u - 128, e = v - 128;
  out[0] = clamp_byte((c + kRv * e) >> 16);
  out[1] = clamp_byte((c - kGu * d - kGv * e) >> 16);
  out[2] = clamp_byte((c + kBu * d) >> 16);
}

}  // namespace

void ycbcr_to_rgb_reference(double y, double cb, double cr, std::uint8_t rgb[3]) {
  const double c = 1.164383 * (y - 16.0), d = cb - 128.0, e = cr - 128.0;
  const double r = c + 1.596027 * e, g = c - 0.391762 * d - 0.812968 * e, b = c + 2.017232 * d;
  rgb[0] = static_cast<std::uint8_t>(std::clamp(std::lround(r), 0L, 255L));
  rgb[1] = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
  rgb[2] = static_cast<std::uint8_t>(std::clamp(std::lround(b), 0L, 255L));
}

void yuyv_to_rgb(const std::uint8_t* yuyv, std::size_t stride, int width, int height, PixelBuffer& out) {
  if (width % 2 == 0) {
    const cv::Mat in(height, width, CV_8UC2, const_cast<std::uint8_t*>(yuyv), stride);
    cv::Mat rgb(height, width, CV_8UC3, out.rgb.data());
    cv::cvtColor(in, rgb, cv::COLOR_YUV2RGB_YUYV);
    return;
  }
  for (int row = 0; row < height; ++row) {
    const std::uint8_t* in = yuyv + static_cast<std::size_t>(row) * stride;
    std::uint8_t* o = out.pixel(0, row);
    int x = 0;
    for (; x + 1 < width; x += 2, in += 4, o += 6) {
      to_rgb(in[0], in[1], in[3], o);
      to_rgb(in[2], in[1], in[3], o + 3);
    }
    if (x < width) to_rgb(in[0], in[1], in[3], o);  // an odd width: its row still holds the whole last pair
  }
}

void nv12_to_rgb(const std::uint8_t* y_plane, std::size_t y_stride, const std::uint8_t* uv_plane, std::size_t uv_stride,
                 int width, int height, PixelBuffer& out) {
  if (width % 2 == 0 && height % 2 == 0) {
    const cv::Mat y(height, width, CV_8UC1, const_cast<std::uint8_t*>(y_plane), y_stride);
    const cv::Mat uv(height / 2, width / 2, CV_8UC2, const_cast<std::uint8_t*>(uv_plane), uv_stride);
    cv::Mat rgb(height, width, CV_8UC3, out.rgb.data());
    cv::cvtColorTwoPlane(y, uv, rgb, cv::COLOR_YUV2RGB_NV12);
    return;
  }
  for (int row = 0; row < height; ++row) {
    const std::uint8_t* y = y_plane + static_cast<std::size_t>(row) * y_stride;
    const std::uint8_t* uv = uv_plane + static_cast<std::size_t>(row / 2) * uv_stride;
    std::uint8_t* o = out.pixel(0, row);
    // An odd width's chroma rows hold (width + 1) / 2 pairs, so x / 2 is always one of them.
    for (int x = 0; x < width; ++x, o += 3) to_rgb(y[x], uv[(x / 2) * 2], uv[(x / 2) * 2 + 1], o);
  }
}

JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {}
JpegDecoder::~JpegDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

std::string JpegDecoder::decode(const std::uint8_t* data, std::size_t size, PixelBuffer& out) {
  if (!handle_) return "cannot start the JPEG decoder";
  int width = 0, height = 0, subsampling = 0, colourspace = 0;
  auto* h = static_cast<tjhandle>(handle_);
  if (tjDecompressHeader3(h, data, static_cast<unsigned long>(size), &width, &height, &subsampling, &colourspace) != 0)
    return std::string("a corrupt MJPEG frame: ") + tjGetErrorStr2(h);
  if (out.width != width || out.height != height) out.resize(width, height);
  if (tjDecompress2(h, data, static_cast<unsigned long>(size), out.rgb.data(), width, width * 3, height, TJPF_RGB,
                    0) != 0 &&
      tjGetErrorCode(h) == TJERR_FATAL)
    return std::string("a corrupt MJPEG frame: ") + tjGetErrorStr2(h);
  return {};
}

}  // namespace cubism::capture
