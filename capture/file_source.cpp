// FileSource: FFmpeg decoding (libavformat, libavcodec) and swscale to RGB24 into pooled buffers.
#include "capture/file_source.hpp"

#include <cmath>
#include <filesystem>
#include <system_error>
#include <utility>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include "capture/source_log.hpp"

namespace cubism::capture {

// libavformat demuxing, libavcodec decoding and libswscale's conversion to
// RGB24 straight into a pooled buffer. Held for one pass of the file.
struct FileSource::Decoder {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* picture = nullptr;
  SwsContext* convert = nullptr;
  int video = -1;
  AVRational time_base{0, 1};
  std::int64_t start_pts = AV_NOPTS_VALUE;  // the first picture's pts: pts times count from it
  bool flushing = false;                    // the demuxer ended: the decoder gives what it holds
  bool at_end = false;
  // Damage seen since the last picture delivered: the pictures the decoder
  // refused (its packets' count) and the reads the demuxer failed.
  int refused = 0;

  ~Decoder() { close(); }
  bool is_open() const { return codec != nullptr; }
  void close() {
    sws_freeContext(convert);
    convert = nullptr;
    av_frame_free(&picture);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
    video = -1;
    start_pts = AV_NOPTS_VALUE;
    flushing = at_end = false;
    refused = 0;
  }
  // "" or why FFmpeg cannot open the file's video.
  std::string open(const std::string& path) {
    close();
    if (avformat_open_input(&format, path.c_str(), nullptr, nullptr) < 0) return "FFmpeg cannot open it";
    if (avformat_find_stream_info(format, nullptr) < 0) return "FFmpeg cannot read its streams";
    const AVCodec* decoder = nullptr;
    video = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
    if (video < 0 || !decoder) return "FFmpeg finds no video stream it can decode in it";
    const AVStream* stream = format->streams[video];
    codec = avcodec_alloc_context3(decoder);
    if (!codec || avcodec_parameters_to_context(codec, stream->codecpar) < 0) return "FFmpeg cannot set up its decoder";
    codec->thread_count = 0;  // FFmpeg's choice
    if (avcodec_open2(codec, decoder, nullptr) < 0) return "FFmpeg cannot open its decoder";
    packet = av_packet_alloc();
    picture = av_frame_alloc();
    if (!packet || !picture) return "out of memory";
    time_base = stream->time_base;
    for (unsigned i = 0; i < format->nb_streams; ++i)
      if (static_cast<int>(i) != video) format->streams[i]->discard = AVDISCARD_ALL;  // read, not decoded, here
    return {};
  }
  // The next picture into `picture`: true, or false at the end (damage
  // before it counted in `refused`). Never throws.
  bool decode() {
    for (;;) {
      const int got = avcodec_receive_frame(codec, picture);
      if (got == 0) {
        if (picture->decode_error_flags != 0 || (picture->flags & AV_FRAME_FLAG_CORRUPT)) {
          ++refused;  // concealed damage: not a picture of the file
          av_frame_unref(picture);
          continue;
        }
        return true;
      }
      if (got == AVERROR_EOF) {
        at_end = true;
        return false;
      }
      if (got != AVERROR(EAGAIN)) ++refused;  // a picture the decoder gave up on: the next packets may decode
      if (flushing) {
        at_end = true;
        return false;
      }
      const int read = av_read_frame(format, packet);
      if (read < 0) {
        if (read != AVERROR_EOF && !avio_feof(format->pb) && ++refused < 1000) continue;  // a damaged read: go on
        flushing = true;
        avcodec_send_packet(codec, nullptr);
        continue;
      }
      if (packet->stream_index == video) {
        const int sent = avcodec_send_packet(codec, packet);
        if (sent < 0 && sent != AVERROR(EAGAIN) && sent != AVERROR_EOF) ++refused;
      }
      av_packet_unref(packet);
    }
  }
  // The picture's pts in nanoseconds from the first picture's, or -1 without one.
  std::int64_t pts_ns() {
    const std::int64_t pts = picture->best_effort_timestamp;
    if (pts == AV_NOPTS_VALUE || time_base.num <= 0 || time_base.den <= 0) return -1;
    if (start_pts == AV_NOPTS_VALUE) start_pts = pts;
    return av_rescale_q(pts - start_pts, time_base, AVRational{1, 1'000'000'000});
  }
  // The picture as RGB24 into `out` (already sized to it); false if swscale cannot.
  bool convert_into(PixelBuffer& out) {
    // The conversion OpenCV's FFmpeg backend made (SWS_BICUBIC, the default
    // chroma): the same pixels as before, bit for bit (the goldens; measured
    // on street-640x480.mp4). SWS_BITEXACT | SWS_ACCURATE_RND, with or
    // without full chroma, moves most values by up to 26 (38 with it).
    constexpr int kFlags = SWS_BICUBIC;
    convert = sws_getCachedContext(convert, picture->width, picture->height, static_cast<AVPixelFormat>(picture->format),
                                   picture->width, picture->height, AV_PIX_FMT_RGB24, kFlags, nullptr, nullptr, nullptr);
    if (!convert) return false;
    std::uint8_t* planes[4] = {out.rgb.data(), nullptr, nullptr, nullptr};
    int strides[4] = {picture->width * 3, 0, 0, 0};
    return sws_scale(convert, picture->data, picture->linesize, 0, picture->height, planes, strides) == picture->height;
  }
};

FileSource::FileSource(std::string path, SourceOptions options)
    : path_(std::move(path)), options_(options), decoder_(std::make_unique<Decoder>()) {}

FileSource::~FileSource() = default;

std::string FileSource::open() {
  close();
  info_ = SourceInfo{};
  const std::string name = "input \"" + path_ + "\"";
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path_, ec);
  if (ec || !std::filesystem::exists(status)) return name + " does not exist";
  if (!std::filesystem::is_regular_file(status)) return name + " is not a regular file";

  if (std::string error = decoder_->open(path_); !error.empty()) {
    close();
    return name + " cannot be decoded: " + error;
  }
  const AVFormatContext& format = *decoder_->format;
  const AVStream& stream = *format.streams[decoder_->video];
  double fps = av_q2d(stream.avg_frame_rate);
  if (!(fps > 0.0 && fps <= 1000.0)) fps = av_q2d(stream.r_frame_rate);
  info_.fps = (std::isfinite(fps) && fps > 0.0 && fps <= 1000.0) ? fps : 25.0;
  info_.video_stream = decoder_->video;
  info_.video_time_base = {stream.time_base.num, stream.time_base.den};
  const int audio = av_find_best_stream(decoder_->format, AVMEDIA_TYPE_AUDIO, -1, decoder_->video, nullptr, 0);
  if (audio >= 0) {
    const AVStream& sound = *format.streams[audio];
    info_.audio.index = audio;
    info_.audio.time_base = {sound.time_base.num, sound.time_base.den};
    info_.audio.sample_rate = sound.codecpar->sample_rate;
    info_.audio.channels = sound.codecpar->ch_layout.nb_channels;
    info_.audio.codec = avcodec_get_name(sound.codecpar->codec_id);
  }
  load_frame_times(info_.fps);
  std::string message;
  if (decode_next(message) != NextStatus::frame) {
    close();
    return name + " cannot be decoded: no video frame could be read";
  }

  info_.uri = path_;
  info_.width = pending_->width;
  info_.height = pending_->height;
  // The container's count, else its duration at the frame rate (as OpenCV counted).
  double count = static_cast<double>(stream.nb_frames);
  if (!(count > 0.0) && format.duration > 0) count = static_cast<double>(format.duration) / AV_TIME_BASE * info_.fps;
  info_.frame_count = (std::isfinite(count) && count > 0.0 && count < 1e12) ? static_cast<std::int64_t>(std::llround(count)) : -1;
  if (!recorded_.empty() && info_.frame_count > 0 && info_.frame_count != static_cast<std::int64_t>(recorded_.size()))
    info_.warning = info_.times_file + " lists " + std::to_string(recorded_.size()) + " frames, the video has " +
                    std::to_string(info_.frame_count) +
                    (info_.frame_count > static_cast<std::int64_t>(recorded_.size())
                         ? ": frames past the list continue its last line at the video's rate"
                         : ": the lines past the video's end are not used");
  pacer_.reset(info_.fps);
  return {};
}

void FileSource::load_frame_times(double fps) {
  frame_ns_ = std::llround(1e9 / fps);
  const std::filesystem::path sidecar = frame_times_path(path_);
  std::error_code ec;
  if (!std::filesystem::exists(sidecar, ec)) return;
  FrameTimesReading reading = read_frame_times(sidecar);
  const char* fallback = "; frames are numbered from 0 and stamped with this run's clock instead";
  if (!reading.error.empty()) {
    info_.warning = reading.error + fallback;
    return;
  }
  if (reading.frames.empty()) {
    info_.warning = sidecar.string() + " lists no frames" + fallback;
    return;
  }
  recorded_ = std::move(reading.frames);
  info_.times = FrameTimes::recorded;
  info_.times_file = sidecar.string();
}

FrameTime FileSource::recorded_time(std::int64_t position) const {
  const auto listed = static_cast<std::int64_t>(recorded_.size());
  if (position < listed) return recorded_[static_cast<std::size_t>(position)];
  const std::int64_t past = position - (listed - 1);
  return {recorded_.back().index + past, recorded_.back().time_ns + past * frame_ns_};
}

void FileSource::close() {
  decoder_->close();
  pending_.reset();
  recorded_.clear();
  pass_offset_ = {};
  next_index_ = 0;
  decoded_this_pass_ = 0;
  warned_this_pass_ = false;
  pending_pts_ns_ = last_pts_ns_ = pass_pts_ns_ = 0;
  ended_ = false;
}

SourceInfo FileSource::describe() const { return info_; }

NextStatus FileSource::decode_next(std::string& message) {
  Decoder& d = *decoder_;
  if (ended_) return NextStatus::end;
  if (!d.is_open()) {
    message = "input \"" + path_ + "\" is not open";
    return NextStatus::error;
  }
  bool got = d.decode();
  // Damage in the middle or at the end of the file: one warning a pass,
  // naming the frame after the last one that decoded (later damage in the
  // pass: at -v); the frames after it go on.
  auto warn_of_damage = [&](bool at_end) {
    if (d.refused == 0) return;
    source_log(warned_this_pass_ ? SourceLogLevel::info : SourceLogLevel::warning,
               "input \"" + path_ + "\": damaged at frame " + std::to_string(decoded_this_pass_) + ", " +
                   std::to_string(d.refused) + (d.refused == 1 ? " packet" : " packets") + " could not be decoded" +
                   (at_end ? ": the input ends there" : ": skipped"));
    d.refused = 0;
    warned_this_pass_ = true;
  };
  warn_of_damage(!got);
  if (!got) {
    if (!options_.loop || decoded_this_pass_ == 0) {
      ended_ = true;
      return NextStatus::end;
    }
    // Reopen rather than seek: it lands on frame 0 exactly, whatever the container.
    decoded_this_pass_ = 0;
    warned_this_pass_ = false;
    if (!recorded_.empty()) {
      // The new pass starts one frame after the last one delivered.
      pass_offset_.index = pending_time_.index + 1 - recorded_.front().index;
      pass_offset_.time_ns = pending_time_.time_ns + frame_ns_ - recorded_.front().time_ns;
    }
    pass_pts_ns_ = last_pts_ns_ + frame_ns_;  // the next pass's times follow this one's
    if (!d.open(path_).empty() || !d.decode()) {
      message = "input \"" + path_ + "\" gave no frame when reopened to loop";
      ended_ = true;
      return NextStatus::error;
    }
    warn_of_damage(false);
  }
  if (!recorded_.empty()) {
    const FrameTime line = recorded_time(decoded_this_pass_);
    pending_time_ = {line.index + pass_offset_.index, line.time_ns + pass_offset_.time_ns};
  }
  const std::int64_t pts = d.pts_ns();
  pending_pts_ns_ = pts < 0 ? (decoded_this_pass_ * frame_ns_) + pass_pts_ns_ : pts + pass_pts_ns_;
  last_pts_ns_ = pending_pts_ns_;
  ++decoded_this_pass_;

  std::shared_ptr<PixelBuffer> buffer = pool_.acquire(d.picture->width, d.picture->height);
  const bool converted = d.convert_into(*buffer);
  av_frame_unref(d.picture);
  if (!converted) {
    message = "input \"" + path_ + "\": frame " + std::to_string(decoded_this_pass_ - 1) +
              " cannot be converted to RGB";
    ended_ = true;
    return NextStatus::error;
  }
  pending_ = std::move(buffer);
  return NextStatus::frame;
}

NextResult FileSource::next(std::chrono::milliseconds timeout) {
  NextResult result;
  if (!pending_) {
    result.status = decode_next(result.message);
    if (result.status != NextStatus::frame) return result;
  }
  if (options_.paced && !pacer_.wait(next_index_, timeout)) {
    result.status = NextStatus::timeout;
    return result;
  }
  result.status = NextStatus::frame;
  if (recorded_.empty()) {
    result.frame.index = next_index_;
    result.frame.capture_time_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
            .count();
  } else {
    result.frame.index = pending_time_.index;
    result.frame.capture_time_ns = pending_time_.time_ns;
  }
  ++next_index_;
  result.frame.pts_ns = pending_pts_ns_;
  result.frame.width = pending_->width;
  result.frame.height = pending_->height;
  result.frame.pixels = std::move(pending_);
  return result;
}

}  // namespace cubism::capture
