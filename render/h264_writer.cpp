// H264Writer: libavformat + libavcodec + swscale, send/receive API.
#include "render/h264_writer.hpp"

#include "live/echo.hpp"

#include <cmath>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

namespace cubism::render {

namespace {
std::string describe(int error) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(error, text, sizeof text);
  return text;
}
}  // namespace

struct H264Writer::Codec {
  AVFormatContext* format = nullptr;
  AVCodecContext* encoder = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* convert = nullptr;
  std::int64_t next_pts = 0;
  std::string file;
  std::string said;  // the file as a message names it: cut to a sane length

  ~Codec() {
    sws_freeContext(convert);
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&encoder);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }

  // Moves every packet the encoder has ready into the file.
  std::string drain() {
    for (;;) {
      const int got = avcodec_receive_packet(encoder, packet);
      if (got == AVERROR(EAGAIN) || got == AVERROR_EOF) return {};
      if (got < 0) return "H.264 encoder failed on " + said + ": " + describe(got);
      av_packet_rescale_ts(packet, encoder->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int wrote = av_interleaved_write_frame(format, packet);  // takes the packet's data
      if (wrote < 0) return "cannot write " + said + ": " + describe(wrote);
    }
  }
};

H264Writer::H264Writer() = default;
H264Writer::~H264Writer() = default;

bool H264Writer::is_open() const { return codec_ != nullptr; }
void H264Writer::close() { codec_.reset(); }

std::string H264Writer::open(const std::filesystem::path& file, int width, int height, double fps,
                             const H264Options& options) {
  close();
  if (width <= 0 || height <= 0 || width % 2 || height % 2)
    return "H.264 needs an even output size, got " + std::to_string(width) + "x" + std::to_string(height);
  if (!(fps > 0.0)) return "H.264 needs a frame rate above 0, got " + std::to_string(fps);
  auto c = std::make_unique<Codec>();
  c->file = file.string();
  c->said = live::shortened(c->file);
  const bool matroska = !options.container && file.extension() == ".mkv";
  const char* muxer_name = options.container ? options.container : matroska ? "matroska" : "mp4";
  int result = avformat_alloc_output_context2(&c->format, nullptr, muxer_name, c->file.c_str());
  if (result < 0 || !c->format) return "cannot make a video file " + c->said + ": " + describe(result);
  if (options.crash_safe) c->format->flush_packets = 1;  // each packet reaches the file as it is made

  const AVCodec* h264 = avcodec_find_encoder_by_name("libx264");
  if (!h264) h264 = avcodec_find_encoder(AV_CODEC_ID_H264);
  if (!h264) return "this FFmpeg has no H.264 encoder (for " + c->said + ")";
  c->encoder = avcodec_alloc_context3(h264);
  c->encoder->width = width;
  c->encoder->height = height;
  const AVRational rate = av_d2q(fps, 1'000'000);
  c->encoder->framerate = rate;
  c->encoder->time_base = av_inv_q(rate);
  c->encoder->pix_fmt = AV_PIX_FMT_YUV420P;
  // What swscale's default conversion is: BT.601, limited range. Tagged, so
  // players do not assume BT.709 for HD sizes and shift the colours.
  c->encoder->colorspace = AVCOL_SPC_SMPTE170M;
  c->encoder->color_primaries = AVCOL_PRI_SMPTE170M;
  c->encoder->color_trc = AVCOL_TRC_SMPTE170M;
  c->encoder->color_range = AVCOL_RANGE_MPEG;
  c->encoder->gop_size = std::max(1, static_cast<int>(std::lround(fps * (options.low_latency ? options.gop_seconds : 2.0))));
  if (options.low_latency) {
    c->encoder->max_b_frames = 0;
    av_opt_set(c->encoder->priv_data, "tune", "zerolatency", 0);
  }
  if (c->format->oformat->flags & AVFMT_GLOBALHEADER) c->encoder->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  av_opt_set(c->encoder->priv_data, "preset", options.preset, 0);  // ignored by encoders without it
  if (options.threads > 0) c->encoder->thread_count = options.threads;
  av_opt_set(c->encoder->priv_data, "crf", "18", 0);
  result = avcodec_open2(c->encoder, h264, nullptr);
  if (result < 0) return "cannot open the H.264 encoder for " + c->said + ": " + describe(result);

  c->stream = avformat_new_stream(c->format, nullptr);
  if (!c->stream) return "cannot add a video stream to " + c->said;
  c->stream->time_base = c->encoder->time_base;
  c->stream->avg_frame_rate = rate;
  avcodec_parameters_from_context(c->stream->codecpar, c->encoder);

  AVDictionary* io = nullptr;
  if (!options.io_options.empty()) av_dict_parse_string(&io, options.io_options.c_str(), "=", ":", 0);
  const AVIOInterruptCB interrupt{options.interrupt, options.interrupt_opaque};
  result = avio_open2(&c->format->pb, c->file.c_str(), AVIO_FLAG_WRITE, options.interrupt ? &interrupt : nullptr, &io);
  av_dict_free(&io);
  if (result < 0) return "cannot open " + c->said + " for writing: " + describe(result);
  if (options.interrupt) c->format->interrupt_callback = interrupt;
  AVDictionary* muxer = nullptr;
  if (!options.muxer_options.empty()) av_dict_parse_string(&muxer, options.muxer_options.c_str(), "=", ":", 0);
  // MP4: the index in front for a finished file; fragments for one a crash may cut short.
  if (!matroska && !options.container)
    av_dict_set(&muxer, "movflags", options.crash_safe ? "+frag_keyframe+empty_moov+default_base_moof" : "+faststart", 0);
  result = avformat_write_header(c->format, &muxer);
  av_dict_free(&muxer);
  if (result < 0) return "cannot start " + c->said + ": " + describe(result);

  c->frame = av_frame_alloc();
  c->packet = av_packet_alloc();
  c->frame->format = AV_PIX_FMT_YUV420P;
  c->frame->width = width;
  c->frame->height = height;
  result = av_frame_get_buffer(c->frame, 0);
  if (result < 0) return "out of memory for an H.264 frame: " + describe(result);
  c->convert = sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, AV_PIX_FMT_YUV420P, SWS_BILINEAR,
                              nullptr, nullptr, nullptr);
  if (!c->convert) return "swscale cannot convert RGB to 4:2:0 at " + std::to_string(width) + "x" + std::to_string(height);
  codec_ = std::move(c);
  return {};
}

