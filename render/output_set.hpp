// Every output of a run in one set, fed once a frame. Outputs that take the
// frame on the GPU (the window, the watch) get it at once; outputs that take
// pixels (files, the recorder, v4l2, snapshots) share ONE read-back per frame,
// started into a ring of pixel buffer objects and mapped a frame or two
// later once its fence has signalled (never glFinish, never a map that
// waits; what llvmpipe does differently: see ReadBackRing), each then handed
// to the output's own thread. So a pixel output gets frame k with its
// number a frame or two after present(k); present(k) never gives frame k.
//
//   live:   nothing waits. An output behind (its queue full, or the
//           read-back three frames behind) drops and counts its own frames;
//           one that fails says so once (take_messages()) and takes no more
//           frames; the others go on.
//   render: no frame is lost. The set waits for a slow output
//           (back-pressure); a failure is returned and the run should abort().
//
// Threads: every call on the GL thread, and the set destroyed there while
// the context is current (declare it after the context). No allocation in
// a steady frame: buffers are sized at begin(), and the PixelBuffers handed
// to outputs are reused.
//
// Use (live; render the same with OutputPolicy::render and make_file_output):
//   OutputSet outputs(OutputPolicy::live);
//   WindowOutput& window = outputs.add(std::make_unique<WindowOutput>(*context));
//   SnapshotOutput& snapshot = outputs.add(std::make_unique<SnapshotOutput>());
//   if (record) outputs.add(std::make_unique<RecorderOutput>(file));
//   if (OutputStatus s = outputs.begin({width, height, fps}); !s.ok()) return {s.exit_status(), s.message};
//   each frame:  draw into target;  outputs.present(target);
//                for (const OutputStatus& m : outputs.take_messages()) log m.message (an error if m.failed());
//   at the end:  OutputStatus s = outputs.finish();   (render: on a failure, abort() instead)
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "capture/frame.hpp"
#include "render/output.hpp"
#include "render/render_target.hpp"

namespace cubism::render {

enum class OutputPolicy {
  live,    // never wait: drop and count; failures said once, the show goes on
  render,  // lose nothing: wait for outputs; the first failure stops the run
};

// One pixel output's thread and the frames queued for it: a fixed ring of
// PixelBuffers, filled on the GL thread and written in order by the thread.
// The OutputSet keeps one per pixel output; OutputRecorder (transitional)
// uses one alone.
class PixelLane {
 public:
  PixelLane() = default;
  ~PixelLane();  // stop_now() if still running
  PixelLane(const PixelLane&) = delete;
  PixelLane& operator=(const PixelLane&) = delete;

  // GL thread, after output.begin(): `frames` buffers of format's size and
  // the thread that writes them to `output` (which must outlive the lane's
  // thread). A failure (no memory, no thread) is a value.
  OutputStatus start(Output& output, const OutputFormat& format, int frames);
  // GL thread: the buffer to fill with the next frame, or null when every
  // buffer still waits for the output (`wait`: blocks until one is free
  // instead) or when the output has failed. Then queue() it.
  capture::PixelBuffer* next_buffer(bool wait);
  // GL thread: hands the buffer next_buffer() gave over as frame `number`.
  void queue(std::int64_t number);
  // GL thread: waits until every queued frame is written, then stops the thread.
  void drain();
  // GL thread: stops after the write in progress; frames still queued are dropped and counted.
  void stop_now();
  bool running() const { return thread_.joinable(); }
  bool failed() const;
  // GL thread: the lines write() returned since the last call (a failure
  // among them is said once), appended to `into`.
  void take_messages(std::vector<OutputStatus>& into);

 private:
  void write_loop();

