// FileSource: frames from a video file, decoded by FFmpeg through OpenCV
// (CAP_FFMPEG) and converted to RGB in pooled buffers.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.hpp"
#include "capture/frame_times.hpp"
#include "capture/pacer.hpp"

namespace cubism::capture {

// open/next/close run on one thread (the source's capture thread); describe()
// may be read from any thread once open() has returned.
// After open(), the only allocations are OpenCV's decode image (reused from
// frame to frame), pool growth while the receiver holds many frames, and the
// reopen of the file once per pass when looping.
// A file that stops decoding early (truncated, damaged tail) ends cleanly at the
// last good frame: `end`, not `error`.
// A recording (InputRecorder) is replayed with its own times: when FILE.frames lies
// beside FILE (frame_times.hpp), frame k carries the index and capture timestamp of
// line k, and describe() says FrameTimes::recorded. Frames past the end of the list
// continue its last line at the video's rate; each loop pass continues the last pass
// (indices and times keep increasing). A sidecar that is malformed is not used:
// describe().warning names the file and line, and frames are numbered and stamped
// as for any other file. Pacing follows the video's rate either way.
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
  struct Decoder;  // OpenCV state, kept out of this header (capture links OpenCV privately)

  // Decodes the next picture into pending_, looping if asked.
  // Returns frame on success, else end or error (with `message`).
  NextStatus decode_next(std::string& message);
  // Reads FILE.frames if there is one; sets recorded_ or info_.warning.
  void load_frame_times(double fps);
  // The recorded index and time of frame `position` of this pass.
  FrameTime recorded_time(std::int64_t position) const;

  std::string path_;
  SourceOptions options_;
  std::unique_ptr<Decoder> decoder_;
  FramePool pool_;
  Pacer pacer_;
  SourceInfo info_;
  std::shared_ptr<PixelBuffer> pending_;  // decoded, not yet handed over
  std::int64_t next_index_ = 0;  // frames delivered; also Frame::index when not recorded
  std::vector<FrameTime> recorded_;  // the sidecar's lines; empty: times come from the clock
  std::int64_t frame_ns_ = 40'000'000;  // one frame at the video's rate
  FrameTime pending_time_;              // recorded: the index and time of pending_
  FrameTime pass_offset_;               // recorded: added to every line in this loop pass
  std::int64_t decoded_this_pass_ = 0;
  bool ended_ = false;
};

}  // namespace cubism::capture
