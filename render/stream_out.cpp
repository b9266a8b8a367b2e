// StreamOutput: see stream_out.hpp.
#include "render/stream_out.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>
#include <thread>
#include <utility>

#include "live/log.hpp"

namespace cubism::render {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

constexpr std::int64_t kSendLimitNs = 1'000'000'000;    // a send the peer does not take in this long: it is gone
constexpr std::int64_t kListenSliceNs = 1'000'000'000;  // a listener reopened waits this long an attempt

bool is_srt(std::string_view url) { return url.starts_with("srt://"); }

capture::CameraRequest stream_backoff() {
  capture::CameraRequest request;
  request.first_retry_ms = 250;
  request.max_retry_ms = 2000;
  return request;
}

}  // namespace

StreamOutput::StreamOutput(std::string url, bool wait_for_peer, double wait_seconds)
    : url_(std::move(url)), wait_for_peer_(wait_for_peer), wait_seconds_(wait_seconds), backoff_(stream_backoff()) {
  options_.preset = "ultrafast";
  options_.threads = 1;  // its own thread, not the cores the show runs on
  options_.crash_safe = true;  // each packet goes out as it is made
  options_.low_latency = true;
  options_.gop_seconds = 1.0;
  const bool rtp = !is_srt(url_) && !url_.starts_with("udp://");
  options_.container = rtp ? "rtp_mpegts" : "mpegts";
  // MPEG-TS packets whole in each datagram: 7 x 188 bytes, what SRT's live
  // mode carries. RTP: one a datagram (188 bytes and its 12-byte header):
  // its muxer sends a datagram only when full, so a frame's last part
  // would wait for the next frame's.
  options_.io_options = rtp ? "pkt_size=200" : "pkt_size=1316";
  // Each frame's PES packet says its length, so a receiver's demuxer hands it
  // on when it is whole, not when the next frame begins (a frame later).
  // RTP: the option of the MPEG-TS muxer it chains.
  options_.muxer_options = rtp ? "mpegts_muxer_options=omit_video_pes_length=0" : "omit_video_pes_length=0";
  options_.interrupt = &StreamOutput::interrupted;
  options_.interrupt_opaque = this;
}

StreamOutput::~StreamOutput() { abort(); }

int StreamOutput::interrupted(void* self) {
  auto& out = *static_cast<StreamOutput*>(self);
  if (out.stopping_.load(std::memory_order_relaxed)) return 1;
  const std::int64_t deadline = out.deadline_ns_.load(std::memory_order_relaxed);
  return deadline != 0 && now_ns() > deadline ? 1 : 0;
}

std::string StreamOutput::connect(std::int64_t limit_ns) {
  deadline_ns_.store(limit_ns == 0 ? 0 : now_ns() + limit_ns, std::memory_order_relaxed);
  std::string error = writer_.open(url_, format_.width, format_.height, format_.fps, options_);
  deadline_ns_.store(0, std::memory_order_relaxed);
  return error;
}

std::string StreamOutput::wait_for_peer() {
  const bool forever = wait_seconds_ <= 0.0;
  const std::int64_t until = now_ns() + static_cast<std::int64_t>(wait_seconds_ * 1e9);
  const std::string waited = " within " + std::to_string(static_cast<long long>(std::ceil(wait_seconds_))) + " s (--stream-wait)";
  if (!is_srt(url_)) return connect(kListenSliceNs);  // UDP and RTP send whether anyone listens or not
  if (url_.find("mode=listener") != std::string::npos) {  // blocks in the open until its caller comes
    live::log_info("--stream-out " + url_ + ": waiting for a caller" +
                   (forever ? std::string() : " (at most " + std::to_string(static_cast<long long>(std::ceil(wait_seconds_))) + " s)"));
    std::string error = connect(forever ? 0 : std::max<std::int64_t>(until - now_ns(), 1));
    if (!error.empty() && !forever && now_ns() >= until) return "no caller came" + waited;
    return error;
  }
  // A caller: its listener may not be there yet; called again until it answers.
  for (;;) {
    std::string error = connect(kListenSliceNs);
    if (error.empty() || stopping_) return error;
    if (!forever && now_ns() >= until) return error + "; no listener answered" + waited;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
}

OutputStatus StreamOutput::begin(const OutputFormat& format) {
  if (std::string error = check_stream_url(url_); !error.empty()) return OutputStatus::bad_input(error);
  if (format.width % 2 || format.height % 2)
    return OutputStatus::bad_input("--stream-out: H.264 needs an even output size, got " + std::to_string(format.width) +
                                   "x" + std::to_string(format.height));
  format_ = format;
  stopping_ = false;
  lost_ = false;
  ever_open_ = false;
  if (wait_for_peer_) {
    if (std::string error = wait_for_peer(); !error.empty())
      return OutputStatus::failure("--stream-out " + url_ + ": " + error);
    ever_open_ = true;
  } else {
    lost_ = true;  // opened by the first write(), on the output's thread
    backoff_.start(true);
  }
  return {};
}

OutputStatus StreamOutput::write(const capture::PixelBuffer& pixels, std::int64_t) {
  if (stopping_) return OutputStatus::dropped_frame();
  bool back = false;
  if (lost_) {
    if (!backoff_.due()) return OutputStatus::dropped_frame();
    // A listener reopened waits for its next caller a slice at a time.
    if (std::string error = connect(kListenSliceNs); !error.empty()) {
      backoff_.failed();
      return OutputStatus::dropped_frame();
    }
    lost_ = false;
    back = ever_open_;
    if (back) reconnects_.fetch_add(1, std::memory_order_relaxed);
    ever_open_ = true;
  }
  deadline_ns_.store(now_ns() + kSendLimitNs, std::memory_order_relaxed);
  std::string error = writer_.write(pixels);
  deadline_ns_.store(0, std::memory_order_relaxed);
  if (!error.empty()) {
    writer_.close();
    lost_ = true;
    backoff_.start(is_srt(url_));  // a listener waits for its next caller at once; others after a pause
    return OutputStatus::dropped_frame("--stream-out " + url_ + ": the peer went away (" + error +
                                       "); frames are dropped until it is back");
  }
  if (back) return OutputStatus::noted("--stream-out " + url_ + ": the peer is back, streaming again");
  return {};
}

OutputStatus StreamOutput::finish() {
  if (!writer_.is_open()) return {};
  deadline_ns_.store(now_ns() + kSendLimitNs, std::memory_order_relaxed);
  std::string error = writer_.finish();
  deadline_ns_.store(0, std::memory_order_relaxed);
  // The stream's end is no failure of the show: a peer gone at the end is said, not failed.
  if (!error.empty()) return OutputStatus::noted("--stream-out " + url_ + ": " + error);
  return {};
}

void StreamOutput::abort() {
  stopping_ = true;
  writer_.close();
}

}  // namespace cubism::render
