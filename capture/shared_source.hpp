// One source read by several: a camera opened once for every scene of an
// installation that shows it. Two scenes crossfading on the one camera
// cannot each open it (a V4L2 device is busy to the second), and opening
// it again at every turn would make its exposure and white balance settle
// again on stage. A thread of the hub's own reads the source; each view
// gets every frame from when it joined, numbered 0, 1, ... as its own,
// through a small queue (the oldest dropped when its reader falls behind).
#pragma once

#include <array>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_source.hpp"

namespace cubism::capture {

class SourceHub : public std::enable_shared_from_this<SourceHub> {
 public:
  // `source` must be open; the hub reads it from now on, and closes it when
  // the last view has gone (the hub with it).
  static std::shared_ptr<SourceHub> start(std::unique_ptr<FrameSource> source);
  ~SourceHub();
  SourceHub(const SourceHub&) = delete;
  SourceHub& operator=(const SourceHub&) = delete;

  // A view of the frames from now on; open already. It keeps the hub alive.
  std::unique_ptr<FrameSource> view();
  const SourceInfo& info() const { return info_; }

 private:
  class View;
  explicit SourceHub(std::unique_ptr<FrameSource> source);
  void run();

  std::unique_ptr<FrameSource> source_;
  SourceInfo info_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<View*> views_;            // guarded by mutex_
  std::optional<CameraControls> controls_;  // the latest a view was given, for the reading thread
  bool ended_ = false;                  // the source ended or failed: every view says so
  NextStatus end_status_ = NextStatus::end;
  std::string end_message_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace cubism::capture
