// OutputSet and PixelLane: see output_set.hpp.
#include "render/output_set.hpp"

#include <algorithm>
#include <exception>
#include <system_error>
#include <utility>

namespace cubism::render {
namespace {

constexpr int kReadBacksInFlight = 3;  // frames the GPU may be behind before live drops one

OutputStatus guarded_write(Output& output, const capture::PixelBuffer& pixels, std::int64_t number) {
  try {
    return output.write(pixels, number);
  } catch (const std::exception& e) {
    return OutputStatus::failure(std::string("output stopped: ") + e.what());
  } catch (...) {
    return OutputStatus::failure("output stopped: an unknown exception");
  }
}

}  // namespace

PixelLane::~PixelLane() {
  if (thread_.joinable()) stop_now();
}

OutputStatus PixelLane::start(Output& output, const OutputFormat& format, int frames) {
  output_ = &output;
  try {
    buffers_.assign(static_cast<std::size_t>(std::max(1, frames)), capture::PixelBuffer{});
    for (capture::PixelBuffer& buffer : buffers_) buffer.resize(format.width, format.height);
    numbers_.assign(buffers_.size(), -1);
    messages_.reserve(4);
    head_ = count_ = 0;
    draining_ = stopping_ = failed_ = false;
    thread_ = std::thread([this] { write_loop(); });
  } catch (const std::exception& e) {
    buffers_.clear();
    return OutputStatus::failure(std::string("output: cannot start its writer (") + e.what() + ")");
  }
  return {};
}

capture::PixelBuffer* PixelLane::next_buffer(bool wait) {
  std::unique_lock lock(mutex_);
  if (failed_ || !thread_.joinable()) return nullptr;
  if (count_ == buffers_.size()) {
    if (!wait) return nullptr;
    freed_.wait(lock, [&] { return count_ < buffers_.size() || failed_; });
    if (failed_) return nullptr;
  }
  // Not the writer's: it touches only the oldest queued, and this one is past the queue's end.
  return &buffers_[(head_ + count_) % buffers_.size()];
}

void PixelLane::queue(std::int64_t number) {
  {
    std::lock_guard lock(mutex_);
    numbers_[(head_ + count_) % buffers_.size()] = number;
    ++count_;
  }
  queued_.notify_one();
}

void PixelLane::write_loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    queued_.wait(lock, [&] { return count_ > 0 || draining_ || stopping_; });
    if (stopping_ || (count_ == 0 && draining_)) return;
    const std::size_t at = head_;
    const std::int64_t number = numbers_[at];
    const bool skip = failed_;  // queued before the failure was seen: dropped
    lock.unlock();
    OutputStatus fate = skip ? OutputStatus::dropped_frame() : guarded_write(*output_, buffers_[at], number);
    output_->count(fate);
    lock.lock();
    head_ = (head_ + 1) % buffers_.size();
    --count_;
    if (fate.failed()) failed_ = true;
    if (!fate.message.empty()) messages_.push_back(std::move(fate));
    freed_.notify_all();
  }
}

void PixelLane::drain() {
  {
    std::lock_guard lock(mutex_);
    draining_ = true;
  }
  queued_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PixelLane::stop_now() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  queued_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  for (; count_ > 0; --count_) output_->count(OutputStatus::dropped_frame());
  freed_.notify_all();
}

bool PixelLane::failed() const {
  std::lock_guard lock(mutex_);
  return failed_;
}

void PixelLane::take_messages(std::vector<OutputStatus>& into) {
  std::lock_guard lock(mutex_);
  for (OutputStatus& message : messages_) into.push_back(std::move(message));
  messages_.clear();
}

OutputSet::OutputSet(OutputPolicy policy) : policy_(policy) {}

OutputSet::~OutputSet() {
  if (begun_) abort();
}

