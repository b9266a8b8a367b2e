// Where rendered frames go, each behind one interface: the live window, a
// live recording (output_recorder.hpp), render's files (MP4, PNG sequence),
// a v4l2loopback device (v4l2_output.hpp), a PNG snapshot on request, the
// installation's watch, and nowhere (benchmarks). An OutputSet
// (output_set.hpp) drives them: it gives each output either the frame on
// the GPU or its pixels, read back once for all of them without waiting.
// Outputs report failures as values and never throw.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "live/output_file.hpp"
#include "render/gl_context.hpp"
#include "render/render_target.hpp"

namespace cubism::render {

// What every output is begun with: the frames' size and rate.
struct OutputFormat {
  int width = 0;
  int height = 0;
  double fps = 0.0;
};

// What became of a frame, or of an output's begin() or finish().
enum class OutputOutcome {
  ok,         // done (a frame: written)
  dropped,    // a frame not written; the output goes on (a consumer behind, a device away)
  bad_input,  // begin(): what was asked cannot be (no such device, an odd size, a folder not writable): status 2
  failure,    // while running or finishing: the output stopped (disk full, encoder error, GL): status 1
};

// An outcome and, where there is something to say, one line that names the
// output ("--v4l2-out /dev/video10: busy (another program writes to it)").
// An ok or dropped status may carry a line too, for the log ("snapshot: FILE").
struct OutputStatus {
  OutputOutcome outcome = OutputOutcome::ok;
  std::string message;

  static OutputStatus noted(std::string line) { return {OutputOutcome::ok, std::move(line)}; }
  static OutputStatus dropped_frame(std::string line = {}) { return {OutputOutcome::dropped, std::move(line)}; }
  static OutputStatus bad_input(std::string line) { return {OutputOutcome::bad_input, std::move(line)}; }
  static OutputStatus failure(std::string line) { return {OutputOutcome::failure, std::move(line)}; }

  bool ok() const { return outcome == OutputOutcome::ok; }
  bool dropped() const { return outcome == OutputOutcome::dropped; }
  // bad_input or failure: the output will take no more frames.
  bool failed() const { return outcome == OutputOutcome::bad_input || outcome == OutputOutcome::failure; }
  // The status a command exits with for it: 0, 2 (bad input) or 1.
  int exit_status() const { return outcome == OutputOutcome::bad_input ? 2 : outcome == OutputOutcome::failure ? 1 : 0; }

  // Transitional: the failure's line ("" when none failed), so the app's
  // `std::string error = output->finish()` compiles until it feeds an OutputSet.
  operator const std::string&() const { return failed() ? message : kNone; }

 private:
  static inline const std::string kNone;
};

// Frames an output was offered, wrote and dropped. After finish(),
// written + dropped == offered; before, the difference is in flight.
struct OutputCounts {
  std::int64_t offered = 0;
  std::int64_t written = 0;  // a target output: presented
  std::int64_t dropped = 0;  // it was behind, its device away, it had failed, or the read-back was behind
};

class Output {
 public:
  // What an output takes each frame.
  enum class Needs {
    target,  // the frame itself, on the GPU: present(), on the GL thread (the window, the watch)
    pixels,  // its pixels, read back: write(), on a thread of the output's own (files, recorder, v4l2, snapshot)
  };

  virtual ~Output() = default;
  virtual Needs needs() const = 0;
  // Pixel outputs: how many frames may wait for write() before the next is
  // dropped (live) or waited for (render). Asked once, at begin.
  virtual int frames_queued() const { return 2; }

  // GL thread, before the first frame: checks what it was given and sizes
  // every buffer it needs. bad_input or failure: it is not begun, nothing
  // is left behind, and neither finish() nor abort() is called.
  virtual OutputStatus begin(const OutputFormat& format) = 0;

  // Needs::target. GL thread, once a frame: frame `number` (0, 1, 2, ...),
  // drawn, on the GPU. Must not wait for the GPU (no read-back, no glFinish).
  virtual OutputStatus present(RenderTarget& frame, std::int64_t number);

