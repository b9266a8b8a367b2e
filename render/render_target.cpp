// RenderTarget: FBO, read-back, window blit; ReadBackRing: the read-back that does not wait.
#include "render/render_target.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "render/gl_context.hpp"

namespace cubism::render {

RenderTarget::RenderTarget(int width, int height) : width_(width), height_(height) {
  // A constructor that throws runs no destructor: whatever leaves part way
  // (GL's refusal below, the pixels' memory) deletes the names made so far.
  try {
    make(width, height);
  } catch (...) {
    delete_names();
    throw;
  }
}

void RenderTarget::make(int width, int height) {
  take_gl_error();  // what came before is not this target's
  glGenTextures(1, &colour_);
  glBindTexture(GL_TEXTURE_2D, colour_);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, width, height);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glGenTextures(1, &depth_);
  glBindTexture(GL_TEXTURE_2D, depth_);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_DEPTH_COMPONENT24, width, height);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_NONE);
  glGenFramebuffers(1, &framebuffer_);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colour_, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, depth_, 0);
  const bool complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  glGenFramebuffers(1, &colour_only_framebuffer_);
  glBindFramebuffer(GL_FRAMEBUFFER, colour_only_framebuffer_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colour_, 0);
  const bool colour_complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  // The textures' storage failing (out of memory) leaves them empty, and a
  // framebuffer over them may still say complete: black pictures.
  const std::string error = take_gl_error();
  if (!complete || !colour_complete || !error.empty())
    throw std::runtime_error("OpenGL cannot make an offscreen picture of " + std::to_string(width) + "x" +
                             std::to_string(height) + (error.empty() ? std::string(" (framebuffer incomplete)") : " (" + error + ")"));
  pixels_.resize(width, height);
  row_.resize(static_cast<std::size_t>(width) * 3);
}

RenderTarget::~RenderTarget() { delete_names(); }

void RenderTarget::delete_names() {
  // Deleting name 0 is nothing: a name not made yet is skipped.
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteFramebuffers(1, &colour_only_framebuffer_);
  glDeleteTextures(1, &depth_);
  glDeleteTextures(1, &colour_);
  framebuffer_ = colour_only_framebuffer_ = colour_ = depth_ = 0;
}

void RenderTarget::bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glViewport(0, 0, width_, height_);
}

void RenderTarget::bind_colour_only() const {
  glBindFramebuffer(GL_FRAMEBUFFER, colour_only_framebuffer_);
  glViewport(0, 0, width_, height_);
}

const capture::PixelBuffer& RenderTarget::read_back() {
  if (read_back_valid_) return pixels_;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGB, GL_UNSIGNED_BYTE, pixels_.rgb.data());
  // GL rows run bottom-up; ours top-down.
  const std::size_t stride = static_cast<std::size_t>(width_) * 3;
  for (int y = 0; y < height_ / 2; ++y) {
    std::uint8_t* top = pixels_.rgb.data() + static_cast<std::size_t>(y) * stride;
    std::uint8_t* bottom = pixels_.rgb.data() + static_cast<std::size_t>(height_ - 1 - y) * stride;
    std::memcpy(row_.data(), top, stride);
    std::memcpy(top, bottom, stride);
    std::memcpy(bottom, row_.data(), stride);
  }
  read_back_valid_ = true;
  return pixels_;
}

const RgbaPixels& RenderTarget::read_back_rgba() {
  if (rgba_valid_) return rgba_;
  rgba_.resize(width_, height_);
  gl_rgba_.resize(rgba_.rgba.size());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, gl_rgba_.data());
  straighten_rows_top_down(gl_rgba_.data(), rgba_);
  rgba_valid_ = true;
  return rgba_;
}

void RenderTarget::clear() {
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  invalidate();
}

void RenderTarget::copy_to(RenderTarget& into) const {
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, into.framebuffer_);
  glBlitFramebuffer(0, 0, width_, height_, 0, 0, into.width_, into.height_, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  into.invalidate();
}

void RenderTarget::copy_centred_to(RenderTarget& into) const {
  into.clear();
  const int x = static_cast<int>(std::floor((into.width_ - width_) / 2.0));
  const int y = static_cast<int>(std::floor((into.height_ - height_) / 2.0));
  // Both rectangles cut to what lies inside both pictures: a 1:1 copy.
  const int dx0 = std::max(0, x), dy0 = std::max(0, y);
  const int dx1 = std::min(into.width_, x + width_), dy1 = std::min(into.height_, y + height_);
  if (dx1 > dx0 && dy1 > dy0) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, into.framebuffer_);
    glBlitFramebuffer(dx0 - x, dy0 - y, dx1 - x, dy1 - y, dx0, dy0, dx1, dy1, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
  }
  into.invalidate();
}

