// The log's level and its one lock.
#include "live/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace cubism::live {

namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::warning)};
std::mutex g_mutex;
constexpr const char* kPrefix[] = {"error: ", "warning: ", "", "debug: "};
}  // namespace

void set_log_level(LogLevel level) { g_level.store(static_cast<int>(level)); }
LogLevel log_level() { return static_cast<LogLevel>(g_level.load()); }

void log(LogLevel level, std::string_view message) {
  if (static_cast<int>(level) > g_level.load()) return;
  std::lock_guard lock(g_mutex);
  std::fprintf(stderr, "cubism: %s%.*s\n", kPrefix[static_cast<int>(level)], static_cast<int>(message.size()),
               message.data());
}

}  // namespace cubism::live
