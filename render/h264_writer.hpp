// Writes RGB frames to H.264 in MP4 or MKV through FFmpeg's libraries: libx264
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

// How a file is written. Defaults: what `render` wants (a finished MP4,
// index in front). Live recording asks for crash safety: MKV as it is, or
// a fragmented MP4, flushed packet by packet, so a file cut off at any
// moment plays up to there.
struct H264Options {
  const char* preset = "veryfast";  // x264's; live recording: "ultrafast"
  int threads = 0;                  // encoder threads (0: the encoder's choice)
  bool crash_safe = false;
  // A stream (render/stream_out.hpp): the muxer by name ("mpegts"), not by
  // the file's extension, and `file` an FFmpeg URL (srt://, udp://, rtp://).
  const char* container = nullptr;
  // Low latency: x264's zerolatency tune (no frame threads, no look-ahead),
  // no B-frames, a keyframe every `gop_seconds` (a receiver that joins late
  // waits at most that long).
  bool low_latency = false;
  double gop_seconds = 2.0;
  // FFmpeg protocol options for the URL, and the muxer's, "key=value:key=value" ("" none).
  std::string io_options, muxer_options;
  // Polled while the URL opens or writes: true stops it (a listener waiting
  // for its caller, a send the peer does not take). Null: never.
  int (*interrupt)(void* opaque) = nullptr;  // non-zero: stop
  void* interrupt_opaque = nullptr;
};

class H264Writer {
 public:
  H264Writer();
  ~H264Writer();
  H264Writer(const H264Writer&) = delete;
  H264Writer& operator=(const H264Writer&) = delete;

  // Opens `file` (".mkv": Matroska, else MP4) for frames of width x height
  // (both even) at `fps`. Returns "" or one line naming what failed.
  std::string open(const std::filesystem::path& file, int width, int height, double fps, const H264Options& options = {});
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

// Render's intermediate files, for compositing and editing later: ProRes
// 4444 in QuickTime (".mov": prores_ks, profile 4444, 10-bit 4:4:4, with
// alpha yuva444p10le and a 16-bit alpha plane) or FFV1 in Matroska
// (".mkv": lossless, bgra with alpha, bgr0 without). Alpha is straight (not
// premultiplied), as both formats are read. The H.264 path above is not
// touched by it.
class IntermediateWriter {
 public:
  IntermediateWriter();
  ~IntermediateWriter();
  IntermediateWriter(const IntermediateWriter&) = delete;
  IntermediateWriter& operator=(const IntermediateWriter&) = delete;

  // Opens `file` (its codec by `extension`, ".mov" or ".mkv": `file` may be
  // a partial name) for frames of width x height at `fps`; `alpha`: with an
  // alpha channel (frames given to write_rgba), else without (write_rgb).
  // "" or one line naming what failed.
  std::string open(const std::filesystem::path& file, const std::string& extension, int width, int height, double fps,
                   bool alpha);
  // One frame of open()'s size: RGB8 or RGBA8 (straight alpha), packed, row 0 at the top.
  std::string write_rgb(const std::uint8_t* rgb);
  std::string write_rgba(const std::uint8_t* rgba);
  // Flushes the encoder and writes the index; closed after.
  std::string finish();
  void close();
  bool is_open() const;

 private:
  std::string write(const std::uint8_t* pixels, int bytes_per_pixel);
  struct Codec;
  std::unique_ptr<Codec> codec_;
};

}  // namespace cubism::render
