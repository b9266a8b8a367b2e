// InputRecorder: a bounded queue of frame references, drained by an encoder thread that
// writes FFV1 through OpenCV's FFmpeg writer and the sidecar through one write() per batch.
// OpenCV stores FFV1 as bgra (it picks AV_PIX_FMT_RGB32 for FFV1), which is lossless
// for RGB8 at even sizes; record_input_test checks every pixel.
#include "capture/input_recorder.hpp"

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/frame_times.hpp"

namespace cubism::capture {

namespace {
constexpr auto kFlushEvery = std::chrono::milliseconds(500);
constexpr std::size_t kLinesReserve = 8192;  // bytes: some 250 lines between flushes
}  // namespace

struct InputRecorder::Encoder {
  cv::VideoWriter writer;
  cv::Mat bgr;  // the frame in OpenCV's channel order, allocated once at open
};

InputRecorder::InputRecorder(std::size_t queue_capacity) : ring_(queue_capacity > 0 ? queue_capacity : 1) {}

InputRecorder::~InputRecorder() {
  if (open_) abort();
}

std::string InputRecorder::open(const std::filesystem::path& path, int width, int height, double fps) {
  if (open_) abort();
  const std::string name = "input recording " + path.string();
  if (path.extension() != ".mkv") return name + ": expected a file name ending in .mkv (FFV1 in Matroska)";
  if (width <= 0 || height <= 0) return name + ": no frame size";
  // OpenCV's FFmpeg writer, and its reader in FileSource, drop the last column and row of
  // an odd size (width &= -2): such a recording could not be replayed exactly.
  if (width % 2 || height % 2)
    return name + ": frames are " + std::to_string(width) + "x" + std::to_string(height) +
           ", and only even sizes are recorded losslessly (FFmpeg through OpenCV drops an odd last column or row)";
  if (!(fps > 0.0 && fps <= 1000.0)) return name + ": frame rate must be above 0 and at most 1000";

  path_ = path;
  partial_ = path;
  partial_ += ".partial.mkv";
  partial_frames_ = frame_times_path(partial_);
  width_ = width;
  height_ = height;
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  remove_partials();

  frames_fd_ = ::open(partial_frames_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (frames_fd_ < 0) return name + ": cannot create " + partial_frames_.string() + ": " + std::strerror(errno);
  lines_.clear();
  lines_.reserve(kLinesReserve);
  lines_.append(kFrameTimesHeader);
  lines_ += '\n';
  if (!flush_lines()) {
    const std::string why = failure_;
    ::close(frames_fd_);
    frames_fd_ = -1;
    remove_partials();
    return name + ": " + why;
  }

  // As FileSource does: FFmpeg's own log lines stay out unless the user asks for them.
  ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);
  encoder_ = std::make_unique<Encoder>();
  encoder_->writer.open(partial_.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps,
                        cv::Size(width, height));
  if (!encoder_->writer.isOpened()) {
    encoder_.reset();
    ::close(frames_fd_);
    frames_fd_ = -1;
    remove_partials();
    return name + ": FFmpeg cannot open an FFV1 encoder for it";
  }
  encoder_->bgr.create(height, width, CV_8UC3);

  {
    std::lock_guard lock(mutex_);
    for (Frame& slot : ring_) slot = Frame{};
    head_ = count_ = 0;
    stopping_ = aborting_ = failed_ = false;
    failure_.clear();
  }
  queued_ = written_ = dropped_ = 0;
  warning_.clear();
  warned_ = false;
  open_ = true;
  thread_ = std::thread([this] { run_encoder(); });
  return {};
}

std::string InputRecorder::write(const Frame& frame) {
  if (!open_) return "input recording: not open";
  if (!frame.valid() || frame.width != width_ || frame.height != height_ || frame.pixels->width != width_ ||
      frame.pixels->height != height_)
    return "input recording " + path_.string() + ": frame " + std::to_string(frame.index) + " is " +
           std::to_string(frame.width) + "x" + std::to_string(frame.height) + ", the recording is " +
           std::to_string(width_) + "x" + std::to_string(height_);
  bool dropped = false;
  {
    std::lock_guard lock(mutex_);
    if (failed_) return "input recording " + path_.string() + " failed: " + failure_;
    if (count_ == ring_.size()) {
      dropped = true;
    } else {
      ring_[(head_ + count_) % ring_.size()] = frame;  // a reference: no pixel copy, no allocation
      ++count_;
    }
  }
  if (dropped) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    if (!warned_) {
      warned_ = true;
      warning_ = "input recording " + path_.string() + ": the encoder fell behind; frame " +
                 std::to_string(frame.index) + " is missing from the recording (later drops are only counted)";
    }
    return {};
  }
  queued_.fetch_add(1, std::memory_order_relaxed);
  wake_.notify_one();
  return {};
}

