// The mapping file's watcher. See mapping_watch.hpp.
#include "render/mapping_watch.hpp"

#include <system_error>
#include <utility>

#include "live/log.hpp"

namespace cubism::render {

MappingWatch::MappingWatch(std::filesystem::path file, std::string what, std::filesystem::file_time_type seen,
                           int tessellation, std::chrono::milliseconds period)
    : file_(std::move(file)), what_(std::move(what)), tessellation_(tessellation), period_(period), seen_(seen),
      thread_([this] { run(); }) {}

MappingWatch::~MappingWatch() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::unique_ptr<PreparedMapping> MappingWatch::take() {
  if (!ready_.load(std::memory_order_acquire)) return nullptr;
  std::lock_guard lock(mutex_);
  ready_.store(false, std::memory_order_relaxed);
  return std::move(made_);
}

void MappingWatch::retire(std::unique_ptr<PreparedMapping> done) {
  if (!done) return;
  std::unique_ptr<PreparedMapping> older;  // (a retired one the watcher has not freed yet: freed here, rarely)
  std::lock_guard lock(mutex_);
  older = std::exchange(retired_, std::move(done));
}

void MappingWatch::run() {
  std::unique_lock lock(mutex_);
  while (!quit_) {
    std::unique_ptr<PreparedMapping> dead = std::move(retired_);
    lock.unlock();
    dead.reset();
    std::unique_ptr<PreparedMapping> read = look();
    lock.lock();
    if (read) {
      dead = std::exchange(made_, std::move(read));  // only the newest counts
      ready_.store(true, std::memory_order_release);
    }
    looks_.fetch_add(1, std::memory_order_acq_rel);
    lock.unlock();
    dead.reset();
    lock.lock();
    wake_.wait_for(lock, period_, [&] { return quit_; });
  }
}

std::unique_ptr<PreparedMapping> MappingWatch::look() {
  std::error_code error;
  const std::filesystem::file_time_type written = std::filesystem::last_write_time(file_, error);
  if (error || written == seen_) {
    changed_.reset();
    return nullptr;
  }
  if (changed_ != written) {  // changed since the last look: read when it holds still
    changed_ = written;
    return nullptr;
  }
  changed_.reset();
  seen_ = written;
  auto read = std::make_unique<PreparedMapping>();
  if (std::string failed = read_mapping(file_, read->mapping); !failed.empty()) {
    live::log_error(what_ + " " + failed + " (the last good mapping stays)");
    return nullptr;
  }
  read->grid = make_mapping_grid(read->mapping.mesh, tessellation_);
  live::log_info(what_ + " " + file_.string() + ": read again");
  return read;
}

}  // namespace cubism::render
