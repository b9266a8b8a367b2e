// The pipeline from a frame source to the cube and the active style:
// capture thread -> bounded queue -> analysis thread (features + ingest),
// for `live`; and the same steps driven synchronously, for `render`. The
// main thread (GL, slicing, presenting) reads the cube; it is not here.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "capture/frame_source.hpp"
#include "capture/input_recorder.hpp"
#include "live/camera_params.hpp"
#include "live/frame_analyser.hpp"
#include "live/frame_queue.hpp"
#include "live/param_set.hpp"
#include "live/stage_times.hpp"
#include "live/style.hpp"
#include "live/video_cube.hpp"

namespace cubism::live {

struct EngineOptions {
  int lookahead = 10;
  int past = 60;
  AnalysisNeeds always;  // analysed whatever the style needs (`live --show analysis`: everything)
  CameraParamIds camera;  // the camera.* parameters, if declared: handed to the source as they change
};

class Engine {
 public:
  // `source` must be open. The styles and `params` outlive the engine; frames
  // are ingested into the active style only (first: `styles[active]`), of
  // layer 0 and of any layer added.
  Engine(std::unique_ptr<capture::FrameSource> source, std::vector<Style*> styles, std::size_t active,
         const ParamSet& params, const EngineOptions& options);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Before start(): every frame that enters the cube is also handed to
  // `recorder` (which must outlive the engine's threads; it never blocks).
  void record_to(capture::InputRecorder* recorder) { recorder_ = recorder; }
  // Before start(): a second stream (`--input2`, open), frames only, in a
  // ring of its own as deep as the cube's. Live: a capture thread of its own
  // fills it at the stream's rate. Render: step_until pulls it frame for
  // frame with the first input (frame n beside frame n); when it ends
  // first, it holds its last frames.
  void add_second_input(std::unique_ptr<capture::FrameSource> source);
  // The second stream's frames, or nullptr without one. Its writer is the
  // second capture thread (live) or step_until's caller (render).
  const VideoCube* second_cube() const { return second_source_ ? &second_cube_ : nullptr; }
  // Why the second stream stopped (it failed; the show goes on holding its
  // last frames), once; else empty.
  std::string take_second_error();
  // Why the recording stopped (the show goes on without it), once; else empty.
  std::string take_recording_error();

  // Live: starts the capture and analysis threads. stop() joins them (also on destruction).
  void start();
  void stop();

  // Render: pulls, analyses and ingests frames on the calling thread until
  // frame `target` is in the cube or the stream has ended. Never in live.
  // Returns the newest frame in the cube.
  std::int64_t step_until(std::int64_t target);

  // Main thread: the values ingest-time parameters take from now on. In live
  // the analysis thread picks them up before its next frame.
  void publish_params(const ParamSnapshot& snapshot);

  // Before start(): a second layer (layer 1, "b"), its own instances of
  // the styles, `active` first. Frames are ingested into every layer's
  // active style (the analysis is shared: it computes what any of them needs).
  void add_layer(std::vector<Style*> styles, std::size_t active);
  std::size_t layer_count() const { return layers_.size(); }

  // Main thread: switch layer `layer` to its styles[index]. The analysis
  // side restarts it, ingests every frame the cube holds, then makes it
  // active; until then active_style() is still the old one, so the main
  // thread never slices a style that has not caught up.
  void request_style(std::size_t index, std::size_t layer = 0);
  std::size_t active_style(std::size_t layer = 0) const {
    return layers_[layer]->active.load(std::memory_order_acquire);
  }
  Style& style(std::size_t index, std::size_t layer = 0) const { return *layers_[layer]->styles[index]; }
  std::size_t style_count() const { return layers_[0]->styles.size(); }
  // Before start(): a style switched away from keeps being ingested (the
  // outgoing style, so a crossfade can show it running) until the main
  // thread lets it go with release_outgoing(); a further switch on that
  // layer waits until then. Off: the old style stops at once.
  void keep_outgoing(bool keep) { keep_outgoing_ = keep; }
  void release_outgoing(std::size_t layer) { layers_[layer]->outgoing.store(kNoStyle, std::memory_order_release); }
  // Main thread, when no analysis thread runs (render, or live after the
  // stream ended): carries out a requested switch now.
  void switch_style_if_idle();

