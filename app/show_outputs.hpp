// Where a show's pictures go, made from its options and fed once a frame:
// the window, the render command's file (MP4 or PNG folder), the live
// recording of the output, a v4l2loopback device and PNG snapshots. One
// place that live, render and an installation present through.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "app/failure.hpp"
#include "render/gl_context.hpp"
#include "render/output.hpp"
#include "render/output_recorder.hpp"
#include "render/render_target.hpp"
#include "render/v4l2_output.hpp"

namespace cubism::app {

struct OutputCounts {
  std::int64_t recorded = 0, record_dropped = 0;  // the recording of the output
  std::int64_t v4l2_written = 0, v4l2_dropped = 0;
};

class ShowOutputs {
 public:
  ShowOutputs() = default;
  ShowOutputs(const ShowOutputs&) = delete;
  ShowOutputs& operator=(const ShowOutputs&) = delete;
  ~ShowOutputs();  // aborts a file output never finished

  // Before the first frame; each a failure of kind bad_input when it cannot be had.
  void show_in(render::WindowContext& window);                           // the window (its overlay, its messages)
  Failure write_file(const std::string& out, int width, int height, double fps);  // render: "*.mp4" or "folder/"; "" nowhere
  Failure record(const std::string& file, int width, int height, double fps);    // live: H.264, never waits
  Failure loop_back(const std::string& device, int width, int height);          // a v4l2loopback node, never waits

  // The window's output (its overlay and messages are set through it), or nullptr.
  render::WindowOutput* window() { return window_.get(); }

  // GL thread, once a frame: the picture to every output. A file that
  // cannot be written is a failure (render stops); the live outputs drop
  // and count what they cannot take, and never wait.
  Failure present(render::RenderTarget& picture);
  // A frame with nothing to show yet: the window shows black, nothing is recorded.
  void hold(render::RenderTarget& picture);
  // The next presented picture is also saved as a PNG (P in live).
  void snapshot_next(std::int64_t frame_number) { snapshot_frame_ = frame_number; }

  // After the last frame: the file moved into place, the recording closed.
  Failure finish();
  // What the live outputs wrote and dropped (final after finish()).
  OutputCounts counts() const;

 private:
  void save_snapshot(render::RenderTarget& picture);

  std::unique_ptr<render::WindowOutput> window_;
  std::unique_ptr<render::Output> file_;
  std::unique_ptr<render::OutputRecorder> recorder_;
  std::unique_ptr<render::V4l2Output> loopback_;
  std::string record_file_, loopback_device_;
  std::int64_t snapshot_frame_ = -1;
  bool finished_ = false;
  OutputCounts final_;
};

}  // namespace cubism::app