  // Needs::pixels. GL thread, once a frame before its read-back: whether it
  // wants frame `number` (a snapshot: only the frame after a request).
  virtual bool wants_frame(std::int64_t number);
  // Needs::pixels. GL thread: frame `number`, wanted, could not be given
  // (the read-back or its queue was behind): a snapshot asks again.
  virtual void missed(std::int64_t number);
  // Needs::pixels. The output's own thread (never the GL thread, never two
  // calls at once), numbers increasing, with gaps where frames were dropped:
  // frame `number`'s pixels, RGB8, row 0 at the top, at begin's size. They
  // are the set's, reused: valid during the call only. ok: written;
  // dropped: not, and it goes on; failure: it stopped, and takes no more.
  virtual OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number);

  // GL thread, after the last frame, once every write() has returned:
  // the result under its final name (partial files moved into place).
  virtual OutputStatus finish() = 0;
  // GL thread, instead of finish(), once no write() runs: stops at once.
  // A file output removes what it partly wrote; a live recording is left
  // as a crash leaves it (it plays to there).
  virtual void abort() = 0;

  // Any thread.
  OutputCounts counts() const;

  // Transitional, for the app's frame loops until they feed an OutputSet:
  // begin at width x height, and present one frame synchronously (a pixel
  // output reads the target back and writes on the calling thread).
  // "" or the failure's line.
  std::string begin(int width, int height, double fps);
  std::string present(RenderTarget& frame);

 protected:
  // Counting, by whatever drives the output: the OutputSet, a PixelLane, or
  // the transitional calls above and in the outputs that keep them.
  void count_offered() { offered_.fetch_add(1, std::memory_order_relaxed); }
  void count(const OutputStatus& fate);  // written (ok) or dropped (anything else)

 private:
  friend class OutputSet;
  friend class PixelLane;
  friend class OutputRecorder;  // transitional
  std::atomic<std::int64_t> offered_{0}, written_{0}, dropped_{0};
  std::int64_t transitional_number_ = 0;
};

class NullOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  Needs needs() const override { return Needs::target; }
  OutputStatus begin(const OutputFormat&) override { return {}; }
  OutputStatus present(RenderTarget&, std::int64_t) override { return {}; }
  OutputStatus finish() override { return {}; }
  void abort() override {}
};

// The live window: shows the frame letterboxed, with any messages and the
// overlay (the control panel) drawn over it through Dear ImGui, and swaps
// (which may wait for the display: that is the loop's pace, not a stall).
class WindowOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  explicit WindowOutput(WindowContext& window) : window_(window) {}
  Needs needs() const override { return Needs::target; }
  // Called each frame between the blit and the swap, where ImGui may draw.
  void set_overlay(std::function<void()> overlay) { overlay_ = std::move(overlay); }
  // Shown on every frame until replaced; empty: none.
  void set_messages(const std::vector<std::string>& lines) { messages_ = lines; }
  OutputStatus begin(const OutputFormat&) override { return {}; }
  OutputStatus present(RenderTarget& frame, std::int64_t number) override;
  OutputStatus finish() override { return {}; }
  void abort() override {}

 private:
  WindowContext& window_;
  std::vector<std::string> messages_;
  std::function<void()> overlay_;
};

// Frames read back as RGBA with straight alpha (render_target.hpp,
// "Alpha"), for the file outputs begun with alpha (render --alpha): the
// shared read-back is RGB, so such an output takes the frame on the GPU
// (Needs::target) and reads it through a ring of its own, without waiting
// while the ring has room; when it is full (render loses nothing) it waits
// for the oldest. Each landed frame is written on the GL thread, in order.
class RgbaReadBack {
 public:
  // GL thread, at begin: "" or what GL could not make.
  std::string begin(int width, int height);
  // GL thread, once a frame: the landed read-backs to `write` (a callable
  // taking const RgbaPixels& and returning OutputStatus), then this frame's
  // started. The first failure of `write`, or GL's.
  template <class Write>
  OutputStatus present(const RenderTarget& frame, std::int64_t number, Write&& write) {
    while (!ring_.empty() && (ring_.oldest_ready() || ring_.full()))
      if (OutputStatus status = deliver(write); status.failed()) return status;
    ring_.start(frame, number);
    return {};
  }
  // GL thread, at finish: every read-back in flight to `write`.
  template <class Write>
  OutputStatus drain(Write&& write) {
    while (!ring_.empty())
      if (OutputStatus status = deliver(write); status.failed()) return status;
    return {};
  }
  void abort();

