// FileSource: FFmpeg decoding (libavformat, libavcodec) and swscale to RGB24 into pooled buffers.
#include "capture/file_source.hpp"

#include <charconv>
#include <climits>
#include <cmath>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <utility>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include "capture/input_recorder.hpp"
#include "capture/source_log.hpp"

namespace cubism::capture {

namespace {

// A tag's value as the message quotes it: cut to a readable length.
std::string quoted(std::string_view text) {
  constexpr std::size_t kShown = 40;
  std::string shown(text.substr(0, kShown));
  if (text.size() > kShown) shown += "...";
  return "\"" + shown + "\"";
}

bool parse_integer(std::string_view text, std::int64_t& value) {
  if (text.empty() || text.front() == '+') return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size();
}

// Indices and capture times this far from zero leave room for any offset a file can add.
constexpr std::int64_t kTagLimit = std::int64_t{1} << 62;

// Reads the tags of an InputRecorder recording (input_recorder.hpp) from `metadata`.
// Returns false when the file is not one (no CUBISM_RECORDING); else true, with
// `recording` filled in, or `error` set to what is wrong with which tag.
bool read_recording_tags(const AVDictionary* metadata, RecordingTags& recording, std::string& error) {
  const AVDictionaryEntry* marked = av_dict_get(metadata, kRecordingTag, nullptr, 0);
  if (!marked) return false;
  auto tag = [&](const char* key) -> std::string_view {
    const AVDictionaryEntry* entry = av_dict_get(metadata, key, nullptr, 0);
    return entry && entry->value ? std::string_view(entry->value) : std::string_view();
  };
  auto bad = [&](const char* key, std::string_view value, const char* expected) {
    error = std::string("its ") + key + " tag is " + (value.empty() ? std::string("missing") : quoted(value)) +
            ", expected " + expected;
    return true;
  };
  if (tag(kRecordingTag) != "1") return bad(kRecordingTag, tag(kRecordingTag), "1");
  const std::string_view index = tag(kFirstIndexTag), capture = tag(kFirstCaptureTag), fps = tag(kFpsTag);
  if (!parse_integer(index, recording.first.index) ||
      !(recording.first.index >= -kTagLimit && recording.first.index <= kTagLimit))
    return bad(kFirstIndexTag, index, "an integer (a frame index)");
  if (!parse_integer(capture, recording.first.time_ns) ||
      !(recording.first.time_ns >= -kTagLimit && recording.first.time_ns <= kTagLimit))
    return bad(kFirstCaptureTag, capture, "an integer (nanoseconds)");
  const std::size_t slash = fps.find('/');
  std::int64_t num = 0, den = 0;
  if (slash == std::string_view::npos || !parse_integer(fps.substr(0, slash), num) ||
      !parse_integer(fps.substr(slash + 1), den) || !(num >= 1 && num <= INT_MAX && den >= 1 && den <= INT_MAX) ||
      !(static_cast<double>(num) / static_cast<double>(den) <= 1000.0))
    return bad(kFpsTag, fps, "NUM/DEN, a frame rate above 0 and at most 1000");
  recording.rate = {static_cast<int>(num), static_cast<int>(den)};
  error.clear();
  return true;
}

}  // namespace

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
  int indexed_frames = -1;                  // a recording: the entries in its index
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
    // A finished recording's frame count is its index's (one entry a frame: every frame
    // is a keyframe), which the Matroska demuxer reads only when first asked to seek. A
    // partial one (cut off: no duration, no index) has none.
    indexed_frames = -1;
    if (av_dict_get(format->metadata, kRecordingTag, nullptr, 0) && format->duration > 0 &&
        format->duration_estimation_method == AVFMT_DURATION_FROM_STREAM &&
        avformat_seek_file(format, video, INT64_MIN, 0, 0, AVSEEK_FLAG_BACKWARD) >= 0)
      indexed_frames = avformat_index_get_entries_count(format->streams[video]);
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
  // The picture's pts in the stream's time base, or AV_NOPTS_VALUE.
  std::int64_t raw_pts() const { return picture->best_effort_timestamp; }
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
  load_frame_times(info_.fps, format.metadata);
  std::string message;
  if (decode_next(message) != NextStatus::frame) {
    close();
    return name + " cannot be decoded: no video frame could be read";
  }

