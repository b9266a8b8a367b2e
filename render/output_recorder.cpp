// OutputRecorder: see output_recorder.hpp.
#include "render/output_recorder.hpp"

#include <utility>

namespace cubism::render {
namespace {
constexpr std::size_t kSlots = 4;  // frames that may wait for the encoder (about 130 ms at 30 fps)
}

OutputRecorder::~OutputRecorder() {
  if (thread_.joinable()) finish();
}

std::string OutputRecorder::open(const std::filesystem::path& file, int width, int height, double fps) {
  H264Options options;
  options.preset = "ultrafast";
  options.threads = 1;  // its own thread, not the cores the show runs on
  options.crash_safe = true;
  if (std::string error = writer_.open(file, width, height, fps, options); !error.empty())
    return "--record-output: " + error;
  file_ = file;
  slots_.assign(kSlots, capture::PixelBuffer{});
  queued_ = free_ = SlotRing{std::vector<std::size_t>(kSlots), 0, 0};
  for (std::size_t i = 0; i < kSlots; ++i) {
    slots_[i].resize(width, height);
    free_.push_back(i);
  }
  thread_ = std::thread([this] { encode_loop(); });
  return {};
}

bool OutputRecorder::offer(const capture::PixelBuffer& frame) {
  std::size_t slot = 0;
  {
    std::lock_guard lock(mutex_);
    ++offered_;
    if (free_.empty() || stopping_ || failed_) {
      ++dropped_;
      return false;
    }
    slot = free_.front();
    free_.pop_front();
  }
  // The slot is ours until queued: copy outside the lock (same size: no allocation).
  slots_[slot].rgb.assign(frame.rgb.begin(), frame.rgb.end());
  {
    std::lock_guard lock(mutex_);
    queued_.push_back(slot);
  }
  wake_.notify_one();
  return true;
}

void OutputRecorder::encode_loop() {
  for (;;) {
    std::size_t slot = 0;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return !queued_.empty() || stopping_ || abandoned_; });
      if (abandoned_ || (queued_.empty() && stopping_)) return;
      slot = queued_.front();
      queued_.pop_front();
    }
    const std::string error = writer_.write(slots_[slot]);
    std::lock_guard lock(mutex_);
    free_.push_back(slot);
    if (!error.empty() && !failed_) {
      failed_ = true;  // the recording stops here; the show goes on
      error_ = error;
    }
    if (error.empty()) ++written_;
  }
}

std::string OutputRecorder::finish() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (abandoned_) return {};
  std::string error = writer_.is_open() ? writer_.finish() : std::string();
  std::lock_guard lock(mutex_);
  return failed_ ? "--record-output stopped early" + (error_.empty() ? std::string() : ": " + error_) : error;
}

void OutputRecorder::abandon() {
  {
    std::lock_guard lock(mutex_);
    abandoned_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  writer_.close();  // no trailer, no index: as a crash leaves it
}

std::int64_t OutputRecorder::offered() const {
  std::lock_guard lock(mutex_);
  return offered_;
}
std::int64_t OutputRecorder::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}
std::int64_t OutputRecorder::written() const {
  std::lock_guard lock(mutex_);
  return written_;
}
std::string OutputRecorder::take_error() {
  std::lock_guard lock(mutex_);
  return std::exchange(error_, std::string());
}

}  // namespace cubism::render
