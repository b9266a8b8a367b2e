// Where capture's messages go: what a source says about a frame in the middle
// of a run (a damaged stretch of a file) and FFmpeg's own log. Capture sits
// below the log (live/log.hpp), so the program installs a sink that forwards
// to it; without one, warnings go to stderr and FFmpeg's log nowhere.
#pragma once

#include <string_view>

namespace cubism::capture {

enum class SourceLogLevel { warning, info, debug };

// `line` has no newline. Any thread may call; the sink must be thread-safe.
using SourceLogSink = void (*)(SourceLogLevel level, std::string_view line);

// Installs `sink` (nullptr: the default above) and routes FFmpeg's log
// through it: FFmpeg's errors and warnings as info (shown at -v), the rest
// as debug (-vv); FFmpeg's own level filter lets everything through to it.
void set_source_log(SourceLogSink sink);

// What OpenCV, which writes to stderr itself (no sink can be given it),
// lets through: its errors only (the program's -q and default), its
// warnings too (-v), or its info too (-vv).
enum class LibraryLogLevel { errors, warnings, info };
void set_library_log_level(LibraryLogLevel level);

void source_log(SourceLogLevel level, std::string_view line);
inline void source_warning(std::string_view line) { source_log(SourceLogLevel::warning, line); }

}  // namespace cubism::capture
