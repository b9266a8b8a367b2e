// FrameAnalyser: luma at analysis resolution and the frame's mean colour.
#include "live/frame_analyser.hpp"

#include <algorithm>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace cubism::live {

void FrameAnalyser::analyse(const capture::Frame& frame, FrameAnalysis& out) const {
  const capture::PixelBuffer& px = *frame.pixels;
  const double scale = std::min(1.0, static_cast<double>(max_height_) / std::max(1, px.height));
  out.width = std::max(1, static_cast<int>(px.width * scale + 0.5));
  out.height = std::max(1, static_cast<int>(px.height * scale + 0.5));
  out.grey.resize(static_cast<std::size_t>(out.width) * out.height);

  const cv::Mat rgb(px.height, px.width, CV_8UC3, const_cast<std::uint8_t*>(px.rgb.data()));
  const cv::Scalar mean = cv::mean(rgb);
  out.mean_colour = glm::vec3(mean[0], mean[1], mean[2]);

  thread_local cv::Mat grey8, small8;  // analysis thread's scratch, reused frame to frame
  cv::cvtColor(rgb, grey8, cv::COLOR_RGB2GRAY);
  if (out.width != px.width || out.height != px.height)
    cv::resize(grey8, small8, cv::Size(out.width, out.height), 0, 0, cv::INTER_AREA);
  else
    small8 = grey8;
  cv::Mat grey(out.height, out.width, CV_32F, out.grey.data());
  small8.convertTo(grey, CV_32F, 1.0 / 255.0);
}

}  // namespace cubism::live
