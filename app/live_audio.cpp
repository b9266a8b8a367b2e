// Sound in, live. See live_audio.hpp.
#include "app/live_audio.hpp"

#include "app/controls.hpp"
#include "capture/built_without.hpp"
#include "live/echo.hpp"
#include "live/log.hpp"

namespace cubism::app {

namespace {

audio::AudioInputOptions input_options(const SessionOptions& options) {
  audio::AudioInputOptions o;
  o.device = options.audio_in;
  o.jack_server = options.audio_jack_server;
  o.wait = true;  // a device not there yet is looked for, as a camera is
  o.record_path = options.record_audio;
  return o;
}

}  // namespace

Failure check_audio_options(const SessionOptions& options) {
  if (options.tempo != "default" && options.tempo != "audio")
    return Failure::bad_input("--tempo " + live::quoted(options.tempo) + ": must be default or audio");
  if (options.audio_in == "jack" && !audio::jack_port_built_in())
    return Failure::bad_input("--audio-in jack: " + capture::built_without("JACK", "CUBISM_WITH_JACK"));
  if (options.audio_in.empty()) {
    if (!options.record_audio.empty())
      return Failure::bad_input("--record-audio " + options.record_audio + ": needs --audio-in (the sound to record)");
    if (options.tempo == "audio") return Failure::bad_input("--tempo audio: needs --audio-in (the sound to follow)");
  }
  if (options.tempo == "audio" && options.link)
    return Failure::bad_input("--tempo audio and --link: one clock leads the tempo; give one or the other");
  return {};
}

LiveAudio::LiveAudio(const SessionOptions& options)
    : input_(input_options(options)), lead_tempo_(options.tempo == "audio") {}

std::unique_ptr<LiveAudio> LiveAudio::start(const SessionOptions& options) {
  if (options.audio_in.empty()) return nullptr;
  auto made = std::make_unique<LiveAudio>(options);
  if (std::string error = made->input_.start(); !error.empty()) {
    live::log_warning("--audio-in " + options.audio_in + ": " + error + " (the show goes on without sound)");
    return nullptr;
  }
  made->check_in();
  return made;
}

void LiveAudio::take(Controls& controls, std::int64_t now_ns) {
  while (input_.pop(block_)) {
    controls.hear(block_);
    if (lead_tempo_) tempo_.hear(controls.router().tempo(), block_, now_ns);
    ++blocks_;
    if (block_.onset) {
      ++onsets_;
      onset_ns_ = now_ns;
    }
    if (block_.beat) {
      ++beats_;
      beat_ns_ = now_ns;
    }
    latest_ = block_;
  }
}

void LiveAudio::check_in() {
  if (!said_connected_ && input_.connected()) {
    said_connected_ = true;
    live::log_info("audio: " + input_.opened_name() + " at " + std::to_string(input_.sample_rate()) + " Hz" +
                   (lead_tempo_ ? ", leading the tempo once its tempo is heard" : ""));
  }
  for (const std::string& line : input_.take_messages()) {
    if (line.find(" is back") != std::string::npos) live::log_info(line);
    else live::log_warning(line + (line.find("waiting") != std::string::npos ? " (the show goes on without sound)" : ""));
  }
}

render::AudioLevels LiveAudio::levels(std::int64_t now_ns) const {
  render::AudioLevels a;
  a.present = true;
  a.connected = input_.connected();
  if (!a.connected) return a;
  a.rms = latest_.level;
  a.peak = latest_.peak;
  a.low = latest_.low;
  a.mid = latest_.mid;
  a.high = latest_.high;
  a.onset = onsets_ > 0 && now_ns - onset_ns_ < kFlashNs;
  a.beat = beats_ > 0 && now_ns - beat_ns_ < kFlashNs;
  a.bpm = latest_.bpm;
  a.confidence = latest_.confidence;
  return a;
}

SessionStats::Audio LiveAudio::finish() {
  SessionStats::Audio stats;
  stats.device = input_.opened_name();
  if (std::string failed = input_.stop(); !failed.empty()) live::log_error(failed);  // the recording's
  check_in();
  stats.onsets = onsets_;
  stats.beats = beats_;
  stats.bpm = latest_.bpm;
  stats.confidence = latest_.confidence;
  stats.blocks = blocks_;
  stats.dropped = input_.dropped();
  stats.reconnects = input_.reconnects();
  return stats;
}

}  // namespace cubism::app
