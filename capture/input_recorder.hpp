// InputRecorder: writes the frames that entered the cube, losslessly (FFV1 in
// Matroska, through libavcodec and libavformat), so that FileSource can replay a
// performance exactly: the same pixels, the same Frame::index, and capture times
// at the recording's nominal rate.
//
// The times are in the file itself. Each frame's pts is its Frame::index less the
// first recorded frame's, in a time base of 1/fps (fps as a rational, av_d2q): a gap
// in the pts is a frame the cube did not take. The format's tags say the rest:
//   CUBISM_RECORDING=1, CUBISM_FIRST_INDEX=<the first frame's index>,
//   CUBISM_FIRST_CAPTURE_NS=<its capture time>, CUBISM_FPS=<NUM/DEN, the rate exactly>.
// On replay, index = first + round(pts_seconds * fps) and capture time = first capture
// time + (index - first) / fps. Why not each frame's own capture time as its pts:
// Matroska keeps milliseconds, so jittered capture times could not give the indices
// back exactly, and a replay must give back exactly the indices recorded (a gap is a
// frame the cube did not take); indices at a nominal rate survive the milliseconds (half
// a millisecond is under half a frame up to 1000 fps). The capture times' jitter is what
// is not kept.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame.hpp"

namespace cubism::capture {

struct RecorderStats {
  std::int64_t queued = 0;   // frames write() accepted
  std::int64_t written = 0;  // frames encoded and handed to the file
  std::int64_t dropped = 0;  // frames that found the queue full: missing from the recording
};

// The format tags of a recording (see above).
inline constexpr const char* kRecordingTag = "CUBISM_RECORDING";
inline constexpr const char* kFirstIndexTag = "CUBISM_FIRST_INDEX";
inline constexpr const char* kFirstCaptureTag = "CUBISM_FIRST_CAPTURE_NS";
inline constexpr const char* kFpsTag = "CUBISM_FPS";

// Files, for a recording to FILE.mkv:
//   while recording  FILE.mkv.partial.mkv, which FileSource can play as it is (every
//                    frame reaches the file as it is encoded, after the header with the
//                    tags), so what a crash leaves is usable;
//   after finish()   FILE.mkv, the partial renamed into place; an earlier regular file
//                    there is replaced (as a shell's `>` does). A symlink records into its
//                    target; a folder, a device or anything else there is refused at open;
//   after abort()    nothing new: the partial is removed, FILE.mkv is left as it was;
//   after a failure  the partial is left for inspection, named in the message.
// A FILE.mkv.partial.mkv that is already there (another recording in progress, or what
// an interrupted one left) is never removed or written over: open() refuses it.
// Threads: open, write, finish, abort, failed and take_warning are called from one
// thread (the frame loop's or the analysis'); stats() from any. An encoder thread of its
// own does the encoding and file writing, so write() never waits for the encoder: it
// hands over a reference to the frame's pixels (no copy) through a bounded queue. While
// queued, a frame keeps its pool buffer, so a source's FramePool may grow by up to the
// queue's capacity, once.
// Pixels are bit exact: RGB8 in, the same RGB8 out of FileSource (FFV1 stores them as
// BGR0, which its reversible colour transform keeps losslessly). Any size is recorded,
// odd ones too.
class InputRecorder {
 public:
  static constexpr std::size_t kDefaultQueue = 8;  // about a third of a second at 25 fps

  explicit InputRecorder(std::size_t queue_capacity = kDefaultQueue);
  ~InputRecorder();  // aborts a recording that was not finished
  InputRecorder(const InputRecorder&) = delete;
  InputRecorder& operator=(const InputRecorder&) = delete;

  // Starts a recording of width x height frames at `fps`, the recording's nominal rate
  // (its time base, and the rate capture times are recovered at), 0.001..1000. `path`
  // must end in ".mkv". Returns an empty string, or one line naming the file and what is wrong;
  // nothing is left behind then.
  std::string open(const std::filesystem::path& path, int width, int height, double fps);

  // Queues `frame` for the encoder thread; never blocks on it. A frame that finds the
  // queue full is dropped from the recording and counted (stats().dropped), which is not
  // an error: see take_warning(). Returns an error (one line) only when the recording
  // cannot go on: not open, a frame of another size, an index that does not follow the
  // last one's, or the encoder thread failed (a write error: the file, the reason, and
  // where what was written is left; the recording is closed and stopped, once and for all).
  std::string write(const Frame& frame);

  // Writes what is queued, closes the file and renames it into place. Blocks until the
  // encoder thread is done. Returns "" or one line. A failure that write() has already
  // returned is not returned again (it was said once; failed() tells it); one that
  // write() never returned (it came with the last frames, or while finishing) is.
  std::string finish();

  // Stops at once, discards the queue and removes the partial file. Safe when not open.
  void abort();

  bool is_open() const { return open_; }
  // True once a failure stopped this recording (until the next open()).
  bool failed() const;
  RecorderStats stats() const;
  // The one line to log after the first dropped frame of this recording, once; empty
  // otherwise. Polled by the caller: capture does not log.
  std::string take_warning();

  const std::filesystem::path& path() const { return path_; }

 private:
  struct Encoder;  // FFmpeg state, kept out of this header (capture links FFmpeg privately)

  void run_encoder();  // the encoder thread
  // Encoder thread: records why, closes the file as far as it can still be closed, gives
  // the queued frames back and stops taking frames.
  void fail(std::string why);
  std::string failure_line() const;  // the failure, as write() and finish() say it
  void stop_thread(bool drain);

  std::filesystem::path path_;     // as asked
  std::filesystem::path final_;    // where the recording goes: path_, its symlinks followed
  std::filesystem::path partial_;  // final_ + ".partial.mkv", created by open()
  int width_ = 0;
  int height_ = 0;
  bool open_ = false;
  bool partial_ours_ = false;  // partial_ was created by this recording (so it may be removed)
  std::string warning_;
  bool warned_ = false;
  bool failure_said_ = false;           // write() returned the failure
  bool first_ = false;                  // a frame was queued: the two below are set
  std::int64_t first_index_ = 0;        // the first frame queued's index
  std::int64_t last_index_ = 0;         // the last frame queued's

  std::unique_ptr<Encoder> encoder_;  // touched only by the encoder thread while it runs

  // The queue: a ring of frame references, guarded by mutex_.
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<Frame> ring_;
  std::size_t head_ = 0;  // next to encode
  std::size_t count_ = 0;
  bool stopping_ = false;  // finish(): encode what is queued, then end
  bool aborting_ = false;  // abort(): end now
  bool failed_ = false;
  std::string failure_;
  std::thread thread_;

  std::atomic<std::int64_t> queued_ = 0;
  std::atomic<std::int64_t> written_ = 0;
  std::atomic<std::int64_t> dropped_ = 0;
};

}  // namespace cubism::capture