  info_.uri = path_;
  info_.width = pending_->width;
  info_.height = pending_->height;
  // The container's count, else its duration at the frame rate (as OpenCV counted). A
  // recording's duration spans its gaps: its count is its index's, one entry a frame (each
  // is a keyframe), and unknown when it has none (a partial file, cut off).
  double count = static_cast<double>(stream.nb_frames);
  if (tagged_ || decoder_->indexed_frames >= 0)  // a recording, whether its times come from its tags or a sidecar
    count = static_cast<double>(decoder_->indexed_frames);
  else if (!(count > 0.0) && format.duration > 0)
    count = static_cast<double>(format.duration) / AV_TIME_BASE * info_.fps;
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

void FileSource::load_frame_times(double fps, const AVDictionary* metadata) {
  frame_ns_ = std::llround(1e9 / fps);
  const std::filesystem::path sidecar = frame_times_path(path_);
  std::error_code ec;
  if (!std::filesystem::exists(sidecar, ec)) {
    // A recording with its times in its tags.
    std::string error;
    RecordingTags recording;
    if (!read_recording_tags(metadata, recording, error)) return;
    if (!error.empty()) {
      info_.warning = "input \"" + path_ + "\" is an input recording, but " + error +
                      "; frames are numbered from 0 and stamped with this run's clock instead";
      return;
    }
    tagged_ = recording;
    info_.fps = static_cast<double>(recording.rate.num) / recording.rate.den;
    frame_ns_ = av_rescale(1'000'000'000, recording.rate.den, recording.rate.num);
    info_.times = FrameTimes::recorded;
    info_.times_file = path_;
    return;
  }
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

bool FileSource::tagged_time(std::int64_t pts, FrameTime& time) {
  const RecordingTags& r = *tagged_;
  const AVRational frame_rate_base{r.rate.den, r.rate.num};  // one tick a frame
  // index - first = round(pts seconds * fps); a picture with no pts, or one that does not
  // come after the last (a damaged file), is the frame after the last.
  std::int64_t offset = last_offset_ + 1;
  if (pts != AV_NOPTS_VALUE && decoder_->time_base.num > 0 && decoder_->time_base.den > 0) {
    const std::int64_t from_pts = av_rescale_q_rnd(pts, decoder_->time_base, frame_rate_base,
                                                   static_cast<AVRounding>(AV_ROUND_NEAR_INF | AV_ROUND_PASS_MINMAX));
    if (from_pts > last_offset_) offset = from_pts;
  }
  // With the tags within 2^62 of zero, offsets within 2^61 cannot overflow what they are added to.
  constexpr std::int64_t kOffsetLimit = kTagLimit / 2;
  if (!(offset >= 0 && offset <= kOffsetLimit)) return false;
  const std::int64_t elapsed_ns = av_rescale(offset, std::int64_t{1'000'000'000} * r.rate.den, r.rate.num);
  if (!(elapsed_ns >= 0 && elapsed_ns <= kOffsetLimit)) return false;
  last_offset_ = offset;
  time = {r.first.index + offset, r.first.time_ns + elapsed_ns};
  return true;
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
  tagged_.reset();
  last_offset_ = -1;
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
    if (!recorded_.empty() || tagged_) {
      // The new pass starts one frame after the last one delivered.
      const FrameTime first = tagged_ ? tagged_->first : recorded_.front();
      pass_offset_.index = pending_time_.index + 1 - first.index;
      pass_offset_.time_ns = pending_time_.time_ns + frame_ns_ - first.time_ns;
      last_offset_ = -1;
    }
    pass_pts_ns_ = last_pts_ns_ + frame_ns_;  // the next pass's times follow this one's
    if (!d.open(path_).empty() || !d.decode()) {
      message = "input \"" + path_ + "\" gave no frame when reopened to loop";
      ended_ = true;
      return NextStatus::error;
    }
    warn_of_damage(false);
  }
  if (!recorded_.empty() || tagged_) {
    FrameTime line;
    if (!tagged_) {
      line = recorded_time(decoded_this_pass_);
    } else if (!tagged_time(d.raw_pts(), line)) {
      source_log(SourceLogLevel::warning, "input \"" + path_ + "\": frame " + std::to_string(decoded_this_pass_) +
                                              " has a time beyond any recording's: the input ends there");
      av_frame_unref(d.picture);
      ended_ = true;
      return NextStatus::end;
    }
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
  if (recorded_.empty() && !tagged_) {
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
