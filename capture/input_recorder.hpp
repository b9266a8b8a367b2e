// InputRecorder: writes the frames that entered the cube, losslessly (FFV1 in
// Matroska), with their capture indices and timestamps in a sidecar (frame_times.hpp),
// so that FileSource can replay a performance exactly.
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
  std::int64_t written = 0;  // frames encoded and listed in the sidecar
  std::int64_t dropped = 0;  // frames that found the queue full: missing from the recording
};

// Files, for a recording to FILE.mkv:
//   while recording  FILE.mkv.partial.mkv and FILE.mkv.partial.mkv.frames (a pair FileSource
//                    can play as it is, so what a crash leaves is usable; the sidecar is
//                    flushed in whole lines at least every half second);
//   after finish()   FILE.mkv and FILE.mkv.frames, renamed into place (sidecar first, so
//                    the final video name appears last); an earlier recording there is replaced;
//   after abort()    nothing new: the partial files are removed, FILE.mkv is left as it was.
// Threads: open, write, finish, abort and take_warning are called from one thread (the
// frame loop's); stats() from any. An encoder thread of its own does the encoding and
// file writing, so write() never waits for the encoder: it hands over a reference to the
// frame's pixels (no copy) through a bounded queue. While queued, a frame keeps its pool
// buffer, so a source's FramePool may grow by up to the queue's capacity, once.
// Pixels are bit exact: RGB8 in, the same RGB8 out of FileSource.
class InputRecorder {
 public:
  static constexpr std::size_t kDefaultQueue = 8;  // about a third of a second at 25 fps

  explicit InputRecorder(std::size_t queue_capacity = kDefaultQueue);
  ~InputRecorder();  // aborts a recording that was not finished
  InputRecorder(const InputRecorder&) = delete;
  InputRecorder& operator=(const InputRecorder&) = delete;

  // Starts a recording of width x height frames at `fps` (the rate the video file
  // declares; the sidecar holds the real timestamps). `path` must end in ".mkv"; width
  // and height must be even (OpenCV's FFmpeg path crops odd sizes, in and out).
  // Returns an empty string, or one line naming the file and what is wrong.
  std::string open(const std::filesystem::path& path, int width, int height, double fps);

  // Queues `frame` for the encoder thread; never blocks on it. A frame that finds the
  // queue full is dropped from the recording and counted (stats().dropped), which is not
  // an error: see take_warning(). Returns an error (one line) only when the recording
  // cannot go on: not open, a frame of another size, or the encoder thread failed.
  std::string write(const Frame& frame);

  // Writes what is queued, closes both files and renames them into place. Blocks until
  // the encoder thread is done. On an error the partial files are left for inspection
  // and the message names them.
  std::string finish();

  // Stops at once, discards the queue and removes the partial files. Safe when not open.
  void abort();

  bool is_open() const { return open_; }
  RecorderStats stats() const;
  // The one line to log after the first dropped frame of this recording, once; empty
  // otherwise. Polled by the caller: capture does not log.
  std::string take_warning();

  const std::filesystem::path& path() const { return path_; }

 private:
  struct Encoder;  // OpenCV state, kept out of this header (capture links OpenCV privately)

  void run_encoder();  // the encoder thread
  // Writes the sidecar lines gathered so far; false (and failure_ set) on an I/O error.
  bool flush_lines();
  void fail(std::string why);  // encoder thread: records why and stops taking frames
  void stop_thread(bool drain);
  void remove_partials();

  std::filesystem::path path_;
  std::filesystem::path partial_;
  std::filesystem::path partial_frames_;
  int width_ = 0;
  int height_ = 0;
  bool open_ = false;
  std::string warning_;
  bool warned_ = false;

  std::unique_ptr<Encoder> encoder_;  // touched only by the encoder thread while it runs
  int frames_fd_ = -1;                // the partial sidecar; encoder thread while it runs
  std::string lines_;                 // sidecar lines not yet written; encoder thread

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
