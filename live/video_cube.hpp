// The sliding space-time video cube: a ring of past + 1 + lookahead slots,
// each holding a frame and its analysis.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "capture/frame.hpp"
#include "live/summed_area_ring.hpp"

namespace cubism::live {

// What the analysis computes for a frame: only what the active styles (and
// overlays) ask for, so a style that reads none of it costs no analysis.
struct AnalysisNeeds {
  bool flow_forward = false;   // optical flow from frame n-1 to n
  bool flow_backward = false;  // optical flow from frame n to n-1
  bool flow_valid = false;     // the forward-backward consistency mask (computing it computes both directions)
  bool gradient = false;       // orientation, gradient magnitude
  bool curvature = false;      // change of orientation along the edges
  bool importance = false;     // local colour variance and its summed-area table
  bool colour_sums = false;    // the colour summed-area table
  bool lowpass = false;        // low-pass colour
  AnalysisNeeds& operator|=(const AnalysisNeeds& other);
  // Whether every field `wanted` asks for is here (a slot analysed with these needs serves `wanted`).
  bool covers(const AnalysisNeeds& wanted) const;
  bool any() const {
    return flow_forward || flow_backward || flow_valid || gradient || curvature || importance || colour_sums || lowpass;
  }
  static AnalysisNeeds all() { return {true, true, true, true, true, true, true, true}; }
};

// Whether an analysis with these needs gives summed-area values (the cube's tables).
inline bool gives_sums(const AnalysisNeeds& needs) { return needs.importance || needs.colour_sums; }

// Per-frame analysis, at analysis resolution (the input scaled to at most
// `analysis.height` rows), fields row-major width * height. Written by the
// analysis thread before the slot is published; immutable until the slot is
// reused `capacity` frames later.
struct FrameAnalysis {
  int width = 0;
  int height = 0;
  float scale = 1.0f;            // analysis pixels per input pixel
  AnalysisNeeds computed;        // which of the fields below hold this frame's values
  std::vector<std::uint8_t> grey;      // luma 0..255, when a field made from it is computed (flow, gradient, curvature)
  // Flow: forward from frame n-1 to n on n-1's grid, backward from n to n-1
  // on n's grid, in analysis pixels; zero for the first frame of a stream.
  std::vector<glm::vec2> flow_forward;
  std::vector<glm::vec2> flow_backward;
  // 1 where the forward flow at n-1's pixel lands inside frame n and the
  // backward flow there brings it back (forward-backward consistency).
  std::vector<std::uint8_t> flow_valid;
  std::vector<float> orientation;  // radians in [0, pi): along edges, normal to the gradient
  std::vector<float> magnitude;    // gradient magnitude of luma 0..255 (3x3 Sobel)
  std::vector<float> curvature;    // change of orientation along the edge, radians per pixel
  std::vector<float> variance;     // local colour variance, in (0..255)^2, averaged over R, G, B
  std::vector<glm::vec3> lowpass;  // low-pass colour 0..255
  glm::vec3 mean_colour{0};        // 0..255, when a colour field is computed (importance, colour_sums, lowpass); else 0
  // Shot cuts, always computed (cheap): how much frame n differs from n-1
  // (0 same .. 1 nothing alike), and whether that passed
  // analysis.cut_threshold: frame n begins a new shot. A style ends the old
  // shot's solids at n - 1 and has the new shot's fully grown from n (it
  // ingests n at least L frames before n is shown). False for a stream's
  // first frame and for a frame that stands in for a skipped one.
  float cut_score = 0.0f;
  bool cut = false;
  // What the next frame's cut score compares (FrameAnalyser; fixed size,
  // always computed, whatever `computed` says).
  struct CutSignature {
    static constexpr int kGrid = 16;  // structure cells per side (any aspect)
    static constexpr int kBins = 4;   // colour histogram bins per channel
    std::array<float, kGrid * kGrid> structure{};  // cell luma, zero mean and unit spread over the frame
    std::array<float, kBins * kBins * kBins> histogram{};  // gain-normalised colour, shares summing to 1
    float difference = 0.0f;  // how unlike the frame before it is (before the baseline is taken off)
    float baseline = 0.0f;    // the usual difference of the shot so far (motion)
    bool valid = false;       // computed from this frame's pixels (false: the first of a stream compares to nothing)
  } cut_signature;

