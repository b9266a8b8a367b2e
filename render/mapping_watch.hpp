// A mapping file watched off the GL thread (`--mapping`, an installation's
// [output] mapping): a thread of its own looks at the file's modification
// time a few times a second and, when it changed, reads and parses it and
// makes the pass's grid (make_mapping_grid) once the time has held still
// for a look (an editor that truncates and then writes is not caught with
// an empty file, which would be a valid mapping); the frame loop take()s the
// result at a frame boundary, at the cost of one atomic load while nothing
// changed (so a steady frame allocates nothing and never touches the file).
// A broken edit is said once, in one line, by the watcher (`what` names the
// file: "--mapping", "output.mapping"), and nothing is handed over: the last
// good mapping stays. Destroying the watch stops and joins its thread.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "render/mapping.hpp"

namespace cubism::render {

// What the watcher hands over: the mapping read and its grid, made at the pass's tessellation.
struct PreparedMapping {
  Mapping mapping;
  MappingGrid grid;
};

class MappingWatch {
 public:
  // Watches `file`, whose version in force was written at `seen`.
  MappingWatch(std::filesystem::path file, std::string what, std::filesystem::file_time_type seen, int tessellation,
               std::chrono::milliseconds period = std::chrono::milliseconds(250));
  ~MappingWatch();
  MappingWatch(const MappingWatch&) = delete;
  MappingWatch& operator=(const MappingWatch&) = delete;

  // Frame loop: the mapping read since the last call, or null (one atomic
  // load). Only the newest counts: one read twice before a take is taken once.
  std::unique_ptr<PreparedMapping> take();
  // Frame loop: a mapping done with (the one take() replaced), destroyed on the watcher's thread.
  void retire(std::unique_ptr<PreparedMapping> done);
  // The watcher's completed looks at the file (tests wait on it).
  std::uint64_t looks() const { return looks_.load(std::memory_order_acquire); }

 private:
  void run();
  // The watcher's thread: the file read again if its time changed; null if not, or if it is broken (said).
  std::unique_ptr<PreparedMapping> look();

  const std::filesystem::path file_;
  const std::string what_;
  const int tessellation_;
  const std::chrono::milliseconds period_;
  std::filesystem::file_time_type seen_;  // the watcher's thread: the version in force
  std::optional<std::filesystem::file_time_type> changed_;  // the watcher's thread: a new time, read if it holds
  std::mutex mutex_;
  std::condition_variable wake_;
  bool quit_ = false;
  std::unique_ptr<PreparedMapping> made_, retired_;  // under mutex_
  std::atomic<bool> ready_{false};
  std::atomic<std::uint64_t> looks_{0};
  std::thread thread_;  // last: started once the rest is made
};

}  // namespace cubism::render