std::string H264Writer::write(const capture::PixelBuffer& rgb) {
  if (!codec_) return "H.264 writer is not open";
  Codec& c = *codec_;
  if (rgb.width != c.encoder->width || rgb.height != c.encoder->height)
    return "frame of " + std::to_string(rgb.width) + "x" + std::to_string(rgb.height) + " for an H.264 stream of " +
           std::to_string(c.encoder->width) + "x" + std::to_string(c.encoder->height);
  // The encoder may still hold the last frame's buffer (frame threads).
  int result = av_frame_make_writable(c.frame);
  if (result < 0) return "out of memory for an H.264 frame: " + describe(result);
  const std::uint8_t* source[1] = {rgb.rgb.data()};
  const int source_stride[1] = {rgb.width * 3};
  sws_scale(c.convert, source, source_stride, 0, rgb.height, c.frame->data, c.frame->linesize);
  c.frame->pts = c.next_pts++;
  result = avcodec_send_frame(c.encoder, c.frame);
  if (result < 0) return "H.264 encoder refused a frame of " + c.said + ": " + describe(result);
  return c.drain();
}

std::string H264Writer::finish() {
  if (!codec_) return "H.264 writer is not open";
  Codec& c = *codec_;
  std::string error;
  const int result = avcodec_send_frame(c.encoder, nullptr);  // flush
  if (result < 0 && result != AVERROR_EOF) error = "H.264 encoder cannot flush " + c.said + ": " + describe(result);
  if (error.empty()) error = c.drain();
  if (error.empty()) {
    const int trailer = av_write_trailer(c.format);
    if (trailer < 0) error = "cannot finish " + c.said + ": " + describe(trailer);
  }
  close();
  return error;
}

// IntermediateWriter: the same send/receive loop, another codec.
struct IntermediateWriter::Codec {
  AVFormatContext* format = nullptr;
  AVCodecContext* encoder = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* convert = nullptr;
  AVPixelFormat source = AV_PIX_FMT_RGB24;
  std::int64_t next_pts = 0;
  std::string file, said, name;  // name: the codec as messages say it

  ~Codec() {
    sws_freeContext(convert);
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&encoder);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }

  std::string drain() {
    for (;;) {
      const int got = avcodec_receive_packet(encoder, packet);
      if (got == AVERROR(EAGAIN) || got == AVERROR_EOF) return {};
      if (got < 0) return name + " encoder failed on " + said + ": " + describe(got);
      av_packet_rescale_ts(packet, encoder->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int wrote = av_interleaved_write_frame(format, packet);
      if (wrote < 0) return "cannot write " + said + ": " + describe(wrote);
    }
  }
};

IntermediateWriter::IntermediateWriter() = default;
IntermediateWriter::~IntermediateWriter() = default;
bool IntermediateWriter::is_open() const { return codec_ != nullptr; }
void IntermediateWriter::close() { codec_.reset(); }

