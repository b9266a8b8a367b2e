// An offscreen framebuffer at the output size that every frame is drawn
// into; windows show it scaled, files read it back. GL thread only.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/frame.hpp"
#include "render/fit.hpp"
#include "render/gl.hpp"

namespace cubism::render {

// Alpha (--alpha). Inside GL a picture's alpha is coverage and its colour
// premultiplied by it (the renderer blends over transparent black:
// renderer.hpp, set_alpha). What leaves GL for a file is STRAIGHT alpha
// (PNG's, and what ProRes 4444 and FFV1 files are read as): the read-backs
// below divide the colour by alpha, so an opaque pixel keeps its colour
// exactly and a transparent one is (0, 0, 0, 0).
//
// RGBA8 pixels, straight alpha, row 0 at the top, packed.
struct RgbaPixels {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  // width * height * 4 bytes

  void resize(int w, int h) {
    width = w;
    height = h;
    rgba.resize(static_cast<std::size_t>(w) * h * 4);
  }
  const std::uint8_t* pixel(int x, int y) const { return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4; }
};

class RenderTarget {
 public:
  // Throws std::runtime_error (one line) when GL cannot make it: storage it
  // has no memory for, a framebuffer it cannot complete (std::bad_alloc
  // when the read-back's memory cannot be had). A throw leaves no GL names.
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
  // Synchronous: it waits for the GPU to finish the frame (a pipeline
  // stall). Tests and one-off reads; a frame loop reads through an
  // OutputSet (output_set.hpp), whose ReadBackRing does not wait.
  const capture::PixelBuffer& read_back();
  // The same as RGBA8 with straight alpha (above), into a buffer of its own
  // made at the first call. Synchronous; tests and one-off reads (a frame
  // loop's alpha outputs read through an RGBA ReadBackRing).
  const RgbaPixels& read_back_rgba();
  void invalidate() { read_back_valid_ = rgba_valid_ = false; }

  // Fills the picture with opaque black.
  void clear();
  // Copies the picture into `into`, scaled to its size (linear filtering).
  void copy_to(RenderTarget& into) const;
  // Copies the picture into the middle of `into` pixel for pixel, black
  // around it where it is smaller, cut where it is larger: a picture drawn
  // at fit_rect's size shown in the area it was fitted to (its x and y are
  // where this places it).
  void copy_centred_to(RenderTarget& into) const;

  // Draws the contents into the window's framebuffer (0), letterboxed to keep the aspect ratio.
  void blit_to_window(int window_width, int window_height) const;

 private:
  // The constructor's work; throws as it says. The constructor deletes what
  // it made when anything throws, so a failed target leaves no GL names.
  void make(int width, int height);
  void delete_names();

  int width_, height_;
  GLuint framebuffer_ = 0, colour_only_framebuffer_ = 0, colour_ = 0, depth_ = 0;
  capture::PixelBuffer pixels_;
  std::vector<std::uint8_t> row_;
  bool read_back_valid_ = false;
  RgbaPixels rgba_;
  std::vector<std::uint8_t> gl_rgba_;  // GL's rows, before they are turned and straightened
  bool rgba_valid_ = false;
};

// Reads pictures back without waiting for the GPU: a ring of pixel buffer
// objects, each filled by glReadPixels and fenced, mapped only once its
// fence has signalled, a frame or two later. Never glFinish, never a map
// that waits (except wait_oldest(), for draining at the end). Read-backs
// come out in the order they were started. GL thread only; sized once by
// create(), so a steady frame allocates nothing.
// On a GPU, start() queues a copy and returns at once. Mesa's llvmpipe
// copies into the buffer on the CPU when glReadPixels is called, once the
// frame is drawn, so there start() waits for the frame to be drawn: what
// the loop's glFinish (headless) or swap waits for anyway (output_bench).
class ReadBackRing {
 public:
  ReadBackRing() = default;
  ~ReadBackRing();
  ReadBackRing(const ReadBackRing&) = delete;
  ReadBackRing& operator=(const ReadBackRing&) = delete;

  // Makes `depth` buffers of width x height RGB8 (`channels` 4: RGBA8, for
  // --alpha). "" or one line naming what GL could not make (out of memory):
  // the caller's status 1. Again: remade.
  std::string create(int width, int height, int depth = 3, int channels = 3);
  int channels() const { return channels_; }
  int width() const { return width_; }
  int height() const { return height_; }
  bool full() const { return count_ == static_cast<int>(buffers_.size()); }
  bool empty() const { return count_ == 0; }

  // Queues the read of `target` (of the ring's size) as picture `number`,
  // with a fence; returns the buffer's position (0 .. depth-1) for the
  // caller's own bookkeeping. Only when !full().
  int start(const RenderTarget& target, std::int64_t number);

  // Whether the oldest read-back has landed (its fence has signalled). Never waits.
  bool oldest_ready();
  // The same, waiting for the GPU as long as it takes (draining at the end).
  // False only if GL says the wait failed.
  bool wait_oldest();
  // The oldest read-back's number (-1: none in flight) and position.
  std::int64_t oldest_number() const;
  int oldest_position() const { return head_; }

  // Maps the oldest read-back (ready): width * channels bytes a row, packed, GL's
  // order (the bottom row first), valid until release_oldest(). Null if GL
  // could not map it (release it all the same).
  const std::uint8_t* map_oldest();
  // Unmaps it (if mapped) and frees its buffer for start().
  void release_oldest();

 private:
  struct Slot {
    GLuint buffer = 0;
    GLsync fence = nullptr;
    std::int64_t number = -1;
    bool mapped = false;
  };
  void destroy();

  int width_ = 0, height_ = 0, channels_ = 3;
  std::vector<Slot> buffers_;
  int head_ = 0, count_ = 0;
};

// GL rows (bottom up, packed) of into's size into `into`, top row first.
void copy_rows_top_down(const std::uint8_t* gl_rows, capture::PixelBuffer& into);
// GL's RGBA rows (bottom up, packed, premultiplied) of into's size into
// `into`, top row first, with straight alpha (colour * 255 / alpha, rounded).
void straighten_rows_top_down(const std::uint8_t* gl_rows, RgbaPixels& into);

}  // namespace cubism::render
