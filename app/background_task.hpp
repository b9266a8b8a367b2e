// One task at a time on a thread of its own: render's next ingest, which
// overlaps the current frame's draw and output (the two cores each get one).
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

namespace cubism::app {

class BackgroundTask {
 public:
  BackgroundTask() : thread_([this] { loop(); }) {}
  ~BackgroundTask() {
    {
      std::unique_lock lock(mutex_);
      done_.wait(lock, [&] { return !busy_; });  // what it threw is dropped: nobody is left to hear it
    }
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;

  // Waits for the task before, then starts `task`. What it throws is kept for wait().
  void start(std::function<void()> task) {
    wait();
    {
      std::lock_guard lock(mutex_);
      task_ = std::move(task);
      busy_ = true;
    }
    wake_.notify_all();
  }
  // Until the task started last has run; rethrows what it threw.
  void wait() {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return !busy_; });
    if (thrown_) std::rethrow_exception(std::exchange(thrown_, nullptr));
  }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return busy_ || quit_; });
      if (quit_ && !busy_) return;
      lock.unlock();
      std::exception_ptr thrown;
      try {
        task_();
      } catch (...) {
        thrown = std::current_exception();
      }
      lock.lock();
      thrown_ = thrown;
      busy_ = false;
      done_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::function<void()> task_;
  std::exception_ptr thrown_;
  bool busy_ = false, quit_ = false;
  std::thread thread_;
};

}  // namespace cubism::app
