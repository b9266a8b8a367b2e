// An offscreen framebuffer at the output size that every frame is drawn
// into; windows show it scaled, files read it back. GL thread only.
#pragma once

#include "capture/frame.hpp"
#include "render/gl.hpp"

namespace cubism::render {

// Where a picture of width x height goes, letterboxed, in a window:
// GL pixels from the window's bottom-left.
struct Letterbox {
  int x = 0, y = 0, width = 0, height = 0;
};
Letterbox letterbox(int window_width, int window_height, int width, int height);

class RenderTarget {
 public:
  RenderTarget(int width, int height);
  ~RenderTarget();
  RenderTarget(const RenderTarget&) = delete;
  RenderTarget& operator=(const RenderTarget&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  GLuint framebuffer() const { return framebuffer_; }
  void bind() const;
  // The depth buffer is a texture, for passes that read it (cell edges):
  // they draw through the colour-only framebuffer, so the depth they read
  // is not attached to what they draw into.
  GLuint depth_texture() const { return depth_; }
  GLuint colour_texture() const { return colour_; }  // RGBA8, GL rows (bottom up)
  void bind_colour_only() const;

  // Reads the current contents as RGB8, row 0 at the top, into `out`
  // (resized once; no allocation after the first frame). Cached until
  // invalidate(), so several outputs share one read-back per frame.
  const capture::PixelBuffer& read_back();
  void invalidate() { read_back_valid_ = false; }

  // Fills the picture with opaque black.
  void clear();
  // Copies the picture into `into`, scaled to its size (linear filtering).
  void copy_to(RenderTarget& into) const;

  // Draws the contents into the window's framebuffer (0), letterboxed to keep the aspect ratio.
  void blit_to_window(int window_width, int window_height) const;

 private:
  int width_, height_;
  GLuint framebuffer_ = 0, colour_only_framebuffer_ = 0, colour_ = 0, depth_ = 0;
  capture::PixelBuffer pixels_;
  std::vector<std::uint8_t> row_;
  bool read_back_valid_ = false;
};

}  // namespace cubism::render
