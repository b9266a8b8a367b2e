// LiveClock and RenderClock.
#include "live/clock.hpp"

#include <algorithm>
#include <cmath>

namespace cubism::live {

namespace {
// How far above N - L - 1 a pulled-forward t lands: strictly inside the window.
constexpr double kCatchUpMargin = 1.0 / 64.0;
}  // namespace

LiveClock::LiveClock(int lookahead, int past, double input_fps)
    : lookahead_(lookahead), past_(past), input_fps_(input_fps > 0 ? input_fps : 25.0) {}

std::optional<double> LiveClock::next(std::int64_t newest, double elapsed_seconds, std::int64_t last) {
  const bool ended = last >= 0;
  if (newest < 0 || (!ended && newest < lookahead_)) return std::nullopt;
  const double hi = ended ? static_cast<double>(last) : static_cast<double>(newest - lookahead_);
  // After the end nothing new arrives, so t may lag as far as it likes.
  const double lo = ended ? -1e300 : hi - 1.0;
  if (!started_ || snap_to_live_) {
    started_ = true;
    snap_to_live_ = false;
    t_ = ended ? std::max(0.0, static_cast<double>(newest - lookahead_)) : hi;
    return t_;
  }
  if (frozen_) {
    // Hold (where a seek put it, no later than live), unless the ring is about to lose the frozen frame.
    t_ = std::max(std::min(t_, hi), hi - past_);
    return t_;
  }
  t_ += std::max(0.0, elapsed_seconds) * input_fps_;
  if (t_ > hi) {
    t_ = hi;
    if (!ended) ++held_;
  } else if (t_ <= lo) {
    t_ = lo + kCatchUpMargin;
    ++caught_up_;
  }
  return t_;
}

void LiveClock::seek(double t) {
  frozen_ = true;
  snap_to_live_ = false;
  if (started_) t_ = t;
}

double LiveClock::latest(std::int64_t newest) const { return std::max(0.0, static_cast<double>(newest - lookahead_)); }
double LiveClock::earliest(std::int64_t newest) const { return std::max(0.0, latest(newest) - past_); }

void LiveClock::set_frozen(bool frozen) {
  if (frozen_ && !frozen) snap_to_live_ = true;  // release: the next frame shows N - L again
  frozen_ = frozen;
}

RenderClock::RenderClock(double input_fps, double output_fps, int lookahead)
    : step_((input_fps > 0 ? input_fps : 25.0) / (output_fps > 0 ? output_fps : input_fps)), lookahead_(lookahead) {}

double RenderClock::time_of(std::int64_t k) const { return static_cast<double>(k) * step_; }

std::int64_t RenderClock::ingest_target(double t, std::int64_t last) const {
  const auto target = static_cast<std::int64_t>(std::floor(t + 1e-9)) + lookahead_;
  return last >= 0 ? std::min(target, last) : target;
}

}  // namespace cubism::live
