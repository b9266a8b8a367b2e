// NetworkSource: FFmpeg demuxing and decoding set up for low latency; see network_source.hpp.
#include "capture/network_source.hpp"

#include <algorithm>
#include <string_view>
#include <thread>
#include <utility>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libswscale/swscale.h>
}

namespace cubism::capture {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

}  // namespace

bool is_network_uri(const std::string& uri) {
  const std::string_view text(uri);
  return text.starts_with("srt://") || text.starts_with("rtp://") || text.starts_with("udp://") ||
         text.starts_with("rtsp://");
}

struct NetworkSource::Decoder {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* picture = nullptr;
  SwsContext* convert = nullptr;
  int video = -1;
  std::atomic<std::int64_t> deadline_ns{0};  // a blocking call past this gives up (0: none)

  ~Decoder() { close(); }

  static int interrupted(void* self) {
    const std::int64_t deadline = static_cast<Decoder*>(self)->deadline_ns.load(std::memory_order_relaxed);
    return deadline != 0 && now_ns() > deadline ? 1 : 0;
  }
  void limit(int ms) { deadline_ns.store(now_ns() + std::int64_t{ms} * 1'000'000, std::memory_order_relaxed); }

  void close() {
    sws_freeContext(convert);
    convert = nullptr;
    av_frame_free(&picture);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
    video = -1;
  }

  // "" or why FFmpeg cannot open the stream's video (within the deadline set).
  std::string open(const std::string& uri) {
    close();
    format = avformat_alloc_context();
    if (!format) return "out of memory";
    format->interrupt_callback = {&Decoder::interrupted, this};
    AVDictionary* options = nullptr;
    // MPEG-TS (srt, udp, rtp): one frame a PES packet, handed on whole: no
    // parser waiting for the next frame's start (a frame's latency). RTSP's
    // RTP gives a frame in pieces: its parser joins them. No `nobuffer`: it
    // only makes the probe below throw away the packets it read (the
    // stream's first half second, its first keyframe with them: a second
    // more until the next); kept, they are decoded first, at once.
    const bool rtsp = std::string_view(uri).starts_with("rtsp://");
    if (!rtsp) av_dict_set(&options, "fflags", "noparse", 0);
    av_dict_set(&options, "flags", "low_delay", 0);
    av_dict_set(&options, "probesize", "262144", 0);
    av_dict_set(&options, "analyzeduration", "500000", 0);
    if (rtsp) av_dict_set(&options, "rtsp_flags", "prefer_tcp", 0);
    if (std::string_view(uri).starts_with("rtp://") || std::string_view(uri).starts_with("udp://")) {
      // A receive buffer a loaded machine does not overrun (the kernel caps it at net.core.rmem_max).
      av_dict_set(&options, "buffer_size", "4194304", 0);
      // RTP: no reordering queue, which holds every packet after a lost one
      // for 100 ms (a frame with holes is skipped to the next keyframe instead).
      av_dict_set(&options, "max_delay", "0", 0);
      if (std::string_view(uri).starts_with("udp://")) av_dict_set(&options, "overrun_nonfatal", "1", 0);
    }
    const int opened = avformat_open_input(&format, uri.c_str(), nullptr, &options);  // frees format on failure
    av_dict_free(&options);
    if (opened < 0) {
      char text[AV_ERROR_MAX_STRING_SIZE] = {};
      av_strerror(opened, text, sizeof text);
      return std::string("FFmpeg cannot open it (") + text + ")";
    }
    if (avformat_find_stream_info(format, nullptr) < 0) return "FFmpeg cannot read its streams";
    const AVCodec* decoder = nullptr;
    video = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
    if (video < 0 || !decoder) return "FFmpeg finds no video stream it can decode in it";
    codec = avcodec_alloc_context3(decoder);
    if (!codec || avcodec_parameters_to_context(codec, format->streams[video]->codecpar) < 0)
      return "FFmpeg cannot set up its decoder";
    codec->flags |= AV_CODEC_FLAG_LOW_DELAY;
    codec->thread_count = 1;  // frame threads would hold pictures back
    if (avcodec_open2(codec, decoder, nullptr) < 0) return "FFmpeg cannot open its decoder";
    packet = av_packet_alloc();
    picture = av_frame_alloc();
    if (!packet || !picture) return "out of memory";
    for (unsigned i = 0; i < format->nb_streams; ++i)
      if (static_cast<int>(i) != video) format->streams[i]->discard = AVDISCARD_ALL;
    return {};
  }

  // The next whole picture into `picture`; false when the stream ended,
  // failed or timed out (the deadline).
  bool decode() {
    for (;;) {
      const int got = avcodec_receive_frame(codec, picture);
      if (got == 0) {
        if (picture->decode_error_flags != 0 || (picture->flags & AV_FRAME_FLAG_CORRUPT)) {
          av_frame_unref(picture);  // a picture with holes (packets lost): the next keyframe mends it
          continue;
        }
        return true;
      }
      if (got != AVERROR(EAGAIN)) return false;
      const int read = av_read_frame(format, packet);
      if (read < 0) return false;
      if (packet->stream_index == video) avcodec_send_packet(codec, packet);  // a refused packet: the next may decode
      av_packet_unref(packet);
    }
  }

