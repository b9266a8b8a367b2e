// One interface for every place frames come from: files, synthetic scenes,
// later cameras. A source never throws across a frame boundary: failures come
// back as values that the engine reacts to.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "capture/frame.hpp"

namespace cubism::capture {

enum class NextStatus { frame, end, timeout, error };

struct NextResult {
  NextStatus status = NextStatus::error;
  Frame frame;          // set when status == frame
  std::string message;  // set when status == error
};

enum class FrameTimes {
  clock,     // numbered 0, 1, ... as delivered, stamped with this run's steady clock
  recorded,  // the indices and capture timestamps of a recording (capture/input_recorder.hpp, frame_times.hpp)
};

// A stream's time base: num / den seconds a tick.
struct TimeBase {
  int num = 0;
  int den = 1;
};

// The audio stream a file holds, for whoever plays or analyses it (no source decodes it yet).
struct AudioStreamInfo {
  int index = -1;  // the container's stream index; -1: no audio
  TimeBase time_base;
  int sample_rate = 0;
  int channels = 0;
  std::string codec;  // FFmpeg's name ("aac")
};

struct SourceInfo {
  std::string uri;
  int width = 0;
  int height = 0;
  double fps = 25.0;
  std::int64_t frame_count = -1;  // -1 when unknown or endless
  // Where Frame::index and Frame::capture_time_ns come from.
  FrameTimes times = FrameTimes::clock;
  std::string times_file;  // recorded: the file they come from (the sidecar, or the video with its tags)
  // One line for the log about something open() worked around (a malformed sidecar or tag, say);
  // empty when there is nothing to say. The source works either way.
  std::string warning;
  // Files: the container's video stream and its time base, and its audio.
  int video_stream = -1;
  TimeBase video_time_base;
  AudioStreamInfo audio;
};

// What a camera is asked for (`--camera-size`, `--camera-fps`, `--wait-camera`) and how it is recovered.
struct CameraRequest {
  int width = 1280;
  int height = 720;
  double fps = 30.0;
  bool wait = false;          // a camera not there at start is waited for (else: an error)
  int stall_ms = 2000;        // no frame for this long: the camera is lost
  int first_retry_ms = 250;   // back-off between reopen attempts, doubling ...
  int max_retry_ms = 4000;    // ... up to this
};

// A camera's picture controls, as the `camera.*` parameters set them.
// Manual values are fractions of the control's own range (white balance in
// kelvin); each applies only while its automatic partner is off.
struct CameraControls {
  bool auto_exposure = true;
  double exposure = 0.5;  // 0..1 of the camera's exposure range
  double gain = 0.5;      // 0..1 of its gain range (with manual exposure)
  bool auto_white_balance = true;
  double white_balance = 4600.0;  // kelvin
  bool auto_focus = true;
  double focus = 0.0;  // 0..1 of its focus range (0: far, as uvcvideo counts)
  bool operator==(const CameraControls&) const = default;
};

// How a source is driven.
struct SourceOptions {
  bool paced = false;  // true: deliver at the source's own rate (live); false: as fast as possible (render)
  bool loop = false;   // true: restart at the end instead of ending (live only; never in render)
  CameraRequest camera;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  // Opens the source; returns an empty string on success, else one line naming what is wrong.
  virtual std::string open() = 0;
  // The next frame, waiting at most `timeout`. Frames are numbered 0, 1, ... across loops,
  // except where describe().times is FrameTimes::recorded (increasing, maybe with gaps).
  virtual NextResult next(std::chrono::milliseconds timeout) = 0;
  virtual void close() = 0;
  // Valid after a successful open().
  virtual SourceInfo describe() const = 0;
  // Cameras: how many times it was lost and recovered (or is being recovered) so far.
  virtual std::int64_t outages() const { return 0; }
  // Cameras, on the thread that calls next(): set the picture controls the
  // camera has (the others are skipped), and again after every reconnect.
  virtual void apply_controls(const CameraControls&) {}
};

// Makes the source an input URI names (docs/architecture.md, "Names"):
//   a file path (anything FFmpeg decodes), or
//   synth:ball | synth:pan | synth:index | synth:halves, with optional ?size=WxH&fps=F&frames=N
//     (defaults 320x240, 25 fps, endless), or
//   v4l2:/dev/videoN | v4l2:BY-ID-NAME | v4l2:CARD, or libcamera:ID | libcamera:INDEX (cameras).
// Returns nullptr and sets `error` when the URI is malformed or names an unknown scheme.
std::unique_ptr<FrameSource> make_source(const std::string& uri, const SourceOptions& options, std::string& error);

}  // namespace cubism::capture
