// The frame-times sidecar of an older input recording: FILE.mkv.frames beside FILE.mkv,
// holding each recorded frame's capture index and timestamp, in the video's frame order.
// InputRecorder wrote it until the indices and times went into the video itself (its
// pts and tags: input_recorder.hpp); FileSource still reads it back on playback, in
// preference to the tags, so those recordings replay as they did.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace cubism::capture {

// Format: plain text, '\n' after every line. Line 1 is exactly kFrameTimesHeader;
// then one line per video frame, "INDEX TIMESTAMP_NS": two decimal integers, one
// space, Frame::index and Frame::capture_time_ns. Indices strictly increase (gaps are
// frames that never entered the cube); timestamps never decrease.
inline constexpr std::string_view kFrameTimesHeader = "cubism-frames 1: index capture_time_ns";

struct FrameTime {
  std::int64_t index = 0;
  std::int64_t time_ns = 0;
};

// FILE.mkv -> FILE.mkv.frames
std::filesystem::path frame_times_path(const std::filesystem::path& video);

// Appends one frame line to `out` (what the recorder wrote; tests make older recordings
// with it). Allocation-free once `out` has the capacity.
void append_frame_time(std::string& out, const FrameTime& time);

struct FrameTimesReading {
  std::vector<FrameTime> frames;
  // Empty when the file is well formed; else one line: the file, the line number,
  // what was expected there and (shortened) what it holds. `frames` is then empty.
  std::string error;
};

// Reads a sidecar. The caller checks that it exists; a file that cannot be read is an error.
FrameTimesReading read_frame_times(const std::filesystem::path& path);

}  // namespace cubism::capture