std::string IntermediateWriter::open(const std::filesystem::path& file, const std::string& extension, int width,
                                     int height, double fps, bool alpha) {
  close();
  const bool prores = extension == ".mov";
  if (!prores && extension != ".mkv") return "expected a .mov (ProRes 4444) or .mkv (FFV1) file, got " + extension;
  const std::string name = prores ? "ProRes 4444" : "FFV1";
  if (width <= 0 || height <= 0 || (prores && (width % 2 || height % 2)))
    return name + " needs an even output size, got " + std::to_string(width) + "x" + std::to_string(height);
  if (!(fps > 0.0)) return name + " needs a frame rate above 0, got " + std::to_string(fps);
  auto c = std::make_unique<Codec>();
  c->file = file.string();
  c->said = live::shortened(c->file);
  c->name = name;
  c->source = alpha ? AV_PIX_FMT_RGBA : AV_PIX_FMT_RGB24;
  int result = avformat_alloc_output_context2(&c->format, nullptr, prores ? "mov" : "matroska", c->file.c_str());
  if (result < 0 || !c->format) return "cannot make a video file " + c->said + ": " + describe(result);

  const AVCodec* codec = prores ? avcodec_find_encoder_by_name("prores_ks") : avcodec_find_encoder(AV_CODEC_ID_FFV1);
  if (!codec) return "this FFmpeg has no " + name + " encoder (for " + c->said + ")";
  const AVPixelFormat encoded = prores ? (alpha ? AV_PIX_FMT_YUVA444P10LE : AV_PIX_FMT_YUV444P10LE)
                                       : (alpha ? AV_PIX_FMT_BGRA : AV_PIX_FMT_BGR0);
  c->encoder = avcodec_alloc_context3(codec);
  c->encoder->width = width;
  c->encoder->height = height;
  const AVRational rate = av_d2q(fps, 1'000'000);
  c->encoder->framerate = rate;
  c->encoder->time_base = av_inv_q(rate);
  c->encoder->pix_fmt = encoded;
  if (prores) {
    // What swscale's RGB to YUV is: BT.601, limited range (as H.264 above).
    c->encoder->colorspace = AVCOL_SPC_SMPTE170M;
    c->encoder->color_primaries = AVCOL_PRI_SMPTE170M;
    c->encoder->color_trc = AVCOL_TRC_SMPTE170M;
    c->encoder->color_range = AVCOL_RANGE_MPEG;
    av_opt_set(c->encoder->priv_data, "profile", "4444", 0);
    c->encoder->codec_tag = MKTAG('a', 'p', '4', 'h');
  } else {
    av_opt_set_int(c->encoder->priv_data, "slicecrc", 1, 0);
    c->encoder->level = 3;
  }
  if (c->format->oformat->flags & AVFMT_GLOBALHEADER) c->encoder->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  result = avcodec_open2(c->encoder, codec, nullptr);
  if (result < 0) return "cannot open the " + name + " encoder for " + c->said + ": " + describe(result);

  c->stream = avformat_new_stream(c->format, nullptr);
  if (!c->stream) return "cannot add a video stream to " + c->said;
  c->stream->time_base = c->encoder->time_base;
  c->stream->avg_frame_rate = rate;
  avcodec_parameters_from_context(c->stream->codecpar, c->encoder);
  result = avio_open(&c->format->pb, c->file.c_str(), AVIO_FLAG_WRITE);
  if (result < 0) return "cannot open " + c->said + " for writing: " + describe(result);
  result = avformat_write_header(c->format, nullptr);
  if (result < 0) return "cannot start " + c->said + ": " + describe(result);

  c->frame = av_frame_alloc();
  c->packet = av_packet_alloc();
  c->frame->format = encoded;
  c->frame->width = width;
  c->frame->height = height;
  result = av_frame_get_buffer(c->frame, 0);
  if (result < 0) return "out of memory for a " + name + " frame: " + describe(result);
  c->convert = sws_getContext(width, height, c->source, width, height, encoded, SWS_BILINEAR, nullptr, nullptr, nullptr);
  if (!c->convert) return "swscale cannot convert RGB for " + name + " at " + std::to_string(width) + "x" + std::to_string(height);
  codec_ = std::move(c);
  return {};
}

std::string IntermediateWriter::write_rgb(const std::uint8_t* rgb) { return write(rgb, 3); }
std::string IntermediateWriter::write_rgba(const std::uint8_t* rgba) { return write(rgba, 4); }

std::string IntermediateWriter::write(const std::uint8_t* pixels, int bytes_per_pixel) {
  if (!codec_) return "video writer is not open";
  Codec& c = *codec_;
  if ((bytes_per_pixel == 4) != (c.source == AV_PIX_FMT_RGBA))
    return c.said + ": opened " + (c.source == AV_PIX_FMT_RGBA ? "with" : "without") + " alpha";
  int result = av_frame_make_writable(c.frame);
  if (result < 0) return "out of memory for a " + c.name + " frame: " + describe(result);
  const std::uint8_t* source[1] = {pixels};
  const int source_stride[1] = {c.encoder->width * bytes_per_pixel};
  sws_scale(c.convert, source, source_stride, 0, c.encoder->height, c.frame->data, c.frame->linesize);
  c.frame->pts = c.next_pts++;
  result = avcodec_send_frame(c.encoder, c.frame);
  if (result < 0) return c.name + " encoder refused a frame of " + c.said + ": " + describe(result);
  return c.drain();
}

std::string IntermediateWriter::finish() {
  if (!codec_) return "video writer is not open";
  Codec& c = *codec_;
  std::string error;
  const int result = avcodec_send_frame(c.encoder, nullptr);
  if (result < 0 && result != AVERROR_EOF) error = c.name + " encoder cannot flush " + c.said + ": " + describe(result);
  if (error.empty()) error = c.drain();
  if (error.empty()) {
    const int trailer = av_write_trailer(c.format);
    if (trailer < 0) error = "cannot finish " + c.said + ": " + describe(trailer);
  }
  close();
  return error;
}

}  // namespace cubism::render