  // Bilinear at analysis pixel coordinates (clamped to the frame).
  float sample(const std::vector<float>& field, float x, float y) const;
  glm::vec2 sample(const std::vector<glm::vec2>& field, float x, float y) const;
  glm::vec3 sample(const std::vector<glm::vec3>& field, float x, float y) const;
  // Orientation through its doubled angle, so 179 and 1 degrees average to 0.
  float sample_orientation(float x, float y) const;
};

// A box of the cube for box sums: x in [x0, x1), y in [y0, y1) in analysis
// pixels, frames t0..t1 inclusive.
struct CubeBox {
  int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  std::int64_t t0 = 0, t1 = 0;
  double volume() const {
    return static_cast<double>(x1 - x0) * static_cast<double>(y1 - y0) * static_cast<double>(t1 - t0 + 1);
  }
};

struct CubeSlot {
  std::int64_t index = -1;
  capture::Frame frame;
  FrameAnalysis analysis;
  // The source skipped frame `index` (or the capture queue dropped it):
  // the engine stands in the frame before, its pixels and its analysis
  // without motion, so every later frame keeps the source's time.
  bool stands_in = false;
  // The quality level (live/quality.hpp) frame `index` was analysed at;
  // from kFewerSolidsLevel on, styles seed fewer new solids in it.
  int quality_level = 0;
};

// Threads: the analysis thread is the only writer (store) and may read any
// slot it holds. Other threads read frames through frame(n), which copies the
// frame's shared handle under a short lock, newest()/oldest(), and one
// frame's analysis at a time through hold_analysis(n).
class VideoCube {
 public:
  // A frame's analysis kept from being rewritten while another thread reads
  // it: prepare() waits before it reuses a held slot (at most kHoldWait, so a
  // reader that stalls cannot stop the analysis), and a hold is never given
  // on a slot being rewritten. Released when it goes out of scope.
  class AnalysisHold {
   public:
    AnalysisHold() = default;
    AnalysisHold(const AnalysisHold&) = delete;
    AnalysisHold& operator=(const AnalysisHold&) = delete;
    AnalysisHold(AnalysisHold&& other) noexcept;
    AnalysisHold& operator=(AnalysisHold&& other) noexcept;
    ~AnalysisHold() { release(); }
    void release();
    // The held frame's analysis; null when no frame could be held.
    const FrameAnalysis* analysis() const { return analysis_; }
    std::int64_t index() const { return index_; }

   private:
    friend class VideoCube;
    AnalysisHold(const VideoCube* cube, std::int64_t index, const FrameAnalysis* analysis)
        : cube_(cube), index_(index), analysis_(analysis) {}
    const VideoCube* cube_ = nullptr;
    std::int64_t index_ = -1;
    const FrameAnalysis* analysis_ = nullptr;
  };
  // How long prepare() waits for a reader to let go of the slot it reuses.
  static constexpr int kHoldWaitMs = 500;

  VideoCube(int past, int lookahead);

  int past() const { return past_; }
  int lookahead() const { return lookahead_; }
  int capacity() const { return static_cast<int>(slots_.size()); }

  // Newest stored frame index, -1 before the first.
  std::int64_t newest() const { return newest_.load(std::memory_order_acquire); }
  // Oldest frame still held, -1 before the first.
  std::int64_t oldest() const;
  bool holds(std::int64_t n) const;
  // Ring position of frame n (valid for any n >= 0).
  int ring_index(std::int64_t n) const { return static_cast<int>(n % capacity()); }

  // Analysis thread: the slot that frame n will occupy, to fill in place
  // (its analysis buffers keep their capacity). Then publish(n). Waits while
  // another thread holds the analysis of the frame the slot held.
  CubeSlot& prepare(std::int64_t n, capture::Frame frame, bool stands_in = false);
  void publish(std::int64_t n);

  // Analysis thread only.
  const CubeSlot& slot(std::int64_t n) const { return slots_[static_cast<std::size_t>(ring_index(n))]; }
  // Analysis thread only: a held frame's slot, to analyse it again (a style
  // switch) with more fields than it has. Its frame handle stays as it is,
  // so frame(n) never races with it; its analysis is rewritten, so a
  // thread that reads analysis(n) (the `--show analysis` overlay) must have
  // every frame analysed with everything (EngineOptions::always), and then
  // no slot is ever analysed again.
  CubeSlot& slot_to_reanalyse(std::int64_t n) { return slots_[static_cast<std::size_t>(ring_index(n))]; }

  // Any thread: the frame with index n, or an invalid frame if the ring no longer (or not yet) holds it.
  capture::Frame frame(std::int64_t n) const;
  // Any thread: whether held frame n stands in for a skipped one (false for a frame not held).
  bool stands_in(std::int64_t n) const;

  // Analysis thread: colour (0..255) at pixel coordinates (x, y) of the input
  // frame and cube time t: bilinear in space, linear in time, clamped to the
  // frame and to the frames held.
  glm::vec3 sample(float x, float y, double t) const;