void RenderTarget::blit_to_window(int window_width, int window_height) const {
  const auto [x, y, w, h] = letterbox(window_width, window_height, width_, height_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glViewport(0, 0, window_width, window_height);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glBlitFramebuffer(0, 0, width_, height_, x, y, x + w, y + h, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

ReadBackRing::~ReadBackRing() { destroy(); }

void ReadBackRing::destroy() {
  for (Slot& slot : buffers_) {
    if (slot.fence) glDeleteSync(slot.fence);
    if (slot.mapped) {
      glBindBuffer(GL_PIXEL_PACK_BUFFER, slot.buffer);
      glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
    }
    if (slot.buffer) glDeleteBuffers(1, &slot.buffer);
  }
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  buffers_.clear();
  head_ = count_ = 0;
}

std::string ReadBackRing::create(int width, int height, int depth, int channels) {
  destroy();
  channels_ = channels == 4 ? 4 : 3;
  if (width <= 0 || height <= 0 || depth <= 0)
    return "output read-back: no picture of " + std::to_string(width) + "x" + std::to_string(height) + " to read";
  width_ = width;
  height_ = height;
  for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; ++i) {
  }  // errors of earlier work are not ours
  const auto bytes = static_cast<GLsizeiptr>(width) * height * channels_;
  buffers_.resize(static_cast<std::size_t>(depth));
  for (Slot& slot : buffers_) {
    glGenBuffers(1, &slot.buffer);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, slot.buffer);
    glBufferData(GL_PIXEL_PACK_BUFFER, bytes, nullptr, GL_STREAM_READ);
  }
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  if (const GLenum error = glGetError(); error != GL_NO_ERROR) {
    destroy();
    return "output read-back: cannot make " + std::to_string(depth) + " pixel buffers of " + std::to_string(width) + "x" +
           std::to_string(height) + (error == GL_OUT_OF_MEMORY ? " (out of GPU memory)" : " (GL error " + std::to_string(error) + ")");
  }
  return {};
}

int ReadBackRing::start(const RenderTarget& target, std::int64_t number) {
  const int position = (head_ + count_) % static_cast<int>(buffers_.size());
  Slot& slot = buffers_[static_cast<std::size_t>(position)];
  glBindFramebuffer(GL_READ_FRAMEBUFFER, target.framebuffer());
  glBindBuffer(GL_PIXEL_PACK_BUFFER, slot.buffer);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, channels_ == 4 ? GL_RGBA : GL_RGB, GL_UNSIGNED_BYTE, nullptr);  // into the buffer: returns at once
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);  // later glReadPixels (read_back) write to client memory again
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  slot.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  glFlush();  // the fence (and the copy before it) reach the GPU now, not at the next swap
  slot.number = number;
  ++count_;
  return position;
}

bool ReadBackRing::oldest_ready() {
  if (count_ == 0) return false;
  Slot& slot = buffers_[static_cast<std::size_t>(head_)];
  if (!slot.fence) return true;
  const GLenum state = glClientWaitSync(slot.fence, 0, 0);
  return state == GL_ALREADY_SIGNALED || state == GL_CONDITION_SATISFIED || state == GL_WAIT_FAILED;  // failed: map says so
}

bool ReadBackRing::wait_oldest() {
  if (count_ == 0) return false;
  Slot& slot = buffers_[static_cast<std::size_t>(head_)];
  if (!slot.fence) return true;
  for (;;) {
    const GLenum state = glClientWaitSync(slot.fence, GL_SYNC_FLUSH_COMMANDS_BIT, 1'000'000'000);
    if (state == GL_ALREADY_SIGNALED || state == GL_CONDITION_SATISFIED) return true;
    if (state == GL_WAIT_FAILED) return false;
  }
}

std::int64_t ReadBackRing::oldest_number() const {
  return count_ == 0 ? -1 : buffers_[static_cast<std::size_t>(head_)].number;
}

const std::uint8_t* ReadBackRing::map_oldest() {
  if (count_ == 0) return nullptr;
  Slot& slot = buffers_[static_cast<std::size_t>(head_)];
  glBindBuffer(GL_PIXEL_PACK_BUFFER, slot.buffer);
  void* rows = glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0, static_cast<GLsizeiptr>(width_) * height_ * channels_,
                                GL_MAP_READ_BIT);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  slot.mapped = rows != nullptr;
  return static_cast<const std::uint8_t*>(rows);
}

void ReadBackRing::release_oldest() {
  if (count_ == 0) return;
  Slot& slot = buffers_[static_cast<std::size_t>(head_)];
  if (slot.mapped) {
    glBindBuffer(GL_PIXEL_PACK_BUFFER, slot.buffer);
    glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    slot.mapped = false;
  }
  if (slot.fence) glDeleteSync(slot.fence);
  slot.fence = nullptr;
  slot.number = -1;
  head_ = (head_ + 1) % static_cast<int>(buffers_.size());
  --count_;
}

void copy_rows_top_down(const std::uint8_t* gl_rows, capture::PixelBuffer& into) {
  const std::size_t stride = static_cast<std::size_t>(into.width) * 3;
  for (int y = 0; y < into.height; ++y)
    std::memcpy(into.rgb.data() + static_cast<std::size_t>(y) * stride,
                gl_rows + static_cast<std::size_t>(into.height - 1 - y) * stride, stride);
}

void straighten_rows_top_down(const std::uint8_t* gl_rows, RgbaPixels& into) {
  const std::size_t stride = static_cast<std::size_t>(into.width) * 4;
  for (int y = 0; y < into.height; ++y) {
    const std::uint8_t* from = gl_rows + static_cast<std::size_t>(into.height - 1 - y) * stride;
    std::uint8_t* to = into.rgba.data() + static_cast<std::size_t>(y) * stride;
    for (std::size_t i = 0; i < stride; i += 4) {
      const unsigned a = from[i + 3];
      if (a == 255) {
        std::memcpy(to + i, from + i, 4);
        continue;
      }
      for (int c = 0; c < 3; ++c)
        to[i + c] = a == 0 ? 0 : static_cast<std::uint8_t>(std::min(255u, (from[i + c] * 255u + a / 2) / a));
      to[i + 3] = static_cast<std::uint8_t>(a);
    }
  }
}

}  // namespace cubism::render