  bool convert_into(PixelBuffer& out) {
    convert = sws_getCachedContext(convert, picture->width, picture->height, static_cast<AVPixelFormat>(picture->format),
                                   picture->width, picture->height, AV_PIX_FMT_RGB24, SWS_BICUBIC, nullptr, nullptr,
                                   nullptr);
    if (!convert) return false;
    std::uint8_t* planes[4] = {out.rgb.data(), nullptr, nullptr, nullptr};
    int strides[4] = {picture->width * 3, 0, 0, 0};
    return sws_scale(convert, picture->data, picture->linesize, 0, picture->height, planes, strides) == picture->height;
  }
};

NetworkSource::NetworkSource(std::string uri, SourceOptions options)
    : uri_(std::move(uri)), options_(options), decoder_(std::make_unique<Decoder>()), backoff_(options.camera) {}

NetworkSource::~NetworkSource() { close(); }

std::string NetworkSource::connect(int limit_ms) {
  Decoder& d = *decoder_;
  d.limit(limit_ms);
  std::string error = d.open(uri_);
  if (error.empty() && !d.decode()) error = "no picture came";
  d.deadline_ns.store(0, std::memory_order_relaxed);
  if (!error.empty()) {
    d.close();
    return error;
  }
  // A stream of another size after a reconnect is taken as it is: the cube scales what comes.
  std::shared_ptr<PixelBuffer> buffer = pool_.acquire(d.picture->width, d.picture->height);
  const bool converted = d.convert_into(*buffer);
  av_frame_unref(d.picture);
  if (!converted) {
    d.close();
    return "its pictures cannot be converted to RGB";
  }
  pending_ = std::move(buffer);
  return {};
}

std::string NetworkSource::open() {
  close();
  info_ = SourceInfo{};
  // The first picture is waited for: the sender may start a moment later, and a
  // receiver that joins mid-stream waits for a keyframe. Tried again while the time lasts.
  const int wait_ms = options_.camera.wait ? 24 * 3600 * 1000 : kFirstPictureMs;
  const Clock::time_point until = Clock::now() + std::chrono::milliseconds(wait_ms);
  std::string error;
  for (int attempt = 0;; ++attempt) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
    if (left <= 0) break;
    error = connect(static_cast<int>(std::min<long long>(left, std::max(options_.camera.stall_ms, 3000))));
    if (error.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(250 << std::min(attempt, 3), 2000)));
  }
  if (!pending_)
    return "input \"" + uri_ + "\": " + (error.empty() ? std::string("no picture came") : error) + " within " +
           std::to_string(wait_ms / 1000) + " s";
  const AVStream& stream = *decoder_->format->streams[decoder_->video];
  double fps = av_q2d(stream.avg_frame_rate);
  if (!(fps > 0.0 && fps <= 1000.0)) fps = av_q2d(stream.r_frame_rate);
  info_.uri = uri_;
  info_.fps = (fps > 0.0 && fps <= 1000.0) ? fps : 25.0;
  info_.width = pending_->width;
  info_.height = pending_->height;
  info_.frame_count = -1;
  info_.video_stream = decoder_->video;
  info_.video_time_base = {stream.time_base.num, stream.time_base.den};
  return {};
}

void NetworkSource::lose() {
  decoder_->close();
  reconnecting_ = true;
  outages_.fetch_add(1, std::memory_order_relaxed);
  backoff_.start(true);  // a sender restarted is usually back at once
}

NextResult NetworkSource::next(std::chrono::milliseconds timeout) {
  NextResult result;
  Decoder& d = *decoder_;
  if (reconnecting_) {
    if (!backoff_.due()) {
      std::this_thread::sleep_until(backoff_.sleep_until(timeout));
      result.status = NextStatus::timeout;
      return result;
    }
    if (!connect(std::max(options_.camera.stall_ms, 1000)).empty()) {
      backoff_.failed();
      result.status = NextStatus::timeout;
      return result;
    }
    reconnecting_ = false;
  }
  if (!pending_) {
    if (!d.format) {
      result.message = "input \"" + uri_ + "\" is not open";
      return result;
    }
    d.limit(options_.camera.stall_ms);
    const bool got = d.decode();
    d.deadline_ns.store(0, std::memory_order_relaxed);
    if (!got) {  // ended, failed or stalled: lost, as a camera is
      lose();
      result.status = NextStatus::timeout;
      return result;
    }
    std::shared_ptr<PixelBuffer> buffer = pool_.acquire(d.picture->width, d.picture->height);
    const bool converted = d.convert_into(*buffer);
    av_frame_unref(d.picture);
    if (!converted) {
      lose();
      result.status = NextStatus::timeout;
      return result;
    }
    pending_ = std::move(buffer);
  }
  const std::int64_t arrived = now_ns();
  if (first_arrival_ns_ < 0) first_arrival_ns_ = arrived;
  result.status = NextStatus::frame;
  result.frame.index = next_index_++;
  result.frame.capture_time_ns = arrived;
  result.frame.pts_ns = arrived - first_arrival_ns_;
  result.frame.width = pending_->width;
  result.frame.height = pending_->height;
  result.frame.pixels = std::move(pending_);
  return result;
}

void NetworkSource::close() {
  decoder_->close();
  pending_.reset();
  reconnecting_ = false;
  next_index_ = 0;
  first_arrival_ns_ = -1;
}

}  // namespace cubism::capture
