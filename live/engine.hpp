// The pipeline from a frame source to the cube and the active style:
// capture thread -> bounded queue -> analysis thread (features + ingest),
// for `live`; and the same steps driven synchronously, for `render`. The
// main thread (GL, slicing, presenting) reads the cube; it is not here.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_source.hpp"
#include "capture/input_recorder.hpp"
#include "live/camera_params.hpp"
#include "live/frame_analyser.hpp"
#include "live/frame_queue.hpp"
#include "live/param_set.hpp"
#include "live/quality.hpp"
#include "live/stage_times.hpp"
#include "live/style.hpp"
#include "live/video_cube.hpp"

namespace cubism::live {

struct EngineOptions {
  int lookahead = 10;
  int past = 60;
  // Analysed whatever the style needs (`--show analysis`: everything; then
  // no frame is analysed again on a switch, and the main thread may read
  // the analysis of frames away from the one being stored).
  AnalysisNeeds always;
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
  // `recorder` (which must outlive the engine's threads; it never blocks),
  // whose queue holds `queue_capacity` frames. The recording must hold every
  // frame the cube takes, or a replay shows frame n + 1 at n: while the
  // recorder's queue is full the analysis waits for its encoder, as long as
  // it writes a frame every kRecorderWait (frames arriving meanwhile wait in
  // the capture queue, and the quality gives way). A frame the recorder
  // still dropped (a stuck encoder) is a recording gap (take_recording_gap).
  void record_to(capture::InputRecorder* recorder,
                 std::size_t queue_capacity = capture::InputRecorder::kDefaultQueue) {
    recorder_ = recorder;
    recorder_capacity_ = static_cast<std::int64_t>(queue_capacity);
  }
  static constexpr std::chrono::milliseconds kRecorderWait{2000};
  // Main thread: the cube index of the next frame that entered the cube but
  // is missing from the recording, once each, in order; false when none.
  bool take_recording_gap(std::int64_t& frame);
  // Before the first step_until (render from a recording): the cube indices
  // a live run's recording lacks (ascending). Each is stood in for by the
  // frame before it, so every later frame keeps its live index.
  void fill_recording_gaps(std::vector<std::int64_t> frames);
  std::int64_t recording_gaps_filled() const { return gaps_filled_; }
  // Main thread (live): the next cube frame stood in for (the analysis fell
  // behind and the capture queue dropped the source's frame), once each, in
  // order; false when none waits (kept kHandOver deep).
  bool take_stand_in(std::int64_t& frame);
  // Before the first step_until (render replaying a live run, its input the
  // clip itself): the cube indices live stood in for (ascending). Each is
  // stood in for again and the source's own frame at that index left out,
  // as live's capture queue left it out, so every frame keeps its live
  // content. A recording lacks those frames already: they are stood in for
  // as any gap in its numbering is, and this changes nothing.
  void follow_stand_ins(std::vector<std::int64_t> frames);

  // Adaptive quality (live/quality.hpp). Before start(): automatic lets the
  // analysis thread step the quality by each frame's lateness; fixed (the
  // default) keeps level 0.
  void adapt_quality(QualityMode mode) { quality_mode_ = mode; }
  // Before the first step_until (render replaying a live run): the
  // decisions it made, in frame order; frame n is analysed at the level of
  // the last decision at or before n, as it was live.
  void follow_quality(std::vector<QualityDecision> decisions);
  // Main thread (live): the next decision the analysis made, once each, in
  // order; false when none waits. Each is for a frame not yet analysed when
  // made, so a log of them replays exactly.
  bool take_quality_decision(QualityDecision& out);
  int quality_level() const { return quality_level_.load(std::memory_order_relaxed); }  // any thread
  std::int64_t quality_changes() const { return quality_changes_.load(std::memory_order_relaxed); }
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
  // side prepares it in the background: it restarts the style and has it
  // ingest the frames it needs (its own past before the output time, about
  // newest - L, through the newest frame), analysing again, once and in
  // order, the frames that lack a field it reads, while new frames keep
  // coming first and the current style keeps running at live time. Once it
  // has ingested the newest frame it becomes active; until then
  // active_style() is still the old one, so the main thread never slices a
  // style that has not caught up. A request for the active style cancels a
  // switch being prepared; a request for another starts it over.
  //
  // `from` (render replaying a live show: the frame its switch caught up
  // from, switch_caught_up_from): the catch-up begins there (within the
  // frames held) instead of at catch_up_from's frame, which counts back
  // from the newest frame when the analysis side starts the switch: live,
  // that is when it was asked for, a time no log holds, and a style's
  // solids depend on the first frame it ingests (a Mondrian's growth, the
  // strokes and the flow of the impressionist). -1: catch_up_from's.
  void request_style(std::size_t index, std::size_t layer = 0, std::int64_t from = -1);
  // Main thread: the frame the switch that took effect last on `layer`
  // caught up from (-1 before any): a control log writes it with the switch
  // (docs/formats.md), so a replay catches up from it too.
  std::int64_t switch_caught_up_from(std::size_t layer = 0) const {
    return layers_[layer]->caught_up_from.load(std::memory_order_acquire);
  }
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
  // stream ended): carries out a requested switch now, as the analysis
  // thread would, from the same first frame (which depends only on the
  // cube's frames and L), so a render is the same every time.
  void switch_style_if_idle();
  // Analysis side (the analysis thread whenever no frame waits; without
  // one, whoever steps the engine): starts the switches asked for and does
  // one bounded piece of their catch-up (at least a frame, at most
  // kSwitchChunkFrames or about kSwitchChunkBudget), making active each
  // style that has caught up. True while work is left that another call
  // can do (false too while a switch waits for release_outgoing()).
  bool advance_switches();
  static constexpr int kSwitchChunkFrames = 8;
  static constexpr std::chrono::microseconds kSwitchChunkBudget{4000};

