// SyntheticSource: procedural scenes for tests, benchmarks and demos (synth:ball,
// synth:pan, synth:index, synth:halves), plus the frame-index pattern and its reader.
// Every scene is a pure function of the frame index: no wall clock, no randomness.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "capture/frame_source.hpp"
#include "capture/pacer.hpp"

namespace cubism::capture {

enum class SyntheticScene { ball, pan, index, halves };

// What a synth: URI asks for.
struct SyntheticSpec {
  std::string uri;
  SyntheticScene scene = SyntheticScene::ball;
  int width = 320;
  int height = 240;
  double fps = 25.0;
  std::int64_t frames = -1;  // -1: endless
  std::int64_t stall_after = -1;  // after this many frames, nothing more comes and nothing ends (a camera gone quiet; tests)
  double stall_seconds = 0.0;     // with stall_after: frames come again after this long (0: never; a camera back)
  std::int64_t fail_after = -1;   // after this many frames, an error (a source that breaks; tests)
  bool exclusive = false;         // busy to a second open while one is open, as a camera is (tests)
};

// Parses `synth:NAME[?size=WxH&fps=F&frames=N]`. Returns nullopt and sets `error`
// to one line when the scene is unknown or the query is malformed.
std::optional<SyntheticSpec> parse_synthetic_uri(const std::string& uri, std::string& error);

// A FrameSource that draws its scene into pooled buffers.
// Scenes:
//   ball   a red ball (radius h/8) bouncing elastically at constant speed
//          (w/80, h/80 px per frame) over a static muted texture.
//   pan    a detailed colour texture whose content moves by exactly
//          (pan_dx, pan_dy) px per frame, i.e. the optical flow is uniform.
//   index  the frame-index pattern of draw_index_pattern().
//   halves a still picture: the left half a fine busy colour texture, the
//          right half flat grey, so all its colour variance is on the left.
// With frames=N the scene shows frames 0..N-1 and then ends; with
// SourceOptions::loop it shows scene frame (index mod N) and Frame::index keeps counting.
// open/next/close run on one thread (the source's capture thread); describe()
// may be read from any thread once open() has returned.
class SyntheticSource final : public FrameSource {
 public:
  static constexpr int pan_dx = 2;  // px per frame, content moves right
  static constexpr int pan_dy = 1;  // px per frame, content moves down

  struct Ball {
    double x = 0;  // centre, pixels from the left
    double y = 0;  // centre, pixels from the top
    double radius = 0;
  };
  // Where the ball of frame `index` is in a width x height frame.
  static Ball ball_at(std::int64_t index, int width, int height);

  SyntheticSource(SyntheticSpec spec, SourceOptions options);

  std::string open() override;
  NextResult next(std::chrono::milliseconds timeout) override;
  void close() override;
  ~SyntheticSource() override { close(); }
  SourceInfo describe() const override;

  // Draws scene frame `index` into `out` (resized to the spec's size). Valid after open().
  void render(std::int64_t index, PixelBuffer& out) const;

 private:
  void build_background();

  SyntheticSpec spec_;
  SourceOptions options_;
  FramePool pool_;
  Pacer pacer_;
  bool open_ = false;
  std::int64_t next_index_ = 0;
  bool stalled_ = false;  // stall_after reached, stall_seconds not yet over
  Pacer::clock::time_point stalled_since_{};
  bool stall_over_ = false;
  // Built by open(). ball: the static background, spec size. pan: a seamless tile at least the frame size.
  PixelBuffer background_;
};

// The frame-index pattern: an 8 x 4 grid of cells over the whole frame (cell c
// counts left to right, top to bottom). Cells 0..23 hold bit c of the Gray code
// of (index mod 2^24), white 255 or black 0. Cell 24 holds the parity of the
// index (255 odd, 0 even). Cells 25..31 are markers: white, black, white,
// black, white, black, mid grey 128. All channels are equal. Fills `out` at
// its current size (at least 32 x 16); a reader ignores a margin inside each cell.
void draw_index_pattern(std::int64_t index, PixelBuffer& out);

struct IndexReading {
  std::int64_t rounded = -1;  // the index the Gray bits give: round(k + w) for a blend of k and k+1
  double time = -1.0;         // k + w: the fractional index
  bool ok = false;            // false when the image is not an index pattern
};

// Reads the pattern back from an RGB8 image with `stride_bytes` per row;
// bottom_up: row 0 of the buffer is the bottom of the image (as glReadPixels
// gives it). Survives scaling, H.264 and linear blends (1-w)*frame k + w*frame k+1.
// Each cell is judged by the mean grey of its inner 80 %; the markers calibrate black and
// white, the Gray bits thresholded half-way give `rounded`, and the parity cell's
// level p says how far `time` lies from `rounded`: w for an even k, 1-w for an odd k.
// Which neighbour it leans to comes from the two Gray bits that flip at rounded-1 -> rounded
// and rounded -> rounded+1: the one away from its nominal level is the blended one.
IndexReading read_index_pattern(const std::uint8_t* rgb, int width, int height, int stride_bytes, bool bottom_up);

}  // namespace cubism::capture