 private:
  // The oldest read-back (waited for) straightened into pixels_, or null when GL lost it.
  const RgbaPixels* take_oldest();
  template <class Write>
  OutputStatus deliver(Write& write) {
    const RgbaPixels* pixels = take_oldest();
    if (!pixels) return OutputStatus::failure("--alpha: the GPU's read-back failed");
    return write(*pixels);
  }
  ReadBackRing ring_;
  RgbaPixels pixels_;
};

// Render's PNG sequence: frames frame_00000.png, frame_00001.png, ... in
// `folder`, numbered as written, each into `folder`/.partial-PID/ (locked
// while it is written: live::PartialFile) and moved into place on finish()
// (stale frames of an earlier, longer render removed, and the partial
// folders of renders that were cut off). `alpha` (--alpha): 4-channel PNGs
// with straight alpha, read back by the output itself (RgbaReadBack) and
// written on the GL thread; else RGB, on the output's own thread.
class PngSequenceOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  explicit PngSequenceOutput(std::filesystem::path folder, bool alpha = false);
  ~PngSequenceOutput() override;
  Needs needs() const override { return alpha_ ? Needs::target : Needs::pixels; }
  int frames_queued() const override { return 3; }
  OutputStatus begin(const OutputFormat& format) override;
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  OutputStatus present(RenderTarget& frame, std::int64_t number) override;  // alpha
  OutputStatus finish() override;
  void abort() override;

 private:
  OutputStatus write_rgba(const RgbaPixels& pixels);
  std::filesystem::path folder_;
  bool alpha_ = false;
  live::PartialFile partial_;
  std::int64_t frames_ = 0;
  std::vector<std::uint8_t> bgr_;
  RgbaReadBack rgba_;
  bool open_ = false;
};

// Render's intermediate video (render/h264_writer.hpp, IntermediateWriter):
// FILE.mov ProRes 4444, FILE.mkv FFV1, with alpha when `alpha` (--alpha:
// read back by the output itself, RgbaReadBack, and encoded on the GL
// thread), else opaque (pixels on the output's own thread). Written to
// FILE.partial-PID.EXT and moved to FILE on finish(), as Mp4Output.
class IntermediateOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  IntermediateOutput(std::filesystem::path file, bool alpha);
  ~IntermediateOutput() override;
  Needs needs() const override { return alpha_ ? Needs::target : Needs::pixels; }
  int frames_queued() const override { return 3; }
  OutputStatus begin(const OutputFormat& format) override;
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  OutputStatus present(RenderTarget& frame, std::int64_t number) override;  // alpha
  OutputStatus finish() override;
  void abort() override;

 private:
  OutputStatus write_rgba(const RgbaPixels& pixels);
  struct Encoder;
  std::filesystem::path file_;
  bool alpha_;
  live::PartialFile partial_;
  std::unique_ptr<Encoder> encoder_;
  RgbaReadBack rgba_;
};

// Render's video: H.264 in MP4 through FFmpeg (veryfast, CRF 18), written
// to FILE.partial-PID.mp4 (locked while it is written: live::PartialFile)
// and moved to FILE on finish(). FILE as live::resolve_output_file finds it:
// a symlink's target is written, a folder or a device refused at begin().
class Mp4Output final : public Output {
 public:
  using Output::begin;
  using Output::present;
  explicit Mp4Output(std::filesystem::path file);
  ~Mp4Output() override;
  Needs needs() const override { return Needs::pixels; }
  int frames_queued() const override { return 3; }
  OutputStatus begin(const OutputFormat& format) override;
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  OutputStatus finish() override;
  void abort() override;

