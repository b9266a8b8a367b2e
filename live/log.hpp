// The log: one line per message on stderr, filtered by level (-q, -v), and
// optionally also to a file, each line timestamped, rotated by size (an
// installation's log). Any thread may log; lines never interleave.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace cubism::live {

enum class LogLevel { error = 0, warning = 1, info = 2, debug = 3 };

void set_log_level(LogLevel level);
LogLevel log_level();
void log(LogLevel level, std::string_view message);

// From now on every line (of any level the log lets through) also goes to
// `path`, after a local timestamp ("2026-12-15 02:04:21.123"). When the file
// would pass `max_bytes` it becomes NAME.1.EXT for a path NAME.EXT (NAME.1 for
// one without an extension; NAME.1.EXT becomes NAME.2.EXT, ... up to
// NAME.`keep`.EXT, the oldest dropped) and a new file begins (spdlog's
// rotating file). "" or why the file cannot be written (nothing changes then).
// An empty path stops it. A file lost later (a full disk, its folder gone) is
// said once on stderr and tried again before each line.
std::string log_to_file(const std::string& path, std::uint64_t max_bytes, int keep);
// Timestamps on stderr's lines too (an unattended run's stderr is its record).
void log_timestamps(bool on);

// The last lines logged at info level or above (whatever -q or -v let
// through to stderr; debug lines when they are let through), with their
// level's prefix, each cut to kWidth - 1 bytes, for a performer's screen.
// Copying allocates nothing.
struct RecentLog {
  static constexpr std::size_t kLines = 24, kWidth = 160;
  std::array<std::array<char, kWidth>, kLines> lines{};  // oldest first, NUL-terminated
  std::size_t count = 0;
  std::uint64_t written = 0;  // lines logged since the start when copied
};
// Copies the recent lines into `out` when more were logged since out.written; false when none were.
bool copy_recent_log(RecentLog& out);

inline void log_error(std::string_view message) { log(LogLevel::error, message); }
inline void log_warning(std::string_view message) { log(LogLevel::warning, message); }
inline void log_info(std::string_view message) { log(LogLevel::info, message); }
inline void log_debug(std::string_view message) { log(LogLevel::debug, message); }

}  // namespace cubism::live
