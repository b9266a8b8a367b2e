// InputRecorder: a bounded queue of frame references, drained by an encoder thread that
// converts RGB24 to BGR0 (swscale's unscaled copy: exact), encodes FFV1 (libavcodec)
// and muxes Matroska (libavformat), each packet flushed to the file as it is made so that
// a write error (a full disk) is seen at the frame it hits, and a crash leaves a file
// that plays up to the last frame encoded.
#include "capture/input_recorder.hpp"

#include <cerrno>
#include <climits>
#include <cstring>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <unistd.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/dict.h>
#include <libavutil/error.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include "capture/recording_target.hpp"

namespace cubism::capture {

namespace {

std::string describe(int error) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(error, text, sizeof text);
  return text;
}

// The FFV1 layout: every frame a keyframe (each decodes alone: a file cut short plays up
// to its last whole frame), BGR0 (the RGB FFV1 takes at 8 bits; its reversible colour
// transform keeps it lossless), and from kSlicedSide on, version 3 in 4 slices with a CRC
// each (a damaged frame is known as such on replay, not shown; slices encode in
// parallel). Smaller pictures are version 1: FFmpeg's version 3 loses the pixels of a
// frame whose slices come out 0 or 1 pixel wide (1x1, 2x2, 33x1).
constexpr AVPixelFormat kStored = AV_PIX_FMT_0RGB32;  // bgr0 on little-endian machines
constexpr int kSlicedSide = 32;

}  // namespace

// libavcodec's FFV1 encoder and libavformat's Matroska muxer, for one recording.
// Made by open() on the frame loop's thread, then used only by the encoder thread.
struct InputRecorder::Encoder {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  AVFrame* picture = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* convert = nullptr;
  AVRational rate{0, 1};
  std::string file;  // the partial's name, for messages
  bool header_written = false;
  bool closed = false;  // the trailer was tried and the file closed

  ~Encoder() {
    sws_freeContext(convert);
    av_packet_free(&packet);
    av_frame_free(&picture);
    avcodec_free_context(&codec);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }

  // Sets up the encoder and opens the (already created) partial file. "" or why not.
  std::string open(const std::filesystem::path& partial, int width, int height, double fps) {
    file = partial.string();
    int result = avformat_alloc_output_context2(&format, nullptr, "matroska", file.c_str());
    if (result < 0 || !format) return "FFmpeg cannot make a Matroska file: " + describe(result);
    format->flush_packets = 1;  // each packet reaches the file as it is written

    const AVCodec* ffv1 = avcodec_find_encoder(AV_CODEC_ID_FFV1);
    if (!ffv1) return "this FFmpeg has no FFV1 encoder";
    codec = avcodec_alloc_context3(ffv1);
    if (!codec) return "out of memory for the FFV1 encoder";
    rate = av_d2q(fps, 1'000'000);
    if (!(rate.num > 0 && rate.den > 0)) return "a frame rate of " + std::to_string(fps) + " cannot be stored";
    codec->width = width;
    codec->height = height;
    codec->pix_fmt = kStored;
    codec->framerate = rate;
    codec->time_base = av_inv_q(rate);
    codec->gop_size = 1;
    if (width >= kSlicedSide && height >= kSlicedSide) {
      codec->level = 3;
      codec->slices = 4;
      codec->thread_count = 0;  // FFmpeg's choice of slice threads
      av_opt_set_int(codec->priv_data, "slicecrc", 1, 0);
    } else {
      codec->level = 1;
      codec->thread_count = 1;
    }
    if (format->oformat->flags & AVFMT_GLOBALHEADER) codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    result = avcodec_open2(codec, ffv1, nullptr);
    if (result < 0) return "FFmpeg cannot open an FFV1 encoder for it: " + describe(result);

    stream = avformat_new_stream(format, nullptr);
    if (!stream) return "FFmpeg cannot add a video stream to it";
    stream->time_base = codec->time_base;
    stream->avg_frame_rate = rate;
    result = avcodec_parameters_from_context(stream->codecpar, codec);
    if (result < 0) return "FFmpeg cannot describe its stream: " + describe(result);

    picture = av_frame_alloc();
    packet = av_packet_alloc();
    if (!picture || !packet) return "out of memory for FFmpeg's frames";
    picture->format = kStored;
    picture->width = width;
    picture->height = height;
    result = av_frame_get_buffer(picture, 0);
    if (result < 0) return "out of memory for a frame: " + describe(result);
    convert = sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, kStored, SWS_POINT, nullptr, nullptr,
                             nullptr);
    if (!convert) return "swscale cannot convert RGB to planar GBR at this size";

