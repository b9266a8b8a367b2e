// FileSource: FFmpeg decoding through cv::VideoCapture, BGR to RGB into pooled buffers.
#include "capture/file_source.hpp"

#include <cstdlib>

#include <cmath>
#include <filesystem>
#include <system_error>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace cubism::capture {

struct FileSource::Decoder {
  cv::VideoCapture capture;
  cv::Mat decoded;  // OpenCV's BGR image; read() refills it in place while the size holds
};

FileSource::FileSource(std::string path, SourceOptions options)
    : path_(std::move(path)), options_(options), decoder_(std::make_unique<Decoder>()) {}

FileSource::~FileSource() = default;

std::string FileSource::open() {
  close();
  info_ = SourceInfo{};
  const std::string name = "input \"" + path_ + "\"";
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path_, ec);
  if (ec || !std::filesystem::exists(status)) return name + " does not exist";
  if (!std::filesystem::is_regular_file(status)) return name + " is not a regular file";

  // FFmpeg's own log would add lines of its own to our one-line errors; the
  // user may still ask for it by setting the variable.
  ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);
  if (!decoder_->capture.open(path_, cv::CAP_FFMPEG)) return name + " cannot be decoded: FFmpeg cannot open it as video";
  std::string message;
  if (decode_next(message) != NextStatus::frame) {
    close();
    return name + " cannot be decoded: no video frame could be read";
  }

  info_.uri = path_;
  info_.width = pending_->width;
  info_.height = pending_->height;
  const double fps = decoder_->capture.get(cv::CAP_PROP_FPS);
  info_.fps = (std::isfinite(fps) && fps > 0.0 && fps <= 1000.0) ? fps : 25.0;
  const double count = decoder_->capture.get(cv::CAP_PROP_FRAME_COUNT);
  info_.frame_count = (std::isfinite(count) && count > 0.0) ? static_cast<std::int64_t>(std::llround(count)) : -1;
  pacer_.reset(info_.fps);
  return {};
}

void FileSource::close() {
  decoder_->capture.release();
  pending_.reset();
  next_index_ = 0;
  decoded_this_pass_ = 0;
  ended_ = false;
}

SourceInfo FileSource::describe() const { return info_; }

NextStatus FileSource::decode_next(std::string& message) {
  Decoder& d = *decoder_;
  if (ended_) return NextStatus::end;
  if (!d.capture.isOpened()) {
    message = "input \"" + path_ + "\" is not open";
    return NextStatus::error;
  }
  if (!d.capture.read(d.decoded) || d.decoded.empty()) {
    if (!options_.loop || decoded_this_pass_ == 0) {
      ended_ = true;
      return NextStatus::end;
    }
    // Reopen rather than seek: it lands on frame 0 exactly, whatever the container.
    d.capture.release();
    decoded_this_pass_ = 0;
    if (!d.capture.open(path_, cv::CAP_FFMPEG) || !d.capture.read(d.decoded) || d.decoded.empty()) {
      message = "input \"" + path_ + "\" gave no frame when reopened to loop";
      ended_ = true;
      return NextStatus::error;
    }
  }
  ++decoded_this_pass_;

  std::shared_ptr<PixelBuffer> buffer = pool_.acquire(d.decoded.cols, d.decoded.rows);
  // A header over the pooled bytes: cvtColor writes straight into them, no copy, no allocation.
  cv::Mat rgb(d.decoded.rows, d.decoded.cols, CV_8UC3, buffer->rgb.data());
  switch (d.decoded.channels()) {
    case 1: cv::cvtColor(d.decoded, rgb, cv::COLOR_GRAY2RGB); break;
    case 4: cv::cvtColor(d.decoded, rgb, cv::COLOR_BGRA2RGB); break;
    default: cv::cvtColor(d.decoded, rgb, cv::COLOR_BGR2RGB); break;
  }
  pending_ = std::move(buffer);
  return NextStatus::frame;
}

NextResult FileSource::next(std::chrono::milliseconds timeout) {
  NextResult result;
  if (!pending_) {
    result.status = decode_next(result.message);
    if (result.status != NextStatus::frame) return result;
  }
  if (options_.paced && !pacer_.wait(next_index_, timeout)) {
    result.status = NextStatus::timeout;
    return result;
  }
  result.status = NextStatus::frame;
  result.frame.index = next_index_++;
  result.frame.capture_time_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
  result.frame.width = pending_->width;
  result.frame.height = pending_->height;
  result.frame.pixels = std::move(pending_);
  return result;
}

}  // namespace cubism::capture