 private:
  struct Encoder;
  std::filesystem::path file_, target_;
  live::PartialFile partial_;
  std::unique_ptr<Encoder> encoder_;
};

// A PNG of the frame after each request() (live's snapshot key), written on
// its own thread as live::write_output_file writes: under a partial name
// moved to FILE, a symlink's target, a device in place. Each snapshot says
// "snapshot: FILE" (or why it could not be written) through its status; a
// snapshot that cannot be written does not stop the next.
class SnapshotOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  Needs needs() const override { return Needs::pixels; }
  // GL thread: the next frame read back goes to `file` (".png"). A second
  // request before that frame replaces the first's name.
  void request(std::filesystem::path file);
  OutputStatus begin(const OutputFormat& format) override;
  bool wants_frame(std::int64_t number) override;
  void missed(std::int64_t number) override;
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  OutputStatus finish() override { return {}; }
  void abort() override {}

 private:
  std::filesystem::path asked_;  // GL thread: waiting for a frame
  bool asking_ = false;
  std::mutex mutex_;             // taken_: from the GL thread to the writer
  std::vector<std::pair<std::int64_t, std::filesystem::path>> taken_;
  std::vector<std::uint8_t> bgr_, png_;  // the writer's
};

// The installation's watch: a small picture of the frame (or of another
// picture, set_source()) every few frames, scaled on the GPU and read back
// without waiting, handed to `on_picture` on the GL thread a frame or two
// later with the number of the frame it was taken at.
class WatchOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  // GL thread, from within present() (or finish(), for the last one in
  // flight): must not call back into the set.
  using PictureCallback = std::function<void(std::int64_t number, const capture::PixelBuffer& picture)>;

  // Pictures `width` wide (height to the frame's aspect, at least 16),
  // `looks_per_second` of the frames' rate: every round(fps / looks)th frame
  // (25 fps, 4 a second: every 6th; no rate given at begin: every frame).
  WatchOutput(int width, double looks_per_second, PictureCallback on_picture);
  Needs needs() const override { return Needs::target; }
  // GL thread: what the next present() looks at (if it is a look) instead
  // of the frame presented, for that present only (the installation, each
  // frame: the scene's own picture, not the crossfade). Not kept after it,
  // so a scene gone leaves nothing dangling.
  void set_source(const RenderTarget* picture) { source_ = picture; }
  // GL thread: no looks while paused (a crossfade); the first after resuming comes at once.
  void set_paused(bool paused);
  int picture_width() const { return width_; }
  int picture_height() const { return height_; }
  OutputStatus begin(const OutputFormat& format) override;
  OutputStatus present(RenderTarget& frame, std::int64_t number) override;
  OutputStatus finish() override;
  void abort() override;

 private:
  bool deliver(bool wait);

  int width_, height_ = 0;
  double looks_per_second_;
  PictureCallback on_picture_;
  std::int64_t every_ = 1, last_look_ = -1;
  bool paused_ = false;
  const RenderTarget* source_ = nullptr;
  std::unique_ptr<RenderTarget> small_;
  ReadBackRing ring_;
  capture::PixelBuffer picture_;
};

// Reads an image (PNG, JPEG, ...) as RGB, scaled to width x height. "" or what is wrong with it.
std::string read_image(const std::filesystem::path& path, int width, int height, capture::PixelBuffer& out);

// Writes `rgb` to a PNG (fast compression). "" or what went wrong.
std::string write_png(const capture::PixelBuffer& rgb, const std::filesystem::path& path);

// Picks the output a command-line OUT names: "*.mp4" H.264, "*.mov" ProRes
// 4444, "*.mkv" FFV1, "*/" a PNG folder; `alpha` (--alpha): the PNGs, the
// .mov and the .mkv carry alpha (an .mp4 cannot: it is written opaque).
// Returns nullptr and sets `error` otherwise.
std::unique_ptr<Output> make_file_output(const std::string& out, std::string& error, bool alpha = false);
// Whether the file output OUT names can carry alpha (PNG folder, .mov, .mkv).
bool file_output_takes_alpha(const std::string& out);

}  // namespace cubism::render
