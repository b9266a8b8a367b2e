// FileSource: FFmpeg decoding through cv::VideoCapture, BGR to RGB into pooled buffers.
#include "capture/file_source.hpp"

#include <cstdlib>

#include <cmath>
#include <filesystem>
#include <system_error>
#include <utility>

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
  const double fps = decoder_->capture.get(cv::CAP_PROP_FPS);
  info_.fps = (std::isfinite(fps) && fps > 0.0 && fps <= 1000.0) ? fps : 25.0;
  load_frame_times(info_.fps);
  std::string message;
  if (decode_next(message) != NextStatus::frame) {
    close();
    return name + " cannot be decoded: no video frame could be read";
  }

  info_.uri = path_;
  info_.width = pending_->width;
  info_.height = pending_->height;
  const double count = decoder_->capture.get(cv::CAP_PROP_FRAME_COUNT);
  info_.frame_count = (std::isfinite(count) && count > 0.0) ? static_cast<std::int64_t>(std::llround(count)) : -1;
  if (!recorded_.empty() && info_.frame_count > 0 && info_.frame_count != static_cast<std::int64_t>(recorded_.size()))
    info_.warning = info_.times_file + " lists " + std::to_string(recorded_.size()) + " frames, the video has " +
                    std::to_string(info_.frame_count) +
                    (info_.frame_count > static_cast<std::int64_t>(recorded_.size())
                         ? ": frames past the list continue its last line at the video's rate"
                         : ": the lines past the video's end are not used");
  pacer_.reset(info_.fps);
  return {};
}

void FileSource::load_frame_times(double fps) {
  frame_ns_ = std::llround(1e9 / fps);
  const std::filesystem::path sidecar = frame_times_path(path_);
  std::error_code ec;
  if (!std::filesystem::exists(sidecar, ec)) return;
  FrameTimesReading reading = read_frame_times(sidecar);
  const char* fallback = "; frames are numbered from 0 and stamped with this run's clock instead";
  if (!reading.error.empty()) {
    info_.warning = reading.error + fallback;
    return;
  }
  if (reading.frames.empty()) {
    info_.warning = sidecar.string() + " lists no frames" + fallback;
    return;
  }
  recorded_ = std::move(reading.frames);
  info_.times = FrameTimes::recorded;
  info_.times_file = sidecar.string();
}

FrameTime FileSource::recorded_time(std::int64_t position) const {
  const auto listed = static_cast<std::int64_t>(recorded_.size());
  if (position < listed) return recorded_[static_cast<std::size_t>(position)];
  const std::int64_t past = position - (listed - 1);
  return {recorded_.back().index + past, recorded_.back().time_ns + past * frame_ns_};
}

void FileSource::close() {
  decoder_->capture.release();
  pending_.reset();
  recorded_.clear();
  pass_offset_ = {};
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
    if (!recorded_.empty()) {
      // The new pass starts one frame after the last one delivered.
      pass_offset_.index = pending_time_.index + 1 - recorded_.front().index;
      pass_offset_.time_ns = pending_time_.time_ns + frame_ns_ - recorded_.front().time_ns;
    }
    if (!d.capture.open(path_, cv::CAP_FFMPEG) || !d.capture.read(d.decoded) || d.decoded.empty()) {
      message = "input \"" + path_ + "\" gave no frame when reopened to loop";
      ended_ = true;
      return NextStatus::error;
    }
  }
  if (!recorded_.empty()) {
    const FrameTime line = recorded_time(decoded_this_pass_);
    pending_time_ = {line.index + pass_offset_.index, line.time_ns + pass_offset_.time_ns};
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
  if (recorded_.empty()) {
    result.frame.index = next_index_;
    result.frame.capture_time_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
            .count();
  } else {
    result.frame.index = pending_time_.index;
    result.frame.capture_time_ns = pending_time_.time_ns;
  }
  ++next_index_;
  result.frame.width = pending_->width;
  result.frame.height = pending_->height;
  result.frame.pixels = std::move(pending_);
  return result;
}

}  // namespace cubism::capture