  const VideoCube& cube() const { return cube_; }
  const capture::SourceInfo& source_info() const { return info_; }
  StageTimes& times() { return times_; }

  // True once no more frames will come (end of file, or the source failed).
  bool ended() const { return ended_.load(std::memory_order_acquire); }
  // -1 until ended(); then the index of the last frame (-1 if there was none).
  std::int64_t last_frame() const { return last_.load(std::memory_order_acquire); }
  std::int64_t frames_in() const { return frames_in_.load(); }
  // A camera's outages so far (lost and recovered, or being recovered); any thread.
  std::int64_t source_outages() const { return source_->outages(); }
  std::int64_t dropped() const { return queue_.dropped(); }
  // The source's error, if it failed (one line), else empty.
  std::string error() const;

 private:
  void capture_loop();
  void second_capture_loop();
  // Stores one frame of the second stream.
  void take_second(capture::Frame frame);
  void analysis_loop();
  // Analysis thread (or the render caller): stores and ingests one frame.
  void take(capture::Frame frame);
  void finish(std::int64_t last);
  void fail(const std::string& message);
  void fail_recording(const std::string& message);
  // Analysis side: carries out the requested style switches.
  void catch_up_style();
  void catch_up_layer(std::size_t layer);
  // Analysis side: what every style being ingested needs, and always_.
  AnalysisNeeds needs_now() const;
  // Analysis side: calls f(style) for every style being ingested.
  template <typename F>
  void for_each_ingesting(F&& f);

  static constexpr std::size_t kNoStyle = static_cast<std::size_t>(-1);
  struct Layer {
    std::vector<Style*> styles;
    std::atomic<std::size_t> active{0};
    std::atomic<std::size_t> requested{0};
    std::atomic<std::size_t> outgoing{kNoStyle};  // still ingested while a crossfade shows it
  };

  std::unique_ptr<capture::FrameSource> source_;
  capture::SourceInfo info_;
  std::vector<std::unique_ptr<Layer>> layers_;
  bool keep_outgoing_ = false;
  capture::InputRecorder* recorder_ = nullptr;
  std::atomic<bool> analysis_done_{false};
  VideoCube cube_;
  FrameAnalyser analyser_;
  AnalysisParamIds analysis_ids_;
  AnalysisNeeds always_;
  CameraParamIds camera_ids_;
  capture::CameraControls camera_controls_;  // capture side: what the source was last given
  bool camera_controls_sent_ = false;
  // Capture side: hands the source the camera.* values when they change.
  void update_camera_controls();
  std::vector<std::uint32_t> sums_;  // a frame's summed-area values, reused
  FrameQueue queue_;
  StageTimes times_;

  std::mutex params_mutex_;
  ParamSnapshot published_params_;
  ParamSnapshot ingest_params_;  // the analysis side's copy

  std::atomic<bool> running_{false};
  std::atomic<std::int64_t> last_{-1};
  std::atomic<bool> ended_{false};
  std::atomic<bool> failed_{false};
  std::atomic<bool> capture_done_{false};
  std::atomic<std::int64_t> frames_in_{0};
  std::int64_t next_index_ = 0;  // cube index of the next frame taken (analysis side)
  mutable std::mutex error_mutex_;
  std::string error_;
  std::string recording_error_;
  std::unique_ptr<capture::FrameSource> second_source_;
  VideoCube second_cube_;
  std::int64_t second_next_ = 0;  // index of the second stream's next frame
  bool second_ended_ = false;
  std::string second_error_;  // guarded by error_mutex_
  std::thread second_thread_;
  std::thread capture_thread_;
  std::thread analysis_thread_;
};

}  // namespace cubism::live
