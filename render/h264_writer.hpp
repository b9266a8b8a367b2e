// Writes RGB frames to an H.264 MP4 through FFmpeg's libraries: libx264
// (or the build's default H.264 encoder), converted to 4:2:0 by swscale
// straight from RGB, muxed by libavformat with the index at the front.
//
// The encoder preset is fixed at "veryfast": on a 2-core machine the
// default ("medium", what OpenCV's writer gives) took a fifth of all CPU
// time of a render (trellis quantisation alone 12%), the time the
// rasteriser and the analysis need. CRF 18 keeps it visually lossless.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "capture/frame.hpp"

namespace cubism::render {

class H264Writer {
 public:
  H264Writer();
  ~H264Writer();
  H264Writer(const H264Writer&) = delete;
  H264Writer& operator=(const H264Writer&) = delete;

  // Opens `file` for frames of width x height (both even) at `fps`.
  // Returns "" or one line naming what failed.
  std::string open(const std::filesystem::path& file, int width, int height, double fps);
  // Encodes one frame of the size given to open(); frames are timed 0, 1, 2 ...
  std::string write(const capture::PixelBuffer& rgb);
  // Flushes the encoder and writes the index. The writer is closed after.
  std::string finish();
  // Closes without finishing (the file is left incomplete).
  void close();
  bool is_open() const;

 private:
  struct Codec;
  std::unique_ptr<Codec> codec_;
};

}  // namespace cubism::render
