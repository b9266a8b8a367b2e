// The one frame loop. A frame is a fixed sequence of named steps, run by
// run_frames(); a driver says only what differs between `live` and
// `render`: its clock, its window and what it presents to. An installation
// drives the scenes of its playlist through the same Scene steps, the same
// FramePacer and the same outputs (installation.cpp).
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>

#include "app/failure.hpp"
#include "app/scene.hpp"
#include "live/video_cube.hpp"

namespace cubism::app {

// Paces a loop at the output rate: each frame waits for its deadline. A
// frame that began more than half a period late missed its deadline; after
// a long stall the deadlines start again from now (no burst of frames to
// catch up).
class FramePacer {
 public:
  explicit FramePacer(double fps);
  // Waits for this frame's deadline. Returns the seconds since the previous frame began.
  double wait();
  std::int64_t missed() const { return missed_; }
  std::chrono::steady_clock::duration period() const { return period_; }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::duration period_;
  Clock::time_point next_, previous_;
  std::int64_t missed_ = 0;
};

// Whether a frame t lies on or next to (floor(t), ceil(t)) stands in for
// one the source skipped (live::CubeSlot::stands_in).
inline bool near_stand_in(const live::VideoCube& cube, double t) {
  const auto below = static_cast<std::int64_t>(std::floor(t));
  return cube.stands_in(below) || (static_cast<double>(below) != t && cube.stands_in(below + 1));
}

// What frame k shows.
struct FrameTime {
  enum class Kind {
    show,  // the cube at t
    wait,  // nothing yet (live: the look-ahead fills); the outputs hold
    end,   // the show is over
  };
  Kind kind = Kind::end;
  double t = 0.0;
  std::int64_t now_ns = 0;  // the clock the fades, LFOs and the tempo run on for this frame
  double beats = 0.0;       // the tempo's beats at now_ns
  // The newest analysed frame t was chosen by: frames are uploaded no further.
  std::int64_t newest = std::numeric_limits<std::int64_t>::max();
};

// What differs between live and render. Every call on the GL thread.
class ShowDriver {
 public:
  virtual ~ShowDriver() = default;
  // Before frame k: a window's keys and panel, the pacing, what is checked
  // a few times a second. False: stop before this frame.
  virtual bool before_frame(std::int64_t k) = 0;
  // The time frame k shows (render: its input frames ingested first); its frames are uploaded next.
  virtual FrameTime time_of(std::int64_t k) = 0;
  // A frame with nothing to show yet: the outputs hold.
  virtual void waiting() {}
  // The frame's actions, once its controls were applied (live: the freeze; a toggle's outcome to Controls::freeze_toggled).
  virtual void take_actions(const FrameActions& /*actions*/) {}
  // Between the frame's beginning and its slicing (live: the outage still, a freeze's release).
  virtual void before_slice(const FrameTime& /*time*/) {}
  // Once sliced, before drawing (render: the next ingest starts, overlapping the draw).
  virtual void sliced(std::int64_t /*k*/, const FrameTime& /*time*/) {}
  // The picture to the outputs. A failure: render stops with it; live says it and goes on.
  virtual Failure present(std::int64_t k, const FrameTime& time) = 0;
  // After frame k was presented. False: stop after it.
  virtual bool presented(std::int64_t k, const FrameTime& time) = 0;
};

// What a live frame threw, said at most once a second with how many more
// came since: "a frame failed: WHAT (the last good picture holds; N more
// since the last message)". The outputs hold the last good picture.
class FrameFailures {
 public:
  void say(const std::exception& e);

 private:
  std::chrono::steady_clock::time_point next_said_{};
  std::int64_t unsaid_ = 0;
};

// One frame of `scene`, its steps in order (see run_frames). False when the
// show is over: the driver stopped, the clock ended, or (render) presenting
// failed, with `failure` set. What a step throws goes to the caller.
bool run_frame(Scene& scene, ShowDriver& driver, bool live_run, std::int64_t k, Failure& failure);

// Runs the frames of `scene`:
//   before_frame -> time_of -> upload -> take_controls -> begin_frame ->
//   slice -> draw -> present -> presented
// until the driver stops or the clock ends. Returns, for render, why it
// stopped early. No exception escapes a frame: live says what went wrong
// (once a second at most) and goes on, the outputs holding the last good
// picture; render stops with it (status 1).
Failure run_frames(Scene& scene, ShowDriver& driver, bool live_run);

// The seconds of work a frame costs: slice and draw, the draw through the
// end of its GL work. Output frames a second of that work would give: the
// same meaning in live and render.
double render_fps(live::StageTimes& times);

}  // namespace cubism::app
