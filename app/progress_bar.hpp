// The progress line of a long `render`: frames, fps, time left. Drawn on
// stderr only when it is a terminal and the run was not asked to be quiet.
#pragma once

#include <cstdint>

namespace cubism::app {

class ProgressBar {
 public:
  // total < 0: unknown, shows frames and fps only.
  ProgressBar(bool wanted, std::int64_t total);
  void update(std::int64_t done, double elapsed_seconds);
  void finish();

 private:
  bool active_;
  std::int64_t total_;
  double last_drawn_ = -1.0;
};

}  // namespace cubism::app