    result = avio_open(&format->pb, file.c_str(), AVIO_FLAG_WRITE);
    if (result < 0) return "cannot open " + file + " for writing: " + describe(result);
    return {};
  }

  // The header, with the tags that make it a recording; written before the first frame
  // (`first`), or at the end of a recording of no frame (nullptr: no first frame's tags).
  std::string write_header(const Frame* first) {
    const std::string fps = std::to_string(rate.num) + "/" + std::to_string(rate.den);
    av_dict_set(&format->metadata, kRecordingTag, "1", 0);
    av_dict_set(&format->metadata, kFpsTag, fps.c_str(), 0);
    if (first) {
      av_dict_set(&format->metadata, kFirstIndexTag, std::to_string(first->index).c_str(), 0);
      av_dict_set(&format->metadata, kFirstCaptureTag, std::to_string(first->capture_time_ns).c_str(), 0);
    }
    const int result = avformat_write_header(format, nullptr);
    if (result < 0) return "cannot write " + file + ": " + describe(result);
    header_written = true;
    return {};
  }

  // Moves every packet the encoder has ready into the file, each flushed to it.
  std::string drain() {
    for (;;) {
      const int got = avcodec_receive_packet(codec, packet);
      if (got == AVERROR(EAGAIN) || got == AVERROR_EOF) return {};
      if (got < 0) return "the FFV1 encoder failed: " + describe(got);
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      int wrote = av_write_frame(format, packet);  // takes the packet's data
      av_packet_unref(packet);
      // Ends the cluster: the frame is in the file now, not in the muxer's buffer.
      if (wrote >= 0) wrote = av_write_frame(format, nullptr);
      if (wrote < 0) return "cannot write " + file + ": " + describe(wrote);
    }
  }

  // Encodes one frame at pts `pts` (ticks of 1/fps from the first frame).
  std::string encode(const Frame& frame, std::int64_t pts) {
    int result = av_frame_make_writable(picture);
    if (result < 0) return "out of memory for a frame: " + describe(result);
    const std::uint8_t* source[1] = {frame.pixels->rgb.data()};
    const int stride[1] = {frame.width * 3};
    if (sws_scale(convert, source, stride, 0, frame.height, picture->data, picture->linesize) != frame.height)
      return "swscale could not convert frame " + std::to_string(frame.index);
    picture->pts = pts;
    result = avcodec_send_frame(codec, picture);
    if (result < 0) return "the FFV1 encoder refused frame " + std::to_string(frame.index) + ": " + describe(result);
    return drain();
  }

  // Flushes the encoder, writes the trailer (the index) and closes the file. "" or why not.
  std::string finish() {
    closed = true;
    if (!header_written) {  // no frame came: a recording of none, still a file that says what it is
      if (std::string error = write_header(nullptr); !error.empty()) return error;
    }
    int result = avcodec_send_frame(codec, nullptr);
    if (result < 0 && result != AVERROR_EOF) return "the FFV1 encoder cannot flush: " + describe(result);
    if (std::string error = drain(); !error.empty()) return error;
    result = av_write_trailer(format);
    if (result < 0) return "cannot finish " + file + ": " + describe(result);
    result = avio_closep(&format->pb);
    if (result < 0) return "cannot close " + file + ": " + describe(result);
    return {};
  }

  // After a failure: the trailer if it can still be written (the file then has its index
  // and duration), then the file closed. What was written plays either way.
  void close_as_is() {
    if (closed) return;
    closed = true;
    if (header_written) av_write_trailer(format);  // its error is the one already said, or another
    if (format->pb) avio_closep(&format->pb);
  }
};

