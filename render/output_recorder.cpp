// RecorderOutput and the transitional OutputRecorder: see output_recorder.hpp.
#include "render/output_recorder.hpp"

#include <algorithm>
#include <utility>

namespace cubism::render {

RecorderOutput::~RecorderOutput() {
  if (writer_.is_open()) abort();
}

OutputStatus RecorderOutput::begin(const OutputFormat& format) {
  stopped_ = false;
  H264Options options;
  options.preset = "ultrafast";
  options.threads = 1;  // its own thread, not the cores the show runs on
  options.crash_safe = true;
  if (std::string error = writer_.open(file_, format.width, format.height, format.fps, options); !error.empty())
    return OutputStatus::bad_input("--record-output: " + error);
  return {};
}

OutputStatus RecorderOutput::write(const capture::PixelBuffer& pixels, std::int64_t) {
  if (std::string error = writer_.write(pixels); !error.empty()) {
    stopped_ = true;
    return OutputStatus::failure("--record-output " + file_.string() + " stopped early: " + error);
  }
  return {};
}

OutputStatus RecorderOutput::finish() {
  if (!writer_.is_open()) return {};
  if (stopped_) {  // said when it stopped; what was written plays as a crash leaves it
    writer_.close();
    return {};
  }
  if (std::string error = writer_.finish(); !error.empty()) return OutputStatus::failure("--record-output: " + error);
  return {};
}

void RecorderOutput::abort() { writer_.close(); }

OutputRecorder::~OutputRecorder() {
  if (open_) finish();
}

std::string OutputRecorder::open(const std::filesystem::path& file, int width, int height, double fps) {
  recorder_ = std::make_unique<RecorderOutput>(file);
  const OutputFormat format{width, height, fps};
  if (OutputStatus status = recorder_->begin(format); status.failed()) return status.message;
  if (OutputStatus status = lane_.start(*recorder_, format, recorder_->frames_queued()); status.failed()) {
    recorder_->abort();
    return status.message;
  }
  open_ = true;
  return {};
}

bool OutputRecorder::offer(const capture::PixelBuffer& frame) {
  if (!open_) return false;
  recorder_->count_offered();
  capture::PixelBuffer* into = lane_.next_buffer(false);
  if (!into) {
    recorder_->count(OutputStatus::dropped_frame());
    return false;
  }
  std::copy(frame.rgb.begin(), frame.rgb.end(), into->rgb.begin());  // same size: no allocation
  lane_.queue(number_++);
  return true;
}

void OutputRecorder::collect_failure() {
  std::vector<OutputStatus> said;
  lane_.take_messages(said);
  for (OutputStatus& status : said)
    if (status.failed() && failure_.empty()) error_ = failure_ = std::move(status.message);
}

std::string OutputRecorder::take_error() {
  collect_failure();
  return std::exchange(error_, std::string());
}

std::string OutputRecorder::finish() {
  if (!open_) return {};
  open_ = false;
  lane_.drain();
  collect_failure();
  const OutputStatus finished = recorder_->finish();
  if (!failure_.empty()) return failure_;
  return finished.failed() ? finished.message : std::string();
}

void OutputRecorder::abandon() {
  if (!open_) return;
  open_ = false;
  lane_.stop_now();
  recorder_->abort();
}

}  // namespace cubism::render
