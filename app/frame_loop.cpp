// The frame loop's steps, in order. See frame_loop.hpp.
#include "app/frame_loop.hpp"

#include <algorithm>
#include <exception>
#include <string>
#include <thread>

#include "live/log.hpp"

namespace cubism::app {

FramePacer::FramePacer(double fps)
    : period_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps))),
      next_(Clock::now() + period_),
      previous_(Clock::now()) {}

double FramePacer::wait() {
  std::this_thread::sleep_until(next_);
  const Clock::time_point now = Clock::now();
  if (now - next_ > period_ / 2) ++missed_;  // the last frame ran long
  next_ = std::max(next_ + period_, now - period_);
  const double elapsed = std::chrono::duration<double>(now - previous_).count();
  previous_ = now;
  return elapsed;
}

void FrameFailures::say(const std::exception& e) {
  if (const auto now = std::chrono::steady_clock::now(); now >= next_said_) {
    live::log_error(std::string("a frame failed: ") + e.what() + " (the last good picture holds" +
                    (unsaid_ > 0 ? "; " + std::to_string(unsaid_) + " more since the last message)" : ")"));
    next_said_ = now + std::chrono::seconds(1);
    unsaid_ = 0;
  } else {
    ++unsaid_;
  }
}

bool run_frame(Scene& scene, ShowDriver& driver, bool live_run, std::int64_t k, Failure& failure) {
  if (!driver.before_frame(k)) return false;
  const FrameTime time = driver.time_of(k);
  if (time.kind == FrameTime::Kind::end) return false;
  if (time.kind == FrameTime::Kind::show) scene.hold_overlay_frame(time.t);
  scene.upload(live_run, time.newest);
  if (time.kind == FrameTime::Kind::wait) {
    driver.waiting();
    return true;
  }
  driver.take_actions(scene.take_controls(time.t, time.now_ns));
  scene.begin_frame();
  driver.before_slice(time);
  scene.slice(time.t, time.now_ns, time.beats);
  driver.sliced(k, time);
  scene.draw();
  if (Failure presented = driver.present(k, time)) {
    if (!live_run) {
      failure = std::move(presented);
      return false;
    }
    live::log_error(presented.message + " (the show goes on)");
  }
  return driver.presented(k, time);
}

Failure run_frames(Scene& scene, ShowDriver& driver, bool live_run) {
  Failure failure;
  FrameFailures failures;
  for (std::int64_t k = 0;; ++k) {
    try {
      if (!run_frame(scene, driver, live_run, k, failure)) break;
    } catch (const std::exception& e) {
      // What a library threw mid-frame (a texture or framebuffer that cannot
      // be made, an allocation refused): render has no show to save.
      if (!live_run) {
        failure = Failure::failed(std::string("frame ") + std::to_string(k) + ": " + e.what());
        break;
      }
      failures.say(e);
    }
  }
  return failure;
}

double render_fps(live::StageTimes& times) {
  const double per_frame_ms =
      times.summary(live::Stage::slice).median_ms + times.summary(live::Stage::draw).median_ms;
  return per_frame_ms > 0 ? 1000.0 / per_frame_ms : 0.0;
}

}  // namespace cubism::app