  // The switches that took effect so far, and the time from each request
  // to its style becoming active (over the last kSwitchWindow of them).
  struct SwitchSummary {
    std::int64_t count = 0;
    // Switches given up before they were ready: asked back to the active
    // style, or replaced by a request for another (a performer who switches
    // faster than a heavy style catches up).
    std::int64_t superseded = 0;
    double median_ms = 0.0;
    double max_ms = 0.0;
  };
  static constexpr std::size_t kSwitchWindow = 64;
  SwitchSummary switch_summary() const;  // any thread

  const VideoCube& cube() const { return cube_; }
  // Any thread: the newest frame every style being ingested has taken
  // (-1 before the first). The cube publishes a frame before the styles
  // take it; the live clock counts from this one, so a slice at t finds
  // the frames through floor(t) + L in its style, as render does.
  std::int64_t newest_ingested() const { return ingested_.load(std::memory_order_acquire); }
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
  // The cube's time base is the source's: frame n of the cube is the
  // source's frame first + n (Frame::index), whatever the capture queue
  // dropped or the source skipped. Each frame missing so far was stood in
  // for by the frame before it (CubeSlot::stands_in); any thread.
  std::int64_t frames_stood_in() const { return stood_in_.load(std::memory_order_relaxed); }
  // Times the source's numbering went back, or jumped further than is
  // stood in for (max_stand_ins), and the cube's time base started again
  // from the next frame; any thread.
  std::int64_t time_base_restarts() const { return time_base_restarts_.load(std::memory_order_relaxed); }
  // Shot cuts (FrameAnalysis::cut), counted at the render clock: a cut
  // counts once the frame loop has shown its frame. The main thread tells
  // the engine each frame's time (cuts_shown_through: frames through
  // round(t) are shown); cuts() is what has been shown so far, with the
  // frames of the last kRecentCuts of them, oldest first. Main thread both.
  static constexpr std::size_t kRecentCuts = 8;
  struct CutSummary {
    std::int64_t count = 0;
    std::array<std::int64_t, kRecentCuts> recent{};
    std::size_t recent_count = 0;
  };
  void cuts_shown_through(double t);
  const CutSummary& cuts() const { return cuts_shown_; }
  // The source's error, if it failed (one line), else empty.
  std::string error() const;

 private:
  void capture_loop();
  void second_capture_loop();
  // Stores one frame of the second stream.
  void take_second(capture::Frame frame);
  void analysis_loop();
  // Analysis thread (or the render caller): stores and ingests one frame,
  // at the cube index its source index gives (cube_index_of), after a
  // stand-in for each frame skipped before it.
  void take(capture::Frame frame);
  // Analysis side: the cube index of `frame` (its Frame::index less the
  // first frame's), restarting the time base where the numbering goes back
  // or jumps more than max_stand_ins() frames. A frame without an index is
  // the next.
  std::int64_t cube_index_of(const capture::Frame& frame);
  // The longest gap stood in for: kMostSkipped of the source's frames, or
  // the whole cube if that is more (a stand-in costs a copy of the frame
  // before's analysis and an ingest, a small part of an analysis).
  static constexpr std::chrono::seconds kMostSkipped{5};
  std::int64_t max_stand_ins() const;
  // Analysis side: stores frame next_index_ as the frame before it again
  // (FrameAnalyser::repeat, VideoCube::repeat_sums) and ingests it; false
  // when there is no frame before it.
  bool stand_in();
  // Analysis side: stores `frame` as frame next_index_ and ingests it
  // (take's work, and stand_in's with its copy).
  void store(capture::Frame frame, bool stands_in);
  // Analysis side: hands frame n to the recorder, waiting for room (record_to).
  void record(const capture::Frame& frame, std::int64_t n);
  // Analysis side: the level frame n is analysed at (followed, or decided
  // live), remembered for its slot so a re-analysis uses it again.
  int level_for(std::int64_t n);
  // Analysis thread: frame n was done `lateness` periods after its capture.
  void observe_lateness(std::int64_t n, double lateness);
  AnalysisSettings settings_of(std::int64_t n) const;
  void finish(std::int64_t last);
  void fail(const std::string& message);
  void fail_recording(const std::string& message);
  // Analysis side: starts, starts over or cancels the switch each layer asks for.
  void begin_switches();
  // Analysis side: the first frame a style switched to ingests: its own
  // past before the earliest output time the newest frame allows (newest -
  // L - 1), within the frames held, and within the summed-area layers held
  // when the analysis keeps them.
  // `from` >= 0: that frame instead of the count back from the newest, within the same bounds.
  std::int64_t catch_up_from(const Style& style, std::int64_t from = -1) const;
  // Analysis side: analyses held frame n again with target_needs() and
  // every field it had (kept, for every style); its previous frame has
  // those fields already (frames go in order).
  void reanalyse(std::int64_t n);
  // Analysis side: the style being prepared on `layer` becomes active.
  void activate(std::size_t layer);
  // Analysis side: whether a switch is being prepared on any layer.
  bool preparing() const;
  // Analysis side: whether held frame n has the fields `needs` asks for
  // (and its summed-area layer, if they give one).
  bool holds_analysis(std::int64_t n, const AnalysisNeeds& needs) const;
  // Analysis side: what every style being ingested needs, and always_
  // (current_needs), and also what the styles being prepared need (target_needs).
  AnalysisNeeds current_needs() const;
  AnalysisNeeds target_needs() const;
  // Analysis side: calls f(style) for every style being ingested.
  template <typename F>
  void for_each_ingesting(F&& f);

