// The log through spdlog: one logger, its sinks stderr, the tap the
// performer's screen reads and (an installation's) a file rotated by size.
// One lock, g_mutex, around every line and every change: the sinks are
// spdlog's single-threaded ones, and lines never interleave.
#include "live/log.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <memory>
#include <mutex>

#include <spdlog/details/null_mutex.h>
#include <spdlog/logger.h>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/rotating_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>

namespace cubism::live {

namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::warning)};
std::mutex g_mutex;
constexpr const char* kPrefix[] = {"error: ", "warning: ", "", "debug: "};
constexpr spdlog::level::level_enum kLevel[] = {spdlog::level::err, spdlog::level::warn, spdlog::level::info,
                                                 spdlog::level::debug};
#define CUBISM_LOG_STAMP "%Y-%m-%d %H:%M:%S.%e"  // "2026-12-15 02:04:21.123", local time

// The tap: a ring of fixed lines, each message (with its level's prefix) cut to the width.
class RecentSink final : public spdlog::sinks::base_sink<spdlog::details::null_mutex> {
 public:
  RecentLog ring;
  std::size_t next = 0;

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    std::array<char, RecentLog::kWidth>& line = ring.lines[next];
    std::snprintf(line.data(), line.size(), "%.*s", static_cast<int>(msg.payload.size()), msg.payload.data());
    next = (next + 1) % RecentLog::kLines;
    ring.count = std::min(ring.count + 1, RecentLog::kLines);
    ++ring.written;
  }
  void flush_() override {}
};

// Everything below is guarded by g_mutex.
struct Log {
  std::shared_ptr<spdlog::sinks::stderr_sink_st> to_stderr = std::make_shared<spdlog::sinks::stderr_sink_st>();
  std::shared_ptr<RecentSink> recent = std::make_shared<RecentSink>();
  spdlog::logger logger{"cubism", {to_stderr, recent}};  // the file, when there is one, third
  std::string file_path;  // "" without a file
  std::uint64_t file_max_bytes = 0;
  int file_keep = 0;
  bool file_lost = false, line_failed = false;

  Log() {
    set_timestamps(false);
    logger.flush_on(spdlog::level::trace);  // every line on disk as it is logged
    logger.set_error_handler([this](const std::string&) { line_failed = true; });  // only the file throws
    apply_level();
  }
  void set_timestamps(bool on) { to_stderr->set_pattern(on ? CUBISM_LOG_STAMP " cubism: %v" : "cubism: %v"); }
  // stderr and the file get what the level lets through; the tap info whatever it is.
  void apply_level() {
    const spdlog::level::level_enum level = kLevel[g_level.load()];
    to_stderr->set_level(level);
    if (logger.sinks().size() > 2) logger.sinks()[2]->set_level(level);
    const spdlog::level::level_enum lowest = std::min(level, spdlog::level::info);
    recent->set_level(lowest);
    logger.set_level(lowest);
  }
  // A file rotated past max_bytes into path.1.ext .. path.keep.ext, its folder
  // made, appended to; null when it cannot be written.
  static std::shared_ptr<spdlog::sinks::sink> open_file(const std::string& path, std::uint64_t max_bytes, int keep) {
    try {
      auto file = std::make_shared<spdlog::sinks::rotating_file_sink_st>(
          path, std::max<std::uint64_t>(1, max_bytes), static_cast<std::size_t>(std::max(0, keep)));
      file->set_pattern(CUBISM_LOG_STAMP " %v");
      file->set_level(kLevel[g_level.load()]);
      return file;
    } catch (const spdlog::spdlog_ex&) {
      return nullptr;
    }
  }
  void drop_file() {
    if (logger.sinks().size() > 2) logger.sinks().pop_back();
  }
  // A file that fails (a full disk, a folder it may not write) is said once
  // on stderr, and opened again before each line until a line reaches it.
  void write(spdlog::level::level_enum level, const char* prefix, std::string_view message) {
    if (file_lost && logger.sinks().size() == 2)
      if (std::FILE* probe = std::fopen(file_path.c_str(), "a"); probe && std::fclose(probe) == 0)  // not spdlog's 50 ms of tries
        if (auto file = open_file(file_path, file_max_bytes, file_keep)) logger.sinks().push_back(std::move(file));
    line_failed = false;
    logger.log(level, "{}{}", prefix, message);
    if (!line_failed) {
      if (logger.sinks().size() > 2) file_lost = false;
      return;
    }
    drop_file();
    if (!file_lost)
      std::fprintf(stderr, "cubism: error: log file %s cannot be written (the log goes on on stderr, and the file is "
                   "tried again)\n", file_path.c_str());
    file_lost = true;
  }
};
Log& the_log() {
  static Log* log = new Log;  // never destroyed: a line logged while statics go is still written
  return *log;
}
}  // namespace

void set_log_level(LogLevel level) {
  std::lock_guard lock(g_mutex);
  g_level.store(static_cast<int>(level));
  the_log().apply_level();
}
LogLevel log_level() { return static_cast<LogLevel>(g_level.load()); }
void log_timestamps(bool on) {
  std::lock_guard lock(g_mutex);
  the_log().set_timestamps(on);
}

void log(LogLevel level, std::string_view message) {
  if (level > LogLevel::info && static_cast<int>(level) > g_level.load()) return;  // debug, not let through
  std::lock_guard lock(g_mutex);
  the_log().write(kLevel[static_cast<int>(level)], kPrefix[static_cast<int>(level)], message);
}

bool copy_recent_log(RecentLog& out) {
  std::lock_guard lock(g_mutex);
  const RecentSink& tap = *the_log().recent;
  if (out.written == tap.ring.written) return false;
  const std::size_t first = (tap.next + RecentLog::kLines - tap.ring.count) % RecentLog::kLines;
  for (std::size_t i = 0; i < tap.ring.count; ++i) out.lines[i] = tap.ring.lines[(first + i) % RecentLog::kLines];
  out.count = tap.ring.count;
  out.written = tap.ring.written;
  return true;
}

std::string log_to_file(const std::string& path, std::uint64_t max_bytes, int keep) {
  std::lock_guard lock(g_mutex);
  Log& log = the_log();
  if (path.empty()) {
    log.drop_file();
    log.file_path.clear();
    log.file_lost = false;
    return {};
  }
  auto file = Log::open_file(path, max_bytes, keep);
  if (!file) return "log file " + path + ": cannot be written";
  log.drop_file();
  log.logger.sinks().push_back(std::move(file));
  log.file_path = path;
  log.file_max_bytes = max_bytes;
  log.file_keep = keep;
  log.file_lost = false;
  return {};
}

}  // namespace cubism::live
