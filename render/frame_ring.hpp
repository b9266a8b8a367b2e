// The cube's frames on the GPU: one 2D texture array with a layer per ring
// slot, each frame uploaded once. GL thread only.
#pragma once

#include <atomic>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "live/video_cube.hpp"
#include "render/gl.hpp"

namespace cubism::render {

class FrameRing {
 public:
  FrameRing() = default;
  ~FrameRing();
  FrameRing(const FrameRing&) = delete;
  FrameRing& operator=(const FrameRing&) = delete;
  // The texture goes with the move (a ring reserved before its owner is
  // made); the ring moved from is empty.
  FrameRing(FrameRing&& other) noexcept;
  FrameRing& operator=(FrameRing&& other) noexcept;

  // Uploads every frame the cube holds that is newer than the last uploaded.
  // Frames the cube lost before they could be uploaded are counted. Returns
  // the number uploaded.
  // When GL cannot make the texture (out of memory), nothing is uploaded
  // and failure() says so; the next sync tries again.
  int sync(const live::VideoCube& cube, std::int64_t upto = std::numeric_limits<std::int64_t>::max());
  // Makes the texture for `layers` frames of width x height now (before the
  // first frame): "" or one line saying why GL cannot.
  std::string reserve(int width, int height, int layers);
  // "" while the texture is there or not yet needed, else why the last sync could not make it.
  const std::string& failure() const { return failure_; }
  // Forgets the frames uploaded, keeping the texture, for another cube
  // (numbered from 0 again) of the same size to reuse: no allocation then.
  void reset() {
    oldest_ = 0;
    newest_ = -1;
    missed_ = 0;
  }

  GLuint texture() const { return texture_; }
  int layers() const { return layers_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // The window of frames on the GPU; oldest() > newest() while empty.
  std::int64_t oldest() const { return oldest_; }
  std::int64_t newest() const { return newest_; }
  int layer_of(std::int64_t n) const { return static_cast<int>(n % layers_); }
  std::int64_t missed() const { return missed_; }
  // Frames every ring of the process has uploaded (tests: several outputs
  // of one loop upload each camera frame once, as one output does).
  static std::int64_t uploads_in_process() { return uploads_in_process_.load(std::memory_order_relaxed); }

 private:
  std::string allocate(int width, int height, int layers);

  GLuint texture_ = 0;
  int width_ = 0, height_ = 0, layers_ = 0;
  std::int64_t oldest_ = 0;
  std::int64_t newest_ = -1;
  std::int64_t missed_ = 0;
  std::string failure_;
  static inline std::atomic<std::int64_t> uploads_in_process_{0};
  std::vector<capture::Frame> taking_;  // sync: the handles of the frames to upload (their pixels held), reused
};

}  // namespace cubism::render
