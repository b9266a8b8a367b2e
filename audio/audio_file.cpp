#include "audio/audio_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
}

namespace cubism::audio {

namespace {

std::string av_message(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof text);
  return text;
}

struct Decoder {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  SwrContext* resampler = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  ~Decoder() {
    av_frame_free(&frame);
    av_packet_free(&packet);
    swr_free(&resampler);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }
};

}  // namespace

AudioClip read_audio_file(const std::filesystem::path& path, std::string& error, int target_rate, double max_seconds) {
  error.clear();
  AudioClip clip;
  const std::string name = path.string();
  auto fail = [&](const std::string& why) {
    error = name + ": " + why;
    return AudioClip{};
  };
  Decoder d;
  if (int rc = avformat_open_input(&d.format, name.c_str(), nullptr, nullptr); rc < 0) return fail(av_message(rc));
  if (int rc = avformat_find_stream_info(d.format, nullptr); rc < 0) return fail(av_message(rc));
  const AVCodec* codec = nullptr;
  const int stream = av_find_best_stream(d.format, AVMEDIA_TYPE_AUDIO, -1, -1, &codec, 0);
  if (stream < 0 || !codec) return fail("no audio stream");
  d.codec = avcodec_alloc_context3(codec);
  if (!d.codec) return fail("out of memory");
  avcodec_parameters_to_context(d.codec, d.format->streams[stream]->codecpar);
  if (int rc = avcodec_open2(d.codec, codec, nullptr); rc < 0) return fail(av_message(rc));
  if (d.codec->sample_rate <= 0) return fail("no sample rate");
  if (d.codec->ch_layout.order == AV_CHANNEL_ORDER_UNSPEC || d.codec->ch_layout.nb_channels <= 0) {
    const int channels = std::max(1, d.codec->ch_layout.nb_channels);
    av_channel_layout_uninit(&d.codec->ch_layout);
    av_channel_layout_default(&d.codec->ch_layout, channels);
  }
  clip.sample_rate = target_rate > 0 ? target_rate : d.codec->sample_rate;
  // Every channel weighs the same in the mono mix: a custom matrix of 1 / channels.
  AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
  if (int rc = swr_alloc_set_opts2(&d.resampler, &mono, AV_SAMPLE_FMT_FLT, clip.sample_rate, &d.codec->ch_layout,
                                   d.codec->sample_fmt, d.codec->sample_rate, 0, nullptr);
      rc < 0)
    return fail(av_message(rc));
  const int channels = d.codec->ch_layout.nb_channels;
  std::vector<double> matrix(static_cast<std::size_t>(channels), 1.0 / channels);
  swr_set_matrix(d.resampler, matrix.data(), channels);
  if (int rc = swr_init(d.resampler); rc < 0) return fail(av_message(rc));
  d.packet = av_packet_alloc();
  d.frame = av_frame_alloc();
  if (!d.packet || !d.frame) return fail("out of memory");

  std::vector<float> converted;
  auto convert = [&](const AVFrame* frame) -> int {
    const int in = frame ? frame->nb_samples : 0;
    const int room = swr_get_out_samples(d.resampler, in);
    if (room <= 0) return 0;
    converted.resize(static_cast<std::size_t>(room));
    auto* out = reinterpret_cast<std::uint8_t*>(converted.data());
    const int got = swr_convert(d.resampler, &out, room, frame ? const_cast<const std::uint8_t**>(frame->extended_data) : nullptr, in);
    if (got > 0) clip.samples.insert(clip.samples.end(), converted.begin(), converted.begin() + got);
    if (max_seconds > 0.0 && static_cast<double>(clip.samples.size()) > max_seconds * clip.sample_rate) return AVERROR(E2BIG);
    return got;
  };
  auto too_long = [&] {
    char limit[32];
    std::snprintf(limit, sizeof limit, "%g", max_seconds);
    return fail(std::string("longer than ") + limit + " s, the most read");
  };
  auto drain = [&]() -> int {
    for (;;) {
      const int rc = avcodec_receive_frame(d.codec, d.frame);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return 0;
      if (rc < 0) return rc;
      if (int got = convert(d.frame); got < 0) return got;
      av_frame_unref(d.frame);
    }
  };
  for (;;) {
    const int rc = av_read_frame(d.format, d.packet);
    if (rc == AVERROR_EOF) break;
    if (rc < 0) return fail(av_message(rc));
    if (d.packet->stream_index == stream) {
      const int sent = avcodec_send_packet(d.codec, d.packet);
      av_packet_unref(d.packet);
      if (sent < 0 && sent != AVERROR(EAGAIN)) return fail(av_message(sent));
      if (int drained = drain(); drained == AVERROR(E2BIG)) return too_long();
      else if (drained < 0) return fail(av_message(drained));
    } else {
      av_packet_unref(d.packet);
    }
  }
  avcodec_send_packet(d.codec, nullptr);
  if (int drained = drain(); drained == AVERROR(E2BIG)) return too_long();
  else if (drained < 0) return fail(av_message(drained));
  for (int got = 1; got > 0;)
    if (got = convert(nullptr); got == AVERROR(E2BIG)) return too_long();
  if (clip.samples.empty()) return fail("no audio samples");
  return clip;
}

std::string write_wav16(const std::filesystem::path& path, const std::vector<float>& samples, int sample_rate) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return path.string() + ": cannot write";
  auto u32 = [&](std::uint32_t v) {
    const char bytes[4] = {char(v & 0xff), char((v >> 8) & 0xff), char((v >> 16) & 0xff), char((v >> 24) & 0xff)};
    out.write(bytes, 4);
  };
  auto u16 = [&](std::uint16_t v) {
    const char bytes[2] = {char(v & 0xff), char((v >> 8) & 0xff)};
    out.write(bytes, 2);
  };
  const auto data_bytes = static_cast<std::uint32_t>(samples.size() * 2);
  out.write("RIFF", 4);
  u32(36 + data_bytes);
  out.write("WAVEfmt ", 8);
  u32(16);
  u16(1);  // PCM
  u16(1);  // mono
  u32(static_cast<std::uint32_t>(sample_rate));
  u32(static_cast<std::uint32_t>(sample_rate) * 2);
  u16(2);
  u16(16);
  out.write("data", 4);
  u32(data_bytes);
  for (float x : samples) {
    const long v = std::lround(std::clamp(x, -1.0f, 1.0f) * 32767.0f);
    u16(static_cast<std::uint16_t>(static_cast<std::int16_t>(v)));
  }
  return out ? "" : path.string() + ": write failed";
}

}  // namespace cubism::audio
