// RenderTarget: FBO, read-back, window blit.
#include "render/render_target.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace cubism::render {

RenderTarget::RenderTarget(int width, int height) : width_(width), height_(height) {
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
  if (!complete || glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("cannot make an offscreen framebuffer of " + std::to_string(width) + "x" +
                             std::to_string(height));
  pixels_.resize(width, height);
  row_.resize(static_cast<std::size_t>(width) * 3);
}

RenderTarget::~RenderTarget() {
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteFramebuffers(1, &colour_only_framebuffer_);
  glDeleteTextures(1, &depth_);
  glDeleteTextures(1, &colour_);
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

Letterbox letterbox(int window_width, int window_height, int width, int height) {
  const double scale = std::min(static_cast<double>(window_width) / width, static_cast<double>(window_height) / height);
  const int w = static_cast<int>(width * scale), h = static_cast<int>(height * scale);
  return {(window_width - w) / 2, (window_height - h) / 2, w, h};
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

}  // namespace cubism::render
