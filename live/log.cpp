// The log's level, its one lock, and its file.
#include "live/log.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <mutex>

namespace cubism::live {

namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::warning)};
std::atomic<bool> g_timestamps{false};
std::mutex g_mutex;
constexpr const char* kPrefix[] = {"error: ", "warning: ", "", "debug: "};

// The log file (guarded by g_mutex).
struct LogFile {
  std::FILE* file = nullptr;
  std::string path;
  std::uint64_t size = 0, max_bytes = 0;
  int keep = 0;

  void close() {
    if (file) std::fclose(file);
    file = nullptr;
  }
  // path -> path.1 -> ... -> path.keep; a new, empty path.
  void rotate() {
    close();
    std::error_code ec;
    for (int k = keep; k >= 1; --k) {
      const std::string from = k == 1 ? path : path + "." + std::to_string(k - 1);
      std::filesystem::rename(from, path + "." + std::to_string(k), ec);
    }
    file = std::fopen(path.c_str(), "w");
    size = 0;
    if (!file) said_lost = false;  // reopen() says it once
  }
  // After a failed rotation: a new file, when it can be made again.
  void reopen() {
    file = std::fopen(path.c_str(), "a");
    if (file) {
      said_lost = false;
      std::error_code ec;
      const auto bytes = std::filesystem::file_size(path, ec);
      size = ec ? 0 : bytes;
    } else if (!said_lost) {
      std::fprintf(stderr, "cubism: error: log file %s cannot be written (the log goes on on stderr, and the file is "
                   "tried again)\n", path.c_str());
      said_lost = true;
    }
  }
  bool said_lost = false;
};
LogFile g_file;

// The tap the performer's screen reads (guarded by g_mutex): a ring of fixed lines.
RecentLog g_recent;
std::size_t g_recent_next = 0;

void keep_recent(const char* prefix, std::string_view message) {
  std::array<char, RecentLog::kWidth>& line = g_recent.lines[g_recent_next];
  std::snprintf(line.data(), line.size(), "%s%.*s", prefix, static_cast<int>(std::min<std::size_t>(message.size(), line.size())),
                message.data());
  g_recent_next = (g_recent_next + 1) % RecentLog::kLines;
  g_recent.count = std::min(g_recent.count + 1, RecentLog::kLines);
  ++g_recent.written;
}

// "2026-12-15 02:04:21.123", local time.
void timestamp(char (&out)[32]) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const int millis = static_cast<int>(
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm local{};
  localtime_r(&seconds, &local);
  const std::size_t n = std::strftime(out, sizeof out, "%Y-%m-%d %H:%M:%S", &local);
  std::snprintf(out + n, sizeof out - n, ".%03d", millis);
}
}  // namespace

void set_log_level(LogLevel level) { g_level.store(static_cast<int>(level)); }
LogLevel log_level() { return static_cast<LogLevel>(g_level.load()); }
void log_timestamps(bool on) { g_timestamps.store(on); }

void log(LogLevel level, std::string_view message) {
  if (static_cast<int>(level) > g_level.load()) {
    if (level > LogLevel::info) return;
    std::lock_guard lock(g_mutex);  // the performer's screen shows info whatever stderr shows
    keep_recent(kPrefix[static_cast<int>(level)], message);
    return;
  }
  std::lock_guard lock(g_mutex);
  char stamp[32] = "";
  if (g_timestamps.load() || g_file.file) timestamp(stamp);
  const char* prefix = kPrefix[static_cast<int>(level)];
  const int length = static_cast<int>(message.size());
  if (g_timestamps.load()) std::fprintf(stderr, "%s cubism: %s%.*s\n", stamp, prefix, length, message.data());
  else std::fprintf(stderr, "cubism: %s%.*s\n", prefix, length, message.data());
  keep_recent(prefix, message);
  if (!g_file.file) return;
  const std::uint64_t line_bytes = std::char_traits<char>::length(stamp) + 1 + std::char_traits<char>::length(prefix) +
                                   message.size() + 1;
  if (g_file.file && g_file.size > 0 && g_file.size + line_bytes > g_file.max_bytes) g_file.rotate();
  if (!g_file.file && !g_file.path.empty()) g_file.reopen();  // a full disk or a folder gone: tried each line
  if (!g_file.file) return;  // stderr goes on
  std::fprintf(g_file.file, "%s %s%.*s\n", stamp, prefix, length, message.data());
  std::fflush(g_file.file);
  g_file.size += line_bytes;
}

bool copy_recent_log(RecentLog& out) {
  std::lock_guard lock(g_mutex);
  if (out.written == g_recent.written) return false;
  const std::size_t first = (g_recent_next + RecentLog::kLines - g_recent.count) % RecentLog::kLines;
  for (std::size_t i = 0; i < g_recent.count; ++i) out.lines[i] = g_recent.lines[(first + i) % RecentLog::kLines];
  out.count = g_recent.count;
  out.written = g_recent.written;
  return true;
}

std::string log_to_file(const std::string& path, std::uint64_t max_bytes, int keep) {
  std::lock_guard lock(g_mutex);
  if (path.empty()) {
    g_file.close();
    g_file.path.clear();
    return {};
  }
  std::error_code ec;
  if (const std::filesystem::path parent = std::filesystem::path(path).parent_path(); !parent.empty())
    std::filesystem::create_directories(parent, ec);
  std::FILE* file = std::fopen(path.c_str(), "a");
  if (!file) return "log file " + path + ": cannot be written";
  g_file.close();
  g_file.file = file;
  g_file.path = path;
  g_file.max_bytes = max_bytes;
  g_file.keep = keep;
  const auto size = std::filesystem::file_size(path, ec);
  g_file.size = ec ? 0 : size;
  return {};
}

}  // namespace cubism::live
