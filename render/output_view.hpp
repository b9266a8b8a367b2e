// Several outputs (`--output SPEC`, repeatable): what one output shows (its
// view: the full picture, layer a or b alone, or a region of the picture,
// such as one projector's half of a pair) and where it goes (a window on a
// monitor, a recording, a v4l2loopback node, render's file), each through a
// mapping of its own. The grammar is docs/formats.md's "Output specs".
// parse_output_spec is pure; RegionCopy is GL thread only.
#pragma once

#include <memory>
#include <string>

#include "render/render_target.hpp"

namespace cubism::render {

struct OutputView {
  enum class Kind { full, a, b, region };
  Kind kind = Kind::full;
  // Kind::region: the part of the picture shown, in 0..1 of it, y down.
  double x = 0.0, y = 0.0, width = 1.0, height = 1.0;
};

struct OutputSpec {
  std::string text;      // as given (messages name it)
  OutputView view;
  bool window = false;   // a window of its own (windowed unless `monitor`)
  std::string monitor;   // fullscreen on this monitor (an index or part of a name, as --monitor)
  std::string mapping;   // a mapping TOML of this output's own ("": none)
  std::string v4l2;      // live: a v4l2loopback node
  std::string record;    // live: a recording (H.264, as --record-output)
  std::string out;       // render: "*.mp4" or "folder/" (as --out)
  bool has_sink() const { return !v4l2.empty() || !record.empty() || !out.empty(); }
};

// "key=value,key=value" into `spec`: "" or one line saying what is wrong.
// view=full|a|b|left|right|region:X:Y:W:H (0..1, y down), overlap=F (left
// and right share F of the picture's width, 0..0.5), window, monitor=M,
// mapping=FILE, record=FILE, v4l2=DEVICE, out=FILE|FOLDER/. No sink named:
// a window.
std::string parse_output_spec(const std::string& text, OutputSpec& spec);

// The pixels of a region in a picture of width x height, y down; at least one pixel each way.
struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;
};
PixelRect region_pixels(const OutputView& view, int width, int height);

// A region of a picture copied pixel for pixel into a picture of its own
// size (the region's: a projector's half keeps the picture's pixels). GL
// thread only; made once, a steady frame allocates nothing.
class RegionCopy {
 public:
  // Throws as RenderTarget does.
  RegionCopy(const OutputView& view, int picture_width, int picture_height);
  RenderTarget& copy(const RenderTarget& picture);
  RenderTarget& target() { return target_; }

 private:
  PixelRect rect_;
  RenderTarget target_;
};

}  // namespace cubism::render