InputRecorder::InputRecorder(std::size_t queue_capacity) : ring_(queue_capacity > 0 ? queue_capacity : 1) {}

InputRecorder::~InputRecorder() {
  if (open_) abort();
}

std::string InputRecorder::open(const std::filesystem::path& path, int width, int height, double fps) {
  if (open_) abort();
  const std::string name = "input recording " + path.string();
  if (path.extension() != ".mkv") return name + ": expected a file name ending in .mkv (FFV1 in Matroska)";
  if (!(width > 0 && width <= 16384 && height > 0 && height <= 16384))
    return name + ": frames of " + std::to_string(width) + "x" + std::to_string(height) +
           " cannot be recorded (each side 1..16384)";
  // Up to 1000 fps the indices survive Matroska's milliseconds; from 1/1000 the rate is
  // stored as a rational close to it (av_d2q, denominators up to a million).
  if (!(fps >= 0.001 && fps <= 1000.0))
    return name + ": frame rate " + std::to_string(fps) + " must be 0.001..1000 frames a second";

  std::filesystem::path final_path;
  if (std::string why = recording_target(path, final_path); !why.empty()) return why;
  std::error_code ec;
  if (final_path.has_parent_path()) std::filesystem::create_directories(final_path.parent_path(), ec);

  std::filesystem::path partial = final_path;
  partial += ".partial.mkv";
  // Created here, exclusively: a partial already there is not ours to replace.
  const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == EEXIST)
      return name + ": " + partial.string() +
             " is in the way (a recording in progress, or what an interrupted one left: it plays; move it away)";
    return name + ": cannot create " + partial.string() + ": " + std::strerror(errno);
  }
  ::close(fd);

  auto encoder = std::make_unique<Encoder>();
  if (std::string error = encoder->open(partial, width, height, fps); !error.empty()) {
    encoder.reset();
    std::filesystem::remove(partial, ec);
    return name + ": " + error;
  }

  path_ = path;
  final_ = final_path;
  partial_ = partial;
  partial_ours_ = true;
  width_ = width;
  height_ = height;
  encoder_ = std::move(encoder);
  {
    std::lock_guard lock(mutex_);
    for (Frame& slot : ring_) slot = Frame{};
    head_ = count_ = 0;
    stopping_ = aborting_ = failed_ = false;
    failure_.clear();
  }
  queued_ = written_ = dropped_ = 0;
  warning_.clear();
  warned_ = false;
  failure_said_ = false;
  first_ = false;
  last_index_ = 0;
  open_ = true;
  thread_ = std::thread([this] { run_encoder(); });
  return {};
}

std::string InputRecorder::write(const Frame& frame) {
  if (!open_) return "input recording: not open";
  if (!frame.valid() || frame.width != width_ || frame.height != height_ || frame.pixels->width != width_ ||
      frame.pixels->height != height_ ||
      frame.pixels->rgb.size() != static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3)
    return "input recording " + path_.string() + ": frame " + std::to_string(frame.index) + " is " +
           std::to_string(frame.width) + "x" + std::to_string(frame.height) + ", the recording is " +
           std::to_string(width_) + "x" + std::to_string(height_);
  // The pts is the index less the first's: the indices must increase, and their span fit.
  std::int64_t span = 0;
  if (first_ && (frame.index <= last_index_ || __builtin_sub_overflow(frame.index, first_index_, &span)))
    return "input recording " + path_.string() + ": frame index " + std::to_string(frame.index) +
           " does not follow " + std::to_string(last_index_) + " (the indices recorded must increase)";
  bool dropped = false;
  {
    std::lock_guard lock(mutex_);
    if (failed_) {
      failure_said_ = true;
      return failure_line();
    }
    if (count_ == ring_.size()) {
      dropped = true;
    } else {
      ring_[(head_ + count_) % ring_.size()] = frame;  // a reference: no pixel copy, no allocation
      ++count_;
    }
  }
  if (dropped) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    if (!warned_) {
      warned_ = true;
      warning_ = "input recording " + path_.string() + ": the encoder fell behind; frame " +
                 std::to_string(frame.index) + " is missing from the recording (later drops are only counted)";
    }
    return {};
  }
  if (!first_) first_index_ = frame.index;
  first_ = true;
  last_index_ = frame.index;
  queued_.fetch_add(1, std::memory_order_relaxed);
  wake_.notify_one();
  return {};
}