  Output* output_ = nullptr;
  std::vector<capture::PixelBuffer> buffers_;
  std::vector<std::int64_t> numbers_;
  std::size_t head_ = 0, count_ = 0;  // head_: the oldest queued (being written while count_ > 0)
  mutable std::mutex mutex_;
  std::condition_variable queued_, freed_;
  bool draining_ = false, stopping_ = false, failed_ = false;
  std::vector<OutputStatus> messages_;
  std::thread thread_;
};

class OutputSet {
 public:
  explicit OutputSet(OutputPolicy policy);
  ~OutputSet();  // aborts the outputs of a set begun and not finished
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Before begin(): the set owns `output` and returns it, for the caller's
  // own calls (WindowOutput::set_overlay, SnapshotOutput::request, counts()).
  // Outputs are begun, presented and finished in the order added.
  template <class T>
  T& add(std::unique_ptr<T> output) {
    static_assert(std::is_base_of_v<Output, T>);
    T& added = *output;
    Entry entry;
    entry.output = std::move(output);
    entries_.push_back(std::move(entry));
    return added;
  }
  std::size_t size() const { return entries_.size(); }
  OutputPolicy policy() const { return policy_; }

  // Begins every output (in order) for frames of `format` and, if any takes
  // pixels, makes the read-back ring and their threads. The first failure
  // is returned (bad_input: status 2; failure, such as GL unable to make a
  // pixel buffer: status 1), with the outputs already begun aborted.
  OutputStatus begin(const OutputFormat& format);

  // Once a frame, after it is drawn into `frame`: frame number presented().
  // Hands over the read-backs that have landed, starts this frame's (if a
  // pixel output wants it), presents it to the window and the watch. A
  // frame of another size than begin's (a picture fitted to its input's
  // aspect, render::fit_rect) is shown in the middle of the outputs' frame,
  // pixel for pixel (RenderTarget::copy_centred_to): black bars where it is
  // smaller, cut where it is larger. live: always ok (failures go to
  // take_messages()). render: the first failure of any output, after which
  // the run should abort().
  OutputStatus present(RenderTarget& frame);

  // After the last frame: waits for the read-backs in flight and for every
  // queued frame to be written (so the last frames are in the files), then
  // finishes each output. The first failure (live: the others are still
  // finished, and said through take_messages()).
  OutputStatus finish();
  // Instead of finish() (a render that failed): stops the threads and aborts every output.
  void abort();

  // Lines the outputs had to say since the last call, once each: failures
  // (failed(): that output takes no more frames; the others go on),
  // dropped frames with a reason, and notes ("snapshot: FILE"). Empty, and
  // no allocation, when there is nothing. live: call once a frame.
  std::vector<OutputStatus> take_messages();

  std::int64_t presented() const { return presented_; }

 private:
  struct Entry {
    std::unique_ptr<Output> output;
    std::unique_ptr<PixelLane> lane;  // pixel outputs, once begun
    bool begun = false;
    bool failed = false;  // takes no more frames
  };
  struct InFlight {
    std::vector<char> wanted;  // by entry; sized at begin
  };

  // Hands the oldest read-back (landed) to the lanes of the outputs that
  // wanted it; `wait_for_lanes`: a full lane is waited for, not dropped.
  // False (render) when a failure stops the run.
  bool deliver_oldest(bool wait_for_lanes);
  // The entry takes no more frames; render: its failure stops the run; live: it is said once.
  void fail(Entry& entry, OutputStatus status);
  void collect_lane_messages();

  // `frame` itself when it is of the outputs' size, else `framed_` with it in the middle.
  RenderTarget& framed(RenderTarget& frame);

  OutputPolicy policy_;
  std::vector<Entry> entries_;
  int width_ = 0, height_ = 0;        // begin's
  std::unique_ptr<RenderTarget> framed_;  // made at the first frame of another size (once: the size is a run's)
  ReadBackRing ring_;
  std::vector<InFlight> in_flight_;  // by ring position
  std::vector<char> wanting_;        // this frame's, by entry
  std::vector<OutputStatus> lane_messages_;
  bool any_pixels_ = false;
  bool said_map_failure_ = false;
  bool said_frame_failure_ = false;
  bool begun_ = false;
  std::int64_t presented_ = 0;
  OutputStatus stop_;  // render: the failure that stops the run
  std::vector<OutputStatus> messages_;
};

}  // namespace cubism::render
