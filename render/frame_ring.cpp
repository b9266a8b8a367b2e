// FrameRing: allocation and once-per-frame upload.
#include "render/frame_ring.hpp"

#include <algorithm>
#include <utility>

#include "render/gl_context.hpp"

namespace cubism::render {

FrameRing::~FrameRing() {
  if (texture_) glDeleteTextures(1, &texture_);
}

FrameRing::FrameRing(FrameRing&& other) noexcept { *this = std::move(other); }

FrameRing& FrameRing::operator=(FrameRing&& other) noexcept {
  if (this == &other) return *this;
  if (texture_) glDeleteTextures(1, &texture_);
  texture_ = std::exchange(other.texture_, 0);
  width_ = std::exchange(other.width_, 0);
  height_ = std::exchange(other.height_, 0);
  layers_ = std::exchange(other.layers_, 0);
  oldest_ = std::exchange(other.oldest_, 0);
  newest_ = std::exchange(other.newest_, -1);
  missed_ = std::exchange(other.missed_, 0);
  failure_ = std::move(other.failure_);
  other.failure_.clear();
  taking_ = std::move(other.taking_);
  return *this;
}

std::string FrameRing::allocate(int width, int height, int layers) {
  // sync's handles, for at most a ring of frames: made with the texture
  // (before the first frame, by reserve()), not in a show's frame loop.
  taking_.reserve(static_cast<std::size_t>(std::max(0, layers)));
  if (texture_) glDeleteTextures(1, &texture_);
  take_gl_error();  // what came before is not this texture's
  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D_ARRAY, texture_);
  glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_RGBA8, width, height, layers);
  if (const std::string error = take_gl_error(); !error.empty()) {
    glDeleteTextures(1, &texture_);
    texture_ = 0;
    width_ = height_ = layers_ = 0;
    return "OpenGL cannot make the cube's texture of " + std::to_string(layers) + " frames of " + std::to_string(width) +
           "x" + std::to_string(height) + " (" + std::to_string(static_cast<long long>(width) * height * layers * 4 >> 20) +
           " MiB, " + error + "): lower --past or --lookahead, or give a smaller input";
  }
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  width_ = width;
  height_ = height;
  layers_ = layers;
  return {};
}

std::string FrameRing::reserve(int width, int height, int layers) {
  failure_ = allocate(width, height, layers);
  return failure_;
}

int FrameRing::sync(const live::VideoCube& cube, std::int64_t upto) {
  // No further than `upto`: frames stored since the caller chose its time
  // would overwrite the layers of the frames that time shows.
  const std::int64_t newest = std::min(cube.newest(), upto);
  if (newest < 0 || newest <= newest_) return 0;
  const std::int64_t cube_oldest = cube.oldest();  // before the analysis can move it on
  int uploaded = 0;
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  // Frames older than the ring can hold would be overwritten anyway.
  std::int64_t first = std::max(newest_ + 1, newest - cube.capacity() + 1);
  missed_ += first - (newest_ + 1);
  // Every frame's handle first, its pixels held from then on: the analysis
  // may store frames meanwhile (a burst of stand-ins after a stall moves a
  // small cube on by dozens), and uploading one by one from the cube found
  // the later ones already overwritten.
  taking_.clear();
  taking_.reserve(static_cast<std::size_t>(cube.capacity()));  // at most a cube of them: made once
  for (std::int64_t n = first; n <= newest; ++n) taking_.push_back(cube.frame(n));
  for (std::int64_t n = first; n <= newest; ++n) {
    const capture::Frame& frame = taking_[static_cast<std::size_t>(n - first)];
    if (!frame.valid()) {
      ++missed_;
      continue;
    }
    if (!texture_ || frame.width != width_ || frame.height != height_ || cube.capacity() != layers_) {
      failure_ = allocate(frame.width, frame.height, cube.capacity());
      if (!failure_.empty()) {
        taking_.clear();
        return uploaded;  // newest_ kept: the frames are tried again
      }
    }
    glBindTexture(GL_TEXTURE_2D_ARRAY, texture_);
    glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, layer_of(n), width_, height_, 1, GL_RGB, GL_UNSIGNED_BYTE,
                    frame.pixels->rgb.data());
    ++uploaded;
    uploads_in_process_.fetch_add(1, std::memory_order_relaxed);
  }
  newest_ = newest;
  oldest_ = std::max<std::int64_t>(std::max<std::int64_t>(0, cube_oldest), newest - layers_ + 1);
  taking_.clear();  // the pixels go back to their pool
  return uploaded;
}

}  // namespace cubism::render
