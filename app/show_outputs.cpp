// A show's outputs. See show_outputs.hpp.
#include "app/show_outputs.hpp"

#include <cstdio>
#include <ctime>

#include "capture/v4l2_source.hpp"
#include "live/log.hpp"
#include "render/gl.hpp"

namespace cubism::app {

ShowOutputs::~ShowOutputs() {
  if (file_ && !finished_) file_->abort();
}

void ShowOutputs::show_in(render::WindowContext& window) { window_ = std::make_unique<render::WindowOutput>(window); }

Failure ShowOutputs::write_file(const std::string& out, int width, int height, double fps) {
  if (out.empty()) {
    file_ = std::make_unique<render::NullOutput>();
  } else {
    std::string error;
    file_ = render::make_file_output(out, error);
    if (!file_) return Failure::bad_input(std::move(error));
  }
  return Failure::of(FailureKind::bad_input, file_->begin(width, height, fps));
}

Failure ShowOutputs::record(const std::string& file, int width, int height, double fps) {
  recorder_ = std::make_unique<render::OutputRecorder>();
  record_file_ = file;
  return Failure::of(FailureKind::bad_input, recorder_->open(file, width, height, fps));
}

Failure ShowOutputs::loop_back(const std::string& device, int width, int height) {
  loopback_ = std::make_unique<render::V4l2Output>(device, capture::make_system_v4l2());
  loopback_device_ = device;
  return Failure::of(FailureKind::bad_input, loopback_->open(width, height));
}

Failure ShowOutputs::present(render::RenderTarget& picture) {
  picture.invalidate();  // a new picture: one read-back, shared by the outputs below
  if (window_) window_->present(picture);
  if (file_)
    if (std::string error = file_->present(picture); !error.empty()) return Failure::failed(std::move(error));
  if (recorder_) recorder_->offer(picture.read_back());  // never waits: dropped and counted
  if (loopback_) loopback_->write(picture.read_back());
  if (snapshot_frame_ >= 0) save_snapshot(picture);
  return {};
}

void ShowOutputs::hold(render::RenderTarget& picture) {
  if (!window_) return;
  picture.clear();
  window_->present(picture);
}

void ShowOutputs::save_snapshot(render::RenderTarget& picture) {
  char name[64];
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  std::strftime(name, sizeof name, "cubism-snapshot-%Y%m%d-%H%M%S", &local);
  const std::string file = std::string(name) + "-" + std::to_string(snapshot_frame_) + ".png";
  snapshot_frame_ = -1;
  if (std::string failed = render::write_png(picture.read_back(), file); !failed.empty()) live::log_error(failed);
  else live::log_warning("snapshot: " + file);
}

Failure ShowOutputs::finish() {
  if (finished_) return {};
  finished_ = true;
  Failure failure;
  if (loopback_) {
    final_.v4l2_written = loopback_->written();
    final_.v4l2_dropped = loopback_->dropped();
    live::log_info("wrote " + std::to_string(final_.v4l2_written) + " frames to " + loopback_device_ + " (" +
                   std::to_string(final_.v4l2_dropped) + " dropped)");
  }
  if (recorder_) {
    final_.record_dropped = recorder_->dropped();
    if (std::string failed = recorder_->finish(); !failed.empty()) live::log_error(failed);
    final_.recorded = recorder_->written();
    live::log_info("recorded the output, " + std::to_string(final_.recorded) + " frames, to " + record_file_ + " (" +
                   std::to_string(final_.record_dropped) + " dropped)");
  }
  if (file_) failure = Failure::of(FailureKind::failed, file_->finish());
  return failure;
}

OutputCounts ShowOutputs::counts() const {
  if (finished_) return final_;
  OutputCounts counts;
  if (loopback_) {
    counts.v4l2_written = loopback_->written();
    counts.v4l2_dropped = loopback_->dropped();
  }
  if (recorder_) {
    counts.recorded = recorder_->written();
    counts.record_dropped = recorder_->dropped();
  }
  return counts;
}

}  // namespace cubism::app
