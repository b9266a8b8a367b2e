// Where a show's pictures go, made from its options: one render::OutputSet
// holding the window, render's file (MP4 or PNG folder), the live recording
// of the output, a v4l2loopback device, PNG snapshots and the
// installation's watch. Outputs that need pixels share one asynchronous
// read-back a frame. Live, render and an installation present through it.
// GL thread only; made after the GL context, destroyed before it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "app/failure.hpp"
#include "app/frame_intervals.hpp"
#include "render/gl_context.hpp"
#include "render/output.hpp"
#include "render/output_recorder.hpp"
#include "render/output_set.hpp"
#include "render/render_target.hpp"
#include "render/stream_out.hpp"
#include "render/v4l2_output.hpp"

namespace cubism::app {

struct OutputCounts {
  std::int64_t recorded = 0, record_dropped = 0;  // the recording of the output
  std::int64_t v4l2_written = 0, v4l2_dropped = 0;
  std::int64_t stream_written = 0, stream_dropped = 0, stream_reconnects = 0;  // --stream-out
};

class ShowOutputs {
 public:
  // live (and installations): nothing waits, a slow output drops its own
  // frames; render: nothing is lost, the file is waited for.
  explicit ShowOutputs(render::OutputPolicy policy) : set_(policy) {}
  ShowOutputs(const ShowOutputs&) = delete;
  ShowOutputs& operator=(const ShowOutputs&) = delete;

  // Before begin(): what the show presents to.
  void show_in(render::WindowContext& window);          // the window (its overlay, its messages); snapshots (P)
  Failure write_file(const std::string& out, bool alpha = false);  // render: "*.mp4", ".mov", ".mkv" or "folder/"; "" nowhere; alpha: --alpha
  void record(const std::string& file);                 // live: H.264
  // --stream-out: H.264 in MPEG-TS over SRT, UDP or RTP. Render waits in
  // begin() for its peer (an SRT listener's caller) up to wait_seconds (0: without end).
  void stream(const std::string& url, double wait_seconds = 0.0);
  void loop_back(const std::string& device,             // a v4l2loopback node, through `system` (null: the system's)
                 std::unique_ptr<capture::V4l2Device> system = nullptr);
  // The installation's watch: a picture `width` wide, `looks_per_second`, to `on_picture` a frame or two later.
  render::WatchOutput& watch(int width, double looks_per_second, render::WatchOutput::PictureCallback on_picture);
  // Every output begun for frames of this size and rate; bad input when one cannot be had.
  Failure begin(int width, int height, double fps);

  // The window's output (its overlay and messages are set through it), or nullptr.
  render::WindowOutput* window() { return window_; }

  // Once a frame: the picture to every output. Render: a failure stops the
  // run. Live: what the outputs say (a failure, once) is logged and the show goes on.
  Failure present(render::RenderTarget& picture);
  // A frame with nothing to show yet: the window shows black, nothing is recorded.
  void hold(render::RenderTarget& picture);
  // The next presented picture is also saved as a PNG (P in live); frame_number names it.
  void snapshot_next(std::int64_t frame_number);

  // After the last frame: every frame in flight written, the files in place.
  Failure finish();
  // Instead of finish(), after a failure: what was partly written goes.
  void abort() { set_.abort(); }
  // What the live outputs wrote and dropped (final after finish()).
  OutputCounts counts() const;
  // The intervals between presented frames (the frame loop's rhythm).
  const FrameIntervals& intervals() const { return intervals_; }

 private:
  void say_messages();

  render::OutputSet set_;
  render::WindowOutput* window_ = nullptr;
  render::SnapshotOutput* snapshot_ = nullptr;
  render::RecorderOutput* recorder_ = nullptr;
  render::V4l2Output* loopback_ = nullptr;
  render::StreamOutput* stream_ = nullptr;
  std::string record_file_, loopback_device_;
  std::int64_t held_ = 0;
  FrameIntervals intervals_;
};

}  // namespace cubism::app