std::string InputRecorder::finish() {
  if (!open_) return "input recording: not open";
  stop_thread(true);
  open_ = false;
  const std::string name = "input recording " + path_.string();
  if (failed_)
    return name + " failed: " + failure_ + "; what was written is left in " + partial_.string() + " and " +
           partial_frames_.string();
  std::error_code ec;
  std::filesystem::rename(partial_frames_, frame_times_path(path_), ec);
  if (ec) return name + ": cannot move " + partial_frames_.string() + " into place: " + ec.message();
  std::filesystem::rename(partial_, path_, ec);
  if (ec) return name + ": cannot move " + partial_.string() + " into place: " + ec.message();
  return {};
}

void InputRecorder::abort() {
  if (!open_) return;
  stop_thread(false);
  open_ = false;
  remove_partials();
}

RecorderStats InputRecorder::stats() const {
  RecorderStats s;
  s.queued = queued_.load(std::memory_order_relaxed);
  s.written = written_.load(std::memory_order_relaxed);
  s.dropped = dropped_.load(std::memory_order_relaxed);
  return s;
}

std::string InputRecorder::take_warning() { return std::exchange(warning_, {}); }

void InputRecorder::stop_thread(bool drain) {
  {
    std::lock_guard lock(mutex_);
    (drain ? stopping_ : aborting_) = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  // The thread is gone: what it owned is ours again.
  if (encoder_) encoder_->writer.release();
  encoder_.reset();
  if (frames_fd_ >= 0) ::close(frames_fd_);
  frames_fd_ = -1;
  std::lock_guard lock(mutex_);
  for (Frame& slot : ring_) slot = Frame{};  // gives the pool its buffers back
  head_ = count_ = 0;
}

void InputRecorder::run_encoder() {
  auto last_flush = std::chrono::steady_clock::now();
  for (;;) {
    Frame frame;
    {
      std::unique_lock lock(mutex_);
      if (!wake_.wait_for(lock, kFlushEvery, [this] { return count_ > 0 || stopping_ || aborting_; })) {
        lock.unlock();
        // Idle (a stalled source): what is gathered goes to disk anyway.
        if (!lines_.empty() && !flush_lines()) return;
        last_flush = std::chrono::steady_clock::now();
        continue;
      }
      if (aborting_ || (count_ == 0 && stopping_)) break;
      frame = std::move(ring_[head_]);
      ring_[head_] = Frame{};
      head_ = (head_ + 1) % ring_.size();
      --count_;
    }

    Encoder& e = *encoder_;
    const cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.pixels->rgb.data()));
    cv::cvtColor(rgb, e.bgr, cv::COLOR_RGB2BGR);
    e.writer.write(e.bgr);
    append_frame_time(lines_, {frame.index, frame.capture_time_ns});
    frame = Frame{};  // the pixels go back to their pool as soon as they are encoded
    written_.fetch_add(1, std::memory_order_relaxed);

    const auto now = std::chrono::steady_clock::now();
    if (now - last_flush >= kFlushEvery || lines_.size() >= kLinesReserve - 64) {
      if (!flush_lines()) return;
      last_flush = now;
    }
  }
  bool aborting;
  {
    std::lock_guard lock(mutex_);
    aborting = aborting_;
  }
  if (!aborting) flush_lines();
}

bool InputRecorder::flush_lines() {
  // Whole batches of whole lines, so a crash leaves a sidecar that ends at a line end
  // (unless the disk fills in the middle of one).
  const char* data = lines_.data();
  std::size_t left = lines_.size();
  while (left > 0) {
    const ssize_t n = ::write(frames_fd_, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      fail("cannot write " + partial_frames_.string() + ": " + std::strerror(n < 0 ? errno : ENOSPC));
      return false;
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  lines_.clear();
  return true;
}

void InputRecorder::fail(std::string why) {
  std::lock_guard lock(mutex_);
  failed_ = true;
  failure_ = std::move(why);
}

void InputRecorder::remove_partials() {
  std::error_code ec;
  std::filesystem::remove(partial_, ec);
  std::filesystem::remove(partial_frames_, ec);
}

}  // namespace cubism::capture
