// NetworkSource: video from the network, `srt://`, `rtp://`, `udp://` and
// `rtsp://` URIs (what `--stream-out` sends, OBS, a camera's RTSP), demuxed
// and decoded by FFmpeg set up for low latency: no parser before MPEG-TS's
// whole frames (fflags noparse), the decoder's low_delay, a short probe
// (probesize 256 KiB, analyzeduration 0.5 s) whose packets are kept and
// decoded first (a caller there from the start sees the sender's first
// frames), and every blocking read bounded by an interrupt
// callback, so no call waits longer than the camera's stall time.
//
// Outages are handled as cameras' are (v4l2_source.hpp): a stream that
// ends, errs, or gives no picture for CameraRequest::stall_ms is lost;
// next() then says `timeout` (the show holds its last picture, or fades
// to --outage-still) while the source reopens it with back-off
// (first_retry_ms doubling to max_retry_ms); outages() counts them.
// open() waits up to kFirstPictureMs for the first picture (a sender that
// starts a moment later, a keyframe a second away), more with --wait-camera.
// Frames are numbered 0, 1, ... as they arrive (across outages) and stamped
// with this run's clock on arrival; pts_ns is the arrival time from the first.
// open/next/close on one thread (the capture thread); outages() any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "capture/frame_source.hpp"
#include "capture/reconnect_backoff.hpp"

namespace cubism::capture {

// True for the URIs NetworkSource reads (srt://, rtp://, udp://, rtsp://).
bool is_network_uri(const std::string& uri);

class NetworkSource final : public FrameSource {
 public:
  static constexpr int kFirstPictureMs = 10'000;

  NetworkSource(std::string uri, SourceOptions options);
  ~NetworkSource() override;

  // One line naming the URI when no picture came within the first wait.
  std::string open() override;
  NextResult next(std::chrono::milliseconds timeout) override;
  void close() override;
  SourceInfo describe() const override { return info_; }
  std::int64_t outages() const override { return outages_.load(std::memory_order_relaxed); }

 private:
  struct Decoder;  // FFmpeg state, kept out of this header

  // Opens the stream and decodes its first picture into pending_, giving up
  // after `limit_ms`. "" or why not.
  std::string connect(int limit_ms);
  void lose();

  std::string uri_;
  SourceOptions options_;
  std::unique_ptr<Decoder> decoder_;
  FramePool pool_{6};
  SourceInfo info_;
  std::shared_ptr<PixelBuffer> pending_;  // the first picture of a connection, not yet handed over
  bool reconnecting_ = false;
  ReconnectBackoff backoff_;
  std::atomic<std::int64_t> outages_{0};
  std::int64_t next_index_ = 0;
  std::int64_t first_arrival_ns_ = -1;
};

}  // namespace cubism::capture
