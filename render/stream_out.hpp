// Sending what is shown over the network (`--stream-out URL`): low-latency
// H.264 (x264 ultrafast, tune zerolatency, no B-frames, a keyframe a second)
// in MPEG-TS, through FFmpeg's protocols:
//   srt://HOST:PORT?mode=listener   waits for a caller (another cubism, ffplay, OBS)
//   srt://HOST:PORT?mode=caller     calls a listener
//   udp://HOST:PORT                 sends datagrams (unicast or multicast)
//   rtp://HOST:PORT                 MPEG-TS in RTP (payload type 33): no SDP file needed
// One encoder: H264Writer (h264_writer.hpp), as --record-output records.
//
// StreamOutput is a pixel Output: an OutputSet gives it frames on a thread
// of its own through a short queue, so the frame loop never waits for the
// network (live: a full queue drops and counts). When the peer goes away (a
// send that fails, or that the peer does not take within a second) the
// stream is closed and reopened with back-off (a listener: waits again for a
// caller, a second at a time); the frames meanwhile are dropped and counted,
// the outage said once, and the show goes on. A reopened stream starts with
// a keyframe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

#include "capture/frame.hpp"
#include "capture/reconnect_backoff.hpp"
#include "render/h264_writer.hpp"
#include "render/output.hpp"
#include "render/stream_url.hpp"

namespace cubism::render {

class StreamOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  // wait_for_peer (render): begin() opens the stream, so an SRT listener
  // waits there for its first caller before the first frame (an SRT caller
  // calls again until its listener answers), up to wait_seconds (0: without
  // end; then begin() fails, naming the URL). Else (live) the output's
  // thread opens it, and the show starts at once.
  StreamOutput(std::string url, bool wait_for_peer, double wait_seconds = 0.0);
  ~StreamOutput() override;
  Needs needs() const override { return Needs::pixels; }
  int frames_queued() const override { return 3; }  // 100 ms at 30 fps; more would only add latency
  // bad_input: a URL that is not a stream's, an odd size; failure: the first open failed or no peer came (wait_for_peer).
  OutputStatus begin(const OutputFormat& format) override;
  // The output's thread: encodes and sends; dropped while the peer is away.
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  OutputStatus finish() override;
  void abort() override;

  // Times the stream was reopened after it was lost (any thread).
  std::int64_t reconnects() const { return reconnects_.load(std::memory_order_relaxed); }
  const std::string& url() const { return url_; }

 private:
  // Opens the writer, giving up after `limit_ns` (0: an SRT listener waits
  // for its caller without a time limit). "" or what failed.
  std::string connect(std::int64_t limit_ns);
  // begin()'s first open (wait_for_peer): within wait_seconds_. "" or what failed.
  std::string wait_for_peer();
  static int interrupted(void* self);  // FFmpeg's interrupt callback

  std::string url_;
  bool wait_for_peer_;
  double wait_seconds_;
  OutputFormat format_;
  H264Writer writer_;
  H264Options options_;
  capture::ReconnectBackoff backoff_;
  bool lost_ = false;      // the output's thread: reopening
  bool ever_open_ = false;  // the output's thread: a reopen is a reconnect
  std::atomic<bool> stopping_{false};
  // Steady-clock nanoseconds after which a blocking open or send gives up; 0: none.
  std::atomic<std::int64_t> deadline_ns_{0};
  std::atomic<std::int64_t> reconnects_{0};
};

}  // namespace cubism::render
