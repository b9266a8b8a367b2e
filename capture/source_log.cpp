// The capture layer's log sink and FFmpeg's log callback into it.
#include "capture/source_log.hpp"

#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <string>

#include <opencv2/core/utils/logger.hpp>

extern "C" {
#include <libavutil/log.h>
}

namespace cubism::capture {

namespace {

std::atomic<SourceLogSink> g_sink{nullptr};

// FFmpeg's lines, one call per fragment: each is formatted with its context
// prefix ("[h264 @ 0x...]") and forwarded once it ends in a newline.
void ffmpeg_callback(void* context, int level, const char* format, va_list arguments) {
  const SourceLogSink sink = g_sink.load(std::memory_order_acquire);
  if (!sink || level > AV_LOG_VERBOSE) return;
  thread_local int print_prefix = 1;
  thread_local std::string pending;
  char line[1024];
  av_log_format_line2(context, level, format, arguments, line, sizeof line, &print_prefix);
  pending += line;
  if (pending.size() > 4096) pending.resize(4096);
  if (pending.empty() || pending.back() != '\n') return;
  while (!pending.empty() && (pending.back() == '\n' || pending.back() == '\r')) pending.pop_back();
  if (!pending.empty())
    sink(level <= AV_LOG_WARNING ? SourceLogLevel::info : SourceLogLevel::debug, "ffmpeg: " + pending);
  pending.clear();
}

}  // namespace

void set_source_log(SourceLogSink sink) {
  g_sink.store(sink, std::memory_order_release);
  if (sink) {
    av_log_set_level(AV_LOG_VERBOSE);
    av_log_set_callback(ffmpeg_callback);
  } else {
    av_log_set_level(AV_LOG_QUIET);
  }
}

void set_library_log_level(LibraryLogLevel level) {
  namespace logging = cv::utils::logging;
  logging::setLogLevel(level == LibraryLogLevel::info       ? logging::LOG_LEVEL_INFO
                       : level == LibraryLogLevel::warnings ? logging::LOG_LEVEL_WARNING
                                                            : logging::LOG_LEVEL_ERROR);
}

void source_log(SourceLogLevel level, std::string_view line) {
  if (const SourceLogSink sink = g_sink.load(std::memory_order_acquire)) {
    sink(level, line);
  } else if (level == SourceLogLevel::warning) {
    std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()), line.data());
  }
}

}  // namespace cubism::capture
