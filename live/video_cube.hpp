// The sliding space-time video cube: a ring of past + 1 + lookahead slots,
// each holding a frame and its analysis.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <vector>

#include <glm/vec3.hpp>

#include "capture/frame.hpp"

namespace cubism::live {

// Per-frame analysis. Written by the analysis thread before the slot is published.
struct FrameAnalysis {
  int width = 0;   // analysis resolution (at most analysis_height rows)
  int height = 0;
  std::vector<float> grey;   // luma 0..1, width * height
  glm::vec3 mean_colour{0};  // 0..255
};

struct CubeSlot {
  std::int64_t index = -1;
  capture::Frame frame;
  FrameAnalysis analysis;
};

// Threads: the analysis thread is the only writer (store) and may read any
// slot it holds. Other threads read frames through frame(n), which copies the
// frame's shared handle under a short lock, and newest()/oldest().
class VideoCube {
 public:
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
  // (its analysis buffers keep their capacity). Then publish(n).
  CubeSlot& prepare(std::int64_t n, capture::Frame frame);
  void publish(std::int64_t n);

  // Analysis thread only.
  const CubeSlot& slot(std::int64_t n) const { return slots_[static_cast<std::size_t>(ring_index(n))]; }

  // Any thread: the frame with index n, or an invalid frame if the ring no longer (or not yet) holds it.
  capture::Frame frame(std::int64_t n) const;

  // Analysis thread: colour (0..255) at pixel coordinates (x, y) of the input
  // frame and cube time t: bilinear in space, linear in time, clamped to the
  // frame and to the frames held.
  glm::vec3 sample(float x, float y, double t) const;

 private:
  glm::vec3 sample_frame(const capture::Frame& frame, float x, float y) const;

  int past_;
  int lookahead_;
  std::vector<CubeSlot> slots_;
  std::atomic<std::int64_t> newest_{-1};
  std::int64_t first_ = -1;  // first index ever stored
  mutable std::mutex frame_mutex_;  // guards slots_[i].frame handles against concurrent frame(n)
};

}  // namespace cubism::live