std::string InputRecorder::failure_line() const {
  return "input recording " + path_.string() + " " + failure_ + "; what was written is left in " + partial_.string();
}

std::string InputRecorder::finish() {
  if (!open_) return "input recording: not open";
  stop_thread(true);
  open_ = false;
  if (failed_) return failure_said_ ? std::string() : failure_line();
  std::error_code ec;
  std::filesystem::rename(partial_, final_, ec);
  if (ec)
    return "input recording " + path_.string() + ": cannot move " + partial_.string() + " into place: " + ec.message();
  partial_ours_ = false;
  return {};
}

void InputRecorder::abort() {
  if (!open_) return;
  stop_thread(false);
  open_ = false;
  std::error_code ec;
  if (partial_ours_) std::filesystem::remove(partial_, ec);
  partial_ours_ = false;
}

bool InputRecorder::failed() const {
  std::lock_guard lock(mutex_);
  return failed_;
}

RecorderStats InputRecorder::stats() const {
  RecorderStats s;
  s.queued = queued_.load(std::memory_order_relaxed);
  s.written = written_.load(std::memory_order_relaxed);
  s.dropped = dropped_.load(std::memory_order_relaxed);
  return s;
}

std::string InputRecorder::take_warning() { return std::exchange(warning_, {}); }

void InputRecorder::stop_thread(bool drain) {
  {
    std::lock_guard lock(mutex_);
    (drain ? stopping_ : aborting_) = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  // The thread is gone: what it owned is ours again.
  encoder_.reset();
  std::lock_guard lock(mutex_);
  for (Frame& slot : ring_) slot = Frame{};  // gives the pool its buffers back
  head_ = count_ = 0;
}

void InputRecorder::run_encoder() {
  Encoder& e = *encoder_;
  std::int64_t first_index = 0;
  for (;;) {
    Frame frame;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return count_ > 0 || stopping_ || aborting_; });
      if (aborting_ || (count_ == 0 && stopping_)) break;
      frame = std::move(ring_[head_]);
      ring_[head_] = Frame{};
      head_ = (head_ + 1) % ring_.size();
      --count_;
    }
    std::string error;
    if (!e.header_written) {
      first_index = frame.index;  // write() checked that every later index less it fits
      error = e.write_header(&frame);
    }
    if (error.empty()) error = e.encode(frame, frame.index - first_index);
    if (!error.empty()) {
      fail("at frame " + std::to_string(frame.index) + ": " + error);
      return;
    }
    frame = Frame{};  // the pixels go back to their pool as soon as they are encoded
    written_.fetch_add(1, std::memory_order_relaxed);
  }
  bool aborting;
  {
    std::lock_guard lock(mutex_);
    aborting = aborting_;
  }
  if (aborting) return;  // no trailer: abort() removes the file, once ~Encoder has closed it
  if (std::string error = e.finish(); !error.empty()) fail("at its end: " + error);
}

void InputRecorder::fail(std::string why) {
  encoder_->close_as_is();
  std::lock_guard lock(mutex_);
  failed_ = true;
  failure_ = std::move(why);
  for (Frame& slot : ring_) slot = Frame{};  // the frames queued will not be written: their buffers go back
  head_ = count_ = 0;
}

}  // namespace cubism::capture