OutputStatus OutputSet::begin(const OutputFormat& format) {
  if (begun_) return OutputStatus::failure("outputs: begun twice");
  if (format.width <= 0 || format.height <= 0)
    return OutputStatus::bad_input("outputs: no frames of " + std::to_string(format.width) + "x" + std::to_string(format.height));
  auto abandon = [&](OutputStatus status) {
    for (auto it = entries_.rbegin(); it != entries_.rend(); ++it) {
      if (it->lane) it->lane->stop_now();
      it->lane.reset();
      if (it->begun) it->output->abort();
      it->begun = false;
    }
    return status;
  };
  any_pixels_ = false;
  try {
    for (Entry& entry : entries_) {
      OutputStatus status;
      try {
        status = entry.output->begin(format);
      } catch (const std::exception& e) {
        status = OutputStatus::failure(std::string("output: ") + e.what());
      }
      if (status.failed()) return abandon(std::move(status));
      entry.begun = true;
      entry.failed = false;
      if (!status.message.empty()) messages_.push_back(std::move(status));
      if (entry.output->needs() == Output::Needs::pixels) any_pixels_ = true;
    }
    if (any_pixels_) {
      if (std::string error = ring_.create(format.width, format.height, kReadBacksInFlight); !error.empty())
        return abandon(OutputStatus::failure(error));
      in_flight_.assign(kReadBacksInFlight, InFlight{std::vector<char>(entries_.size(), 0)});
      wanting_.assign(entries_.size(), 0);
      for (Entry& entry : entries_) {
        if (entry.output->needs() != Output::Needs::pixels) continue;
        entry.lane = std::make_unique<PixelLane>();
        if (OutputStatus status = entry.lane->start(*entry.output, format, entry.output->frames_queued()); status.failed())
          return abandon(std::move(status));
      }
    }
    messages_.reserve(8);
    lane_messages_.reserve(8);
  } catch (const std::exception& e) {
    return abandon(OutputStatus::failure(std::string("outputs: ") + e.what()));
  }
  presented_ = 0;
  stop_ = {};
  width_ = format.width;
  height_ = format.height;
  begun_ = true;
  return {};
}

RenderTarget& OutputSet::framed(RenderTarget& frame) {
  if (frame.width() == width_ && frame.height() == height_) return frame;
  if (!framed_) framed_ = std::make_unique<RenderTarget>(width_, height_);
  frame.copy_centred_to(*framed_);
  return *framed_;
}

void OutputSet::fail(Entry& entry, OutputStatus status) {
  entry.failed = true;
  if (policy_ == OutputPolicy::render) {
    if (stop_.ok()) stop_ = std::move(status);
  } else {
    messages_.push_back(std::move(status));
  }
}

void OutputSet::collect_lane_messages() {
  for (Entry& entry : entries_) {
    if (!entry.lane) continue;
    entry.lane->take_messages(lane_messages_);
    for (OutputStatus& message : lane_messages_) {
      if (message.failed()) fail(entry, std::move(message));
      else messages_.push_back(std::move(message));
    }
    lane_messages_.clear();
  }
}

bool OutputSet::deliver_oldest(bool wait_for_lanes) {
  const std::int64_t number = ring_.oldest_number();
  std::vector<char>& wanted = in_flight_[static_cast<std::size_t>(ring_.oldest_position())].wanted;
  const std::uint8_t* rows = ring_.map_oldest();
  for (std::size_t i = 0; i < wanted.size(); ++i) {
    if (!wanted[i]) continue;
    wanted[i] = 0;
    Entry& entry = entries_[i];
    entry.output->count_offered();
    capture::PixelBuffer* into = rows && !entry.failed ? entry.lane->next_buffer(wait_for_lanes) : nullptr;
    if (!into) {
      entry.output->count(OutputStatus::dropped_frame());
      if (!entry.failed) entry.output->missed(number);
      continue;
    }
    copy_rows_top_down(rows, *into);
    entry.lane->queue(number);
  }
  ring_.release_oldest();
  if (rows) return true;
  OutputStatus lost = OutputStatus::failure("outputs: GL could not map the read-back of frame " + std::to_string(number));
  if (policy_ == OutputPolicy::render) {
    if (stop_.ok()) stop_ = std::move(lost);
    return false;
  }
  if (!said_map_failure_) messages_.push_back(OutputStatus::dropped_frame(lost.message + " (frames dropped)"));
  said_map_failure_ = true;
  return true;
}