  static constexpr std::size_t kNoStyle = static_cast<std::size_t>(-1);
  struct Layer {
    std::vector<Style*> styles;
    std::atomic<std::size_t> active{0};
    std::atomic<std::size_t> requested{0};
    std::atomic<std::size_t> outgoing{kNoStyle};  // still ingested while a crossfade shows it
    std::atomic<std::int64_t> requested_ns{0};     // steady clock at the last request
    std::atomic<std::int64_t> requested_from{-1};  // the last request's `from` (request_style)
    std::atomic<std::int64_t> caught_up_from{-1};  // switch_caught_up_from
    // Analysis side: the style being prepared (kNoStyle: none) and the next frame it ingests.
    std::size_t preparing = kNoStyle;
    std::int64_t prepared_next = 0;
    std::int64_t prepared_from = -1;  // the first frame it ingested
  };

  std::unique_ptr<capture::FrameSource> source_;
  capture::SourceInfo info_;
  std::vector<std::unique_ptr<Layer>> layers_;
  bool keep_outgoing_ = false;
  capture::InputRecorder* recorder_ = nullptr;
  std::int64_t recorder_capacity_ = capture::InputRecorder::kDefaultQueue;
  std::vector<std::int64_t> stand_ins_to_follow_;  // render: ascending cube indices
  std::size_t next_stand_in_ = 0;
  // Test hook: CUBISM_TEST_SLOW_ANALYSIS_MS, read once: the analysis thread
  // sleeps this long after each frame it takes, so that a live run falls
  // behind and stands in for frames (tests/transport_test.cpp). 0: off.
  int slow_analysis_ms_ = 0;
  std::vector<std::int64_t> gaps_to_fill_;  // render: ascending cube indices
  std::size_t next_gap_ = 0;
  std::int64_t gaps_filled_ = 0;
  // Handed from the analysis side to the main thread, guarded by hand_over_mutex_ (fixed rings: no allocation).
  static constexpr std::size_t kHandOver = 256;
  std::mutex hand_over_mutex_;
  std::array<QualityDecision, kHandOver> decisions_{};
  std::size_t decisions_head_ = 0, decisions_count_ = 0;
  std::array<std::int64_t, kHandOver> gaps_{};
  std::size_t gaps_head_ = 0, gaps_count_ = 0;
  std::array<std::int64_t, kHandOver> stood_in_frames_{};  // live: stand-ins for the main thread to log
  std::size_t stood_in_head_ = 0, stood_in_count_ = 0;
  std::array<std::int64_t, kHandOver> cut_frames_{};  // cuts found, not yet shown (ascending)
  std::size_t cut_frames_head_ = 0, cut_frames_count_ = 0;
  CutSummary cuts_shown_;  // main thread
  // Quality: analysis side, except the atomics.
  QualityMode quality_mode_ = QualityMode::fixed;
  QualityController quality_;
  std::vector<QualityDecision> followed_;  // render
  std::size_t next_followed_ = 0;
  int applied_level_ = 0;                  // the level of the frames taken from now on
  std::vector<std::uint8_t> frame_level_;  // per cube slot: the level its frame was analysed at
  std::int64_t drops_seen_ = 0;
  std::atomic<int> quality_level_{0};
  std::atomic<std::int64_t> quality_changes_{0};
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
  // The switches that took effect: request-to-active times in a ring.
  mutable std::mutex switch_mutex_;
  std::array<double, kSwitchWindow> switch_ms_{};
  std::int64_t switch_count_ = 0;
  std::atomic<std::int64_t> switches_superseded_{0};
  double switch_max_ms_ = 0.0;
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
  std::int64_t index_offset_ = 0;  // Frame::index of cube frame 0 (analysis side)
  bool index_known_ = false;       // index_offset_ set by a frame
  std::atomic<std::int64_t> stood_in_{0};
  std::atomic<std::int64_t> ingested_{-1};
  std::atomic<std::int64_t> time_base_restarts_{0};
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
