// The frame-times sidecar: its line format and a strict reader that names the first bad line.
#include "capture/frame_times.hpp"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "capture/echo.hpp"

namespace cubism::capture {

namespace {

// How much of a bad line a message quotes.
constexpr std::size_t kShownLine = 40;

bool parse_integer(std::string_view text, std::int64_t& value) {
  if (text.empty() || text.front() == '+') return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size();
}

}  // namespace

std::filesystem::path frame_times_path(const std::filesystem::path& video) {
  std::filesystem::path path = video;
  path += ".frames";
  return path;
}

void append_frame_time(std::string& out, const FrameTime& time) {
  char line[48];  // two 20-character integers, a space and a newline
  const int n = std::snprintf(line, sizeof line, "%lld %lld\n", static_cast<long long>(time.index),
                              static_cast<long long>(time.time_ns));
  out.append(line, static_cast<std::size_t>(n));
}

FrameTimesReading read_frame_times(const std::filesystem::path& path) {
  FrameTimesReading reading;
  const std::string name = path.string();
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    reading.error = name + " cannot be read";
    return reading;
  }
  const std::string text((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  if (file.bad()) {
    reading.error = name + " cannot be read";
    return reading;
  }
  auto fail = [&](std::size_t number, const std::string& why) {
    reading.frames.clear();
    reading.error = name + " line " + std::to_string(number) + ": " + why;
    return reading;
  };

  std::size_t start = 0;
  std::size_t number = 0;
  while (start < text.size()) {
    ++number;
    const std::size_t newline = text.find('\n', start);
    const std::string_view line =
        std::string_view(text).substr(start, newline == std::string::npos ? std::string::npos : newline - start);
    start = newline == std::string::npos ? text.size() : newline + 1;
    // Every line the recorder writes ends in a newline, so one without it was cut short.
    if (newline == std::string::npos) return fail(number, "cut short (no newline), got " + quoted(line, kShownLine));
    if (number == 1) {
      if (line != kFrameTimesHeader)
        return fail(number, "expected the header \"" + std::string(kFrameTimesHeader) + "\", got " + quoted(line, kShownLine));
      continue;
    }
    const std::size_t space = line.find(' ');
    FrameTime time;
    if (space == std::string_view::npos || !parse_integer(line.substr(0, space), time.index) ||
        !parse_integer(line.substr(space + 1), time.time_ns))
      return fail(number, "expected \"INDEX TIMESTAMP_NS\" (two integers), got " + quoted(line, kShownLine));
    if (!reading.frames.empty() && time.index <= reading.frames.back().index)
      return fail(number, "index " + std::to_string(time.index) + " does not follow " +
                              std::to_string(reading.frames.back().index) + " (indices must increase)");
    if (!reading.frames.empty() && time.time_ns < reading.frames.back().time_ns)
      return fail(number, "timestamp " + std::to_string(time.time_ns) + " is earlier than the line before");
    reading.frames.push_back(time);
  }
  if (number == 0) return fail(1, "expected the header \"" + std::string(kFrameTimesHeader) + "\", the file is empty");
  return reading;
}

}  // namespace cubism::capture
