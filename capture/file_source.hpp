// FileSource: frames from a video file, demuxed and decoded by FFmpeg
// (libavformat, libavcodec) and converted to RGB24 by libswscale straight
// into pooled buffers.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "capture/frame_source.hpp"
#include "capture/frame_times.hpp"
#include "capture/pacer.hpp"

struct AVDictionary;  // FFmpeg's

namespace cubism::capture {

// What the tags of an InputRecorder recording say (input_recorder.hpp): its first frame's
// index and capture time, and its rate exactly (rate.num / rate.den frames a second).
struct RecordingTags {
  FrameTime first;
  TimeBase rate;
};

// open/next/close run on one thread (the source's capture thread); describe()
// may be read from any thread once open() has returned.
// After open(), the only allocations are FFmpeg's packets and pictures (from
// its own pools), pool growth while the receiver holds many frames, and the
// reopen of the file once per pass when looping.
// Damage in the middle of a file (packets the decoder refuses, reads the
// demuxer fails) is one warning (capture/source_log.hpp) naming the file and
// the frame, and the frames after it go on; damage at the end ends the input
// at the last good frame with that warning: `end`, not `error`.
// Frame::pts_ns is each picture's presentation time from the file's first
// (variable frame rates keep their times; each loop pass continues the last).
// describe() says where the video and the first audio stream are (index, time
// base) for whoever reads the audio; this source decodes only the video.
// A recording (InputRecorder) is replayed with its own times, and describe() says
// FrameTimes::recorded:
// - A file with the recording tags (input_recorder.hpp) and no sidecar: each picture's
//   index is CUBISM_FIRST_INDEX + round(pts seconds * fps) at the exact CUBISM_FPS, its
//   capture time CUBISM_FIRST_CAPTURE_NS + (index - first) / fps; describe().fps is that
//   rate, describe().times_file the video itself. A picture the decoder refuses leaves
//   its index out; the next keeps its own. Tags that are malformed are not used:
//   describe().warning names the tag and its value.
// - An older recording, with FILE.frames beside FILE (frame_times.hpp): frame k carries
//   the index and capture timestamp of line k. Frames past the end of the list continue
//   its last line at the video's rate. A sidecar that is malformed is not used:
//   describe().warning names the file and line.
// Unused times, and files that are not recordings, are numbered and stamped as for
// any other file. Each loop pass continues the last pass (indices and times keep
// increasing). Pacing follows the video's rate either way.
class FileSource final : public FrameSource {
 public:
  FileSource(std::string path, SourceOptions options);
  ~FileSource() override;

  // One-line errors name the file: it does not exist, is not a regular file, or
  // FFmpeg can neither open it nor decode its first frame.
  std::string open() override;
  // paced: the n-th frame delivered is due at (first call) + n / fps; waits at most `timeout`.
  // loop: at the end the file restarts at its frame 0 and Frame::index keeps counting.
  NextResult next(std::chrono::milliseconds timeout) override;
  void close() override;
  SourceInfo describe() const override;

 private:
  struct Decoder;  // FFmpeg state, kept out of this header (capture links FFmpeg privately)

  // Decodes the next picture into pending_, looping if asked.
  // Returns frame on success, else end or error (with `message`).
  NextStatus decode_next(std::string& message);
  // Reads FILE.frames if there is one, else the recording tags in `metadata` (an
  // AVDictionary) if there are some; sets recorded_ or tagged_, or info_.warning.
  void load_frame_times(double fps, const AVDictionary* metadata);
  // The recorded index and time of frame `position` of this pass (the sidecar's).
  FrameTime recorded_time(std::int64_t position) const;
  // The index and time of the picture with pts `pts` (the tags'); false when they would
  // be out of range.
  bool tagged_time(std::int64_t pts, FrameTime& time);

  std::string path_;
  SourceOptions options_;
  std::unique_ptr<Decoder> decoder_;
  FramePool pool_;
  Pacer pacer_;
  SourceInfo info_;
  std::shared_ptr<PixelBuffer> pending_;  // decoded, not yet handed over
  std::int64_t next_index_ = 0;  // frames delivered; also Frame::index when not recorded
  std::vector<FrameTime> recorded_;  // the sidecar's lines; empty: times come from the tags or the clock
  std::optional<RecordingTags> tagged_;  // a recording's tags, when it has no sidecar
  std::int64_t last_offset_ = -1;        // tagged: the last picture's index less the first's, this pass
  std::int64_t frame_ns_ = 40'000'000;  // one frame at the video's rate
  FrameTime pending_time_;              // recorded: the index and time of pending_
  FrameTime pass_offset_;               // recorded: added to every line in this loop pass
  std::int64_t decoded_this_pass_ = 0;
  std::int64_t pending_pts_ns_ = 0;  // pending_'s pts time
  std::int64_t last_pts_ns_ = 0;     // the last decoded picture's
  std::int64_t pass_pts_ns_ = 0;     // added to this loop pass's pts times
  bool warned_this_pass_ = false;    // damage in this pass was warned of
  bool ended_ = false;
};

}  // namespace cubism::capture
