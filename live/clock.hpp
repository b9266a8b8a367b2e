// The time model (docs/architecture.md, "Time"): which cube time t an output frame
// shows, live and offline. Pure arithmetic, no threads, no wall clock of its own.
#pragma once

#include <cstdint>
#include <optional>

namespace cubism::live {

// Live rule: with N the newest analysed frame and L the look-ahead, every
// presented frame shows a t with N - L - 1 < t <= N - L, advancing smoothly
// at the output rate in between. Freeze holds t while the cube fills, as far
// back as the ring reaches (N - L - past); release returns to live time.
class LiveClock {
 public:
  LiveClock(int lookahead, int past, double input_fps);

  // The t to slice for the next presented frame, given N and the wall-clock
  // seconds since the previous presented frame. Empty until N >= L (the
  // look-ahead is still filling). Once the stream has ended at `last`
  // (last >= 0), the look-ahead shrinks to what is left and t runs on to last.
  std::optional<double> next(std::int64_t newest, double elapsed_seconds, std::int64_t last = -1);

  void set_frozen(bool frozen);
  bool frozen() const { return frozen_; }
  // Freezes at cube time t (stepping or scrubbing while frozen); the next
  // frame shows t clamped to what a freeze may hold, [N - L - past, N - L].
  void seek(double t);
  // The span seek() may reach now, given N: [N - L - past, N - L] (clamped at 0).
  double earliest(std::int64_t newest) const;
  double latest(std::int64_t newest) const;
  // Presented frames whose t had fallen behind N - L - 1 (output slower than input) and was pulled forward.
  std::int64_t caught_up() const { return caught_up_; }
  // Presented frames that had to wait at N - L (input slower than output).
  std::int64_t held() const { return held_; }

 private:
  int lookahead_;
  int past_;
  double input_fps_;
  bool started_ = false;
  bool frozen_ = false;
  bool snap_to_live_ = false;
  double t_ = 0.0;
  std::int64_t caught_up_ = 0;
  std::int64_t held_ = 0;
};

// Render rule: output frame k shows t = k * f_in / F; before slicing t the
// engine has ingested exactly the frames up to min(floor(t) + L, last).
class RenderClock {
 public:
  RenderClock(double input_fps, double output_fps, int lookahead);

  double time_of(std::int64_t k) const;
  // Newest frame that must be ingested before slicing t; last < 0 while the end is unknown.
  std::int64_t ingest_target(double t, std::int64_t last) const;

 private:
  double step_;
  int lookahead_;
};

}  // namespace cubism::live