  // Fields at analysis pixel (x, y) and cube time t: bilinear in space,
  // linear in time between the frames either side (clamped to those held).
  // Analysis thread, or any thread for frames at least one frame away from
  // being recycled (the output time's frames always are).
  float sample_field(std::vector<float> FrameAnalysis::*field, float x, float y, double t) const;
  glm::vec2 sample_flow_forward(float x, float y, double t) const;
  glm::vec2 sample_flow_backward(float x, float y, double t) const;
  float sample_orientation(float x, float y, double t) const;
  glm::vec3 sample_lowpass(float x, float y, double t) const;
  // Analysis thread only (another thread holds the analysis first).
  const FrameAnalysis& analysis(std::int64_t n) const { return slot(n).analysis; }
  // One reader thread besides the analysis: holds the analysis of the held
  // frame nearest n that is not being rewritten (n itself unless it is the
  // slot the analysis thread is filling; then a newer one). An empty hold
  // when the cube holds none (or a one-frame cube is being rewritten). One
  // hold at a time: release the last before taking the next.
  AnalysisHold hold_analysis(std::int64_t n) const;
  // How many times prepare() waited for a hold, and gave up waiting.
  int hold_waits() const { return hold_waits_.load(std::memory_order_relaxed); }
  int hold_timeouts() const { return hold_timeouts_.load(std::memory_order_relaxed); }
  // Every slot's analysis, to size ahead of the frames: before the
  // analysis thread starts only.
  template <typename Fn>
  void for_each_analysis(Fn&& fn) {
    for (CubeSlot& slot : slots_) fn(slot.analysis);
  }

  // The summed-area tables (variance, R, G, B), made at the first frame a
  // style asks for them (or by reserve_sums) and kept from then on: only
  // frames of another analysis size make them anew. Their layers run over
  // consecutive frames.
  // Analysis thread: adds frame n's layer, after the newest one held; a
  // frame whose layer is held already is left as it is (the same frame
  // analysed again gives the same values); any other frame starts the
  // layers afresh at n, in the same memory.
  void add_sums(std::int64_t n, int width, int height, std::span<const std::uint32_t> values);
  // Analysis thread: frame n repeats frame n - 1's values (a stand-in): its
  // layer is made from the layers held, without the values. Only when n - 1
  // is the newest layer held (otherwise n gets none, as a frame analysed
  // without sums); true when it was added.
  bool repeat_sums(std::int64_t n);
  // Makes the tables for frames of width x height now, if they are not.
  // Making them touches no memory (the first frames' layers do), unless
  // `map_now`: then all their memory is mapped here, before any frame.
  void reserve_sums(int width, int height, bool map_now = false);
  bool has_sums() const { return sums_ != nullptr; }
  // The frames whose layers are held: sums_oldest()..sums_newest(), -1 for none.
  std::int64_t sums_oldest() const { return sums_ ? sums_->oldest() : -1; }
  std::int64_t sums_newest() const { return sums_ ? sums_->newest() : -1; }
  bool sums_hold(std::int64_t n) const { return sums_ && sums_->holds(n); }
  // How many times the tables were made (once per analysis size; a style switch makes none).
  int sums_made() const { return sums_made_; }
  // Sums over a box, exact: variance (rounded to integers per pixel) and colour.
  std::uint64_t variance_sum(const CubeBox& box) const;
  glm::dvec3 colour_sum(const CubeBox& box) const;
  // The importance of `box` within `whole` for a style's importance_blend b:
  // (1 - b) * its share of the volume + b * its share of the variance.
  double importance(const CubeBox& box, const CubeBox& whole, double blend) const;

 private:
  template <typename T, typename Sample>
  T in_time(double t, Sample&& sample) const;

  glm::vec3 sample_frame(const capture::Frame& frame, float x, float y) const;

  int past_;
  int lookahead_;
  std::vector<CubeSlot> slots_;
  std::atomic<std::int64_t> newest_{-1};
  std::atomic<std::int64_t> first_{-1};  // first index ever stored
  // The hold handshake, sequentially consistent on both sides: the reader
  // publishes the frame it reads and then looks at the one being written,
  // the analysis thread the reverse, so at least one of them sees the other.
  mutable std::atomic<std::int64_t> reading_{-1};  // frame whose analysis is held, -1 for none
  std::atomic<std::int64_t> writing_{-1};          // frame between prepare() and publish(), -1 for none
  std::atomic<int> hold_waits_{0};
  std::atomic<int> hold_timeouts_{0};
  // Variance, R, G, B in 64-bit cells: one interleaved table is cheaper to
  // keep than a 64-bit variance and a 32-bit colour table apart (measured).
  std::unique_ptr<SummedAreaRing> sums_;
  int sums_made_ = 0;
  mutable std::mutex frame_mutex_;  // guards slots_[i].frame handles against concurrent frame(n)
};

}  // namespace cubism::live
