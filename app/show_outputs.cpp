// A show's outputs. See show_outputs.hpp.
#include "app/show_outputs.hpp"

#include <ctime>

#include "capture/v4l2_source.hpp"
#include "live/log.hpp"

namespace cubism::app {

namespace {

Failure failure_of(const render::OutputStatus& status) {
  if (!status.failed()) return {};
  return {status.outcome == render::OutputOutcome::bad_input ? FailureKind::bad_input : FailureKind::failed,
          status.message};
}

}  // namespace

void ShowOutputs::show_in(render::WindowContext& window) {
  window_ = &set_.add(std::make_unique<render::WindowOutput>(window));
  snapshot_ = &set_.add(std::make_unique<render::SnapshotOutput>());
}

Failure ShowOutputs::write_file(const std::string& out, bool alpha) {
  if (out.empty()) return {};  // nowhere (benchmarks)
  std::string error;
  std::unique_ptr<render::Output> file = render::make_file_output(out, error, alpha);
  if (!file) return Failure::bad_input(std::move(error));
  set_.add(std::move(file));
  return {};
}

void ShowOutputs::record(const std::string& file) {
  recorder_ = &set_.add(std::make_unique<render::RecorderOutput>(file));
  record_file_ = file;
}

void ShowOutputs::stream(const std::string& url, double wait_seconds) {
  // render waits for an SRT listener's first caller in begin(); live starts at once.
  stream_ = &set_.add(
      std::make_unique<render::StreamOutput>(url, set_.policy() == render::OutputPolicy::render, wait_seconds));
}

void ShowOutputs::loop_back(const std::string& device, std::unique_ptr<capture::V4l2Device> system) {
  if (!system) system = capture::make_system_v4l2();
  loopback_ = &set_.add(std::make_unique<render::V4l2Output>(device, std::move(system)));
  loopback_device_ = device;
}

render::WatchOutput& ShowOutputs::watch(int width, double looks_per_second,
                                        render::WatchOutput::PictureCallback on_picture) {
  return set_.add(std::make_unique<render::WatchOutput>(width, looks_per_second, std::move(on_picture)));
}

Failure ShowOutputs::begin(int width, int height, double fps) { return failure_of(set_.begin({width, height, fps})); }

Failure ShowOutputs::present(render::RenderTarget& picture) {
  intervals_.presented();
  const render::OutputStatus status = set_.present(picture);
  say_messages();  // render: the notes (a stream's peer away and back); its failures stop the run
  if (set_.policy() == render::OutputPolicy::render) return failure_of(status);
  return {};
}

void ShowOutputs::say_messages() {
  for (const render::OutputStatus& message : set_.take_messages()) {
    if (message.failed()) live::log_error(message.message + " (the show goes on without it)");
    else if (!message.message.empty()) live::log_warning(message.message);
  }
}

void ShowOutputs::hold(render::RenderTarget& picture) {
  if (!window_) return;
  picture.clear();
  window_->present(picture, held_++);
}

void ShowOutputs::snapshot_next(std::int64_t frame_number) {
  if (!snapshot_) return;
  char name[64];
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  std::strftime(name, sizeof name, "cubism-snapshot-%Y%m%d-%H%M%S", &local);
  snapshot_->request(std::string(name) + "-" + std::to_string(frame_number) + ".png");
}

Failure ShowOutputs::finish() {
  const render::OutputStatus status = set_.finish();
  say_messages();
  const OutputCounts final_counts = counts();
  if (loopback_)
    live::log_info("wrote " + std::to_string(final_counts.v4l2_written) + " frames to " + loopback_device_ + " (" +
                   std::to_string(final_counts.v4l2_dropped) + " dropped)");
  if (recorder_)
    live::log_info("recorded the output, " + std::to_string(final_counts.recorded) + " frames, to " + record_file_ +
                   " (" + std::to_string(final_counts.record_dropped) + " dropped)");
  if (stream_)
    live::log_info("streamed " + std::to_string(final_counts.stream_written) + " frames to " + stream_->url() + " (" +
                   std::to_string(final_counts.stream_dropped) + " dropped, " +
                   std::to_string(final_counts.stream_reconnects) + " reconnects)");
  return failure_of(status);
}

OutputCounts ShowOutputs::counts() const {
  OutputCounts counts;
  if (loopback_) {
    counts.v4l2_written = loopback_->counts().written;
    counts.v4l2_dropped = loopback_->counts().dropped;
  }
  if (recorder_) {
    counts.recorded = recorder_->counts().written;
    counts.record_dropped = recorder_->counts().dropped;
  }
  if (stream_) {
    counts.stream_written = stream_->counts().written;
    counts.stream_dropped = stream_->counts().dropped;
    counts.stream_reconnects = stream_->reconnects();
  }
  return counts;
}

}  // namespace cubism::app
