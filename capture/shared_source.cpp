#include "capture/shared_source.hpp"

#include <utility>

namespace cubism::capture {

// What a reader of the hub sees: a FrameSource of its own.
class SourceHub::View final : public FrameSource {
 public:
  explicit View(std::shared_ptr<SourceHub> hub) : hub_(std::move(hub)) {
    std::lock_guard lock(hub_->mutex_);
    hub_->views_.push_back(this);
  }
  ~View() override { close(); }

  std::string open() override { return {}; }
  void close() override {
    if (closed_) return;
    std::lock_guard lock(hub_->mutex_);
    std::erase(hub_->views_, this);
    closed_ = true;
  }
  SourceInfo describe() const override { return hub_->info_; }
  std::int64_t outages() const override { return hub_->source_->outages(); }
  void apply_controls(const CameraControls& controls) override {
    std::lock_guard lock(hub_->mutex_);
    hub_->controls_ = controls;  // the reading thread hands them on (the latest view's win)
  }

  NextResult next(std::chrono::milliseconds timeout) override {
    NextResult result;
    if (closed_) {
      result.status = NextStatus::error;
      result.message = "the view of shared input " + hub_->info_.uri + " is closed";
      return result;
    }
    std::unique_lock lock(hub_->mutex_);
    hub_->arrived_.wait_for(lock, timeout, [&] { return count_ > 0 || hub_->ended_; });
    if (count_ > 0) {
      result.status = NextStatus::frame;
      result.frame = std::move(queue_[head_]);
      head_ = (head_ + 1) % queue_.size();
      --count_;
      result.frame.index = next_index_++;
      return result;
    }
    if (hub_->ended_) {
      result.status = hub_->end_status_;
      result.message = hub_->end_message_;
      return result;
    }
    result.status = NextStatus::timeout;
    return result;
  }

  // Hub thread, under the hub's mutex.
  void push(const Frame& frame) {
    if (count_ == queue_.size()) {  // the reader fell behind: its oldest goes
      head_ = (head_ + 1) % queue_.size();
      --count_;
    }
    queue_[(head_ + count_) % queue_.size()] = frame;
    ++count_;
  }

 private:
  std::shared_ptr<SourceHub> hub_;
  std::array<Frame, 4> queue_{};  // guarded by the hub's mutex
  std::size_t head_ = 0, count_ = 0;
  std::int64_t next_index_ = 0;   // the reader's own numbering
  bool closed_ = false;
};

SourceHub::SourceHub(std::unique_ptr<FrameSource> source) : source_(std::move(source)), info_(source_->describe()) {}

std::shared_ptr<SourceHub> SourceHub::start(std::unique_ptr<FrameSource> source) {
  std::shared_ptr<SourceHub> hub(new SourceHub(std::move(source)));
  hub->thread_ = std::thread([raw = hub.get()] { raw->run(); });
  return hub;
}

SourceHub::~SourceHub() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  if (thread_.joinable()) thread_.join();
  source_->close();
}

std::unique_ptr<FrameSource> SourceHub::view() { return std::make_unique<View>(shared_from_this()); }

void SourceHub::run() {
  while (true) {
    std::optional<CameraControls> controls;
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
      controls = std::exchange(controls_, std::nullopt);
    }
    if (controls) source_->apply_controls(*controls);
    NextResult result = source_->next(std::chrono::milliseconds(100));
    std::lock_guard lock(mutex_);
    if (result.status == NextStatus::frame) {
      for (View* view : views_) view->push(result.frame);
    } else if (result.status != NextStatus::timeout) {
      ended_ = true;
      end_status_ = result.status;
      end_message_ = result.message;
    }
    if (result.status != NextStatus::timeout) arrived_.notify_all();
    if (ended_) return;
  }
}

}  // namespace cubism::capture