OutputStatus OutputSet::present(RenderTarget& picture) {
  if (!begun_) return OutputStatus::failure("outputs: presented before begin");
  if (!stop_.ok()) return stop_;
  RenderTarget* fitted = &picture;
  try {
    fitted = &framed(picture);
  } catch (const std::exception& e) {  // GL could not make the frame (once: it is tried again each frame)
    OutputStatus lost = OutputStatus::failure(std::string("outputs: ") + e.what());
    if (policy_ == OutputPolicy::render) return stop_ = std::move(lost);
    if (!said_frame_failure_) messages_.push_back(OutputStatus::dropped_frame(lost.message + " (frames dropped)"));
    said_frame_failure_ = true;
    return {};
  }
  RenderTarget& frame = *fitted;
  const std::int64_t number = presented_++;
  const bool render = policy_ == OutputPolicy::render;

  // The read-backs that have landed go to their outputs' threads.
  while (!ring_.empty() && ring_.oldest_ready())
    if (!deliver_oldest(render)) return stop_;

  // This frame's read-back, for the pixel outputs that want it.
  if (any_pixels_) {
    bool wanted = false;
    for (std::size_t i = 0; i < wanting_.size(); ++i) {  // the entries begun (added before begin())
      Entry& entry = entries_[i];
      wanting_[i] = 0;
      if (entry.output->needs() != Output::Needs::pixels) continue;
      if (entry.failed) {  // its frames, counted as dropped
        entry.output->count_offered();
        entry.output->count(OutputStatus::dropped_frame());
        continue;
      }
      wanting_[i] = entry.output->wants_frame(number) ? 1 : 0;
      wanted = wanted || wanting_[i];
    }
    if (wanted && ring_.full()) {
      if (render) {  // back-pressure: the GPU's copy of the oldest, then its outputs
        if (!ring_.wait_oldest() || !deliver_oldest(true)) {
          if (stop_.ok()) stop_ = OutputStatus::failure("outputs: the GPU's read-back failed");
          return stop_;
        }
      } else {  // the GPU is frames behind: this one is not read back
        for (std::size_t i = 0; i < wanting_.size(); ++i)
          if (wanting_[i]) {
            entries_[i].output->count_offered();
            entries_[i].output->count(OutputStatus::dropped_frame());
            entries_[i].output->missed(number);
          }
        wanted = false;
      }
    }
    if (wanted) {
      const int position = ring_.start(frame, number);
      in_flight_[static_cast<std::size_t>(position)].wanted = wanting_;  // same size: no allocation
    }
  }

  // The window and the watch: the frame itself.
  for (Entry& entry : entries_) {
    if (!entry.begun || entry.output->needs() != Output::Needs::target) continue;
    entry.output->count_offered();
    if (entry.failed) {
      entry.output->count(OutputStatus::dropped_frame());
      continue;
    }
    OutputStatus status;
    try {
      status = entry.output->present(frame, number);
    } catch (const std::exception& e) {
      status = OutputStatus::failure(std::string("output stopped: ") + e.what());
    }
    entry.output->count(status);
    if (status.failed()) fail(entry, std::move(status));
    else if (!status.message.empty()) messages_.push_back(std::move(status));
  }

  collect_lane_messages();
  return render ? stop_ : OutputStatus{};
}

OutputStatus OutputSet::finish() {
  if (!begun_) return {};
  // What is in flight is written, in either policy: the last frames belong in the files.
  while (!ring_.empty()) {
    if (!ring_.wait_oldest()) {
      if (stop_.ok()) stop_ = OutputStatus::failure("outputs: the GPU's read-back failed");
      break;
    }
    deliver_oldest(true);
  }
  for (Entry& entry : entries_)
    if (entry.lane) entry.lane->drain();
  collect_lane_messages();
  OutputStatus first = policy_ == OutputPolicy::render ? stop_ : OutputStatus{};
  for (Entry& entry : entries_) {
    if (!entry.begun) continue;
    OutputStatus status;
    try {
      status = entry.output->finish();
    } catch (const std::exception& e) {
      status = OutputStatus::failure(std::string("output: ") + e.what());
    }
    entry.begun = false;
    entry.lane.reset();
    if (status.failed() && first.ok()) first = std::move(status);
    else if (!status.message.empty()) messages_.push_back(std::move(status));
  }
  while (!ring_.empty()) ring_.release_oldest();
  begun_ = false;
  return first;
}

void OutputSet::abort() {
  for (Entry& entry : entries_)
    if (entry.lane) entry.lane->stop_now();
  for (Entry& entry : entries_) {
    if (entry.begun) entry.output->abort();
    entry.begun = false;
    entry.lane.reset();
  }
  while (!ring_.empty()) ring_.release_oldest();
  begun_ = false;
}

std::vector<OutputStatus> OutputSet::take_messages() {
  collect_lane_messages();
  if (messages_.empty()) return {};
  std::vector<OutputStatus> taken = std::move(messages_);
  messages_.clear();
  messages_.reserve(8);
  return taken;
}

}  // namespace cubism::render
