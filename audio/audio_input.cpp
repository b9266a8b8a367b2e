#include "audio/audio_input.hpp"

#include <RtAudio.h>
#include <alsa/asoundlib.h>
#ifndef CUBISM_WITH_JACK
#error "CUBISM_WITH_JACK (0 or 1) comes from CMakeLists.txt"
#endif
#if CUBISM_WITH_JACK
#include <jack/jack.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <utility>

#include "capture/built_without.hpp"
#include "capture/reconnect_backoff.hpp"

namespace cubism::audio {

namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// RtAudio 5's error callback has no user pointer. Errors while a stream is
// being opened go to the opening thread's sink; any later one (a device
// that went away: ALSA's read errors) is counted here, and an input whose
// stream runs takes a rise of the count as "lost" (one input per process
// in practice; with several, a lost device reopens them all).
std::atomic<std::uint64_t> rtaudio_runtime_errors = 0;
thread_local std::string* rtaudio_open_error = nullptr;

void on_rtaudio_error(RtAudioError::Type type, const std::string& text) {
  if (rtaudio_open_error) {
    if (type != RtAudioError::WARNING && type != RtAudioError::DEBUG_WARNING && rtaudio_open_error->empty())
      *rtaudio_open_error = text;
    return;
  }
  if (type == RtAudioError::DEBUG_WARNING) return;
  rtaudio_runtime_errors.fetch_add(1, std::memory_order_relaxed);
}

// libjack and libasound print their own failures to stderr; the one line the caller returns says it instead.
void quiet_alsa(const char*, int, const char*, int, const char*, ...) {}
#if CUBISM_WITH_JACK
void quiet_jack(const char*) {}
#endif
void quiet_libraries() {
#if CUBISM_WITH_JACK
  jack_set_error_function(quiet_jack);
  jack_set_info_function(quiet_jack);
#endif
  snd_lib_error_set_handler(quiet_alsa);
}

// RtAudio's constructors and probes print warnings to std::cerr before a callback
// can be set; while one of these lives, they go nowhere.
class CerrQuiet {
 public:
  CerrQuiet() : previous_(std::cerr.rdbuf(buffer_.rdbuf())) {}
  ~CerrQuiet() { std::cerr.rdbuf(previous_); }
  CerrQuiet(const CerrQuiet&) = delete;
  CerrQuiet& operator=(const CerrQuiet&) = delete;

 private:
  std::stringstream buffer_;
  std::streambuf* previous_;
};

struct ApiName {
  RtAudio::Api api;
  const char* name;
};
// The APIs listed, in this order (RtAudio's dummy and OSS are left out).
constexpr ApiName kApis[] = {{RtAudio::LINUX_ALSA, "alsa"}, {RtAudio::LINUX_PULSE, "pulse"}, {RtAudio::UNIX_JACK, "jack"}};

bool compiled(RtAudio::Api api) {
  std::vector<RtAudio::Api> apis;
  RtAudio::getCompiledApi(apis);
  return std::find(apis.begin(), apis.end(), api) != apis.end();
}

RtAudio::Api api_named(const std::string& name) {
  for (const ApiName& a : kApis)
    if (name == a.name) return a.api;
  return RtAudio::UNSPECIFIED;
}

int rtaudio_callback(void*, void* input, unsigned frames, double, RtAudioStreamStatus status, void* user) {
  auto* self = static_cast<AudioInput*>(user);
  if (status & RTAUDIO_INPUT_OVERFLOW) self->on_overflow();
  if (input) self->on_samples(static_cast<const float*>(input), frames, 0);
  return 0;
}

#if CUBISM_WITH_JACK
int jack_process(jack_nframes_t frames, void* user);
void jack_shutdown(void* user) { static_cast<AudioInput*>(user)->on_lost(); }
#endif

}  // namespace

std::string list_audio_devices(std::vector<AudioDevice>& out) {
  out.clear();
  quiet_libraries();
  std::string failures;
  int index = 0;
  for (const ApiName& a : kApis) {
    if (!compiled(a.api)) continue;
    try {
      CerrQuiet quiet;
      RtAudio audio(a.api);
      audio.showWarnings(false);
      const unsigned count = audio.getDeviceCount();
      const unsigned default_input = count > 0 ? audio.getDefaultInputDevice() : 0;
      for (unsigned i = 0; i < count; ++i) {
        const RtAudio::DeviceInfo info = audio.getDeviceInfo(i);
        if (!info.probed || info.inputChannels == 0) continue;
        out.push_back({index++, a.name, info.name, static_cast<int>(info.inputChannels),
                       static_cast<int>(info.preferredSampleRate), i == default_input || info.isDefaultInput});
      }
    } catch (const RtAudioError& e) {
      if (!failures.empty()) failures += "; ";
      failures += std::string(a.name) + ": " + e.getMessage();
    }
  }
  return failures;
}

#if CUBISM_WITH_JACK
namespace {

int jack_process(jack_nframes_t frames, void* user) {
  auto* self = static_cast<AudioInput*>(user);
  self->on_samples(nullptr, frames, 1);  // the input fetches its port's buffer itself
  return 0;
}

}  // namespace
#endif

bool jack_port_built_in() { return CUBISM_WITH_JACK; }

AudioInput::AudioInput(AudioInputOptions options) : options_(std::move(options)), ring_(std::max<std::size_t>(1, options_.ring_blocks)) {
  if (!options_.record_path.empty()) recorder_ = std::make_unique<WavRecorder>(options_.record_ring_blocks);
}

AudioInput::~AudioInput() { stop(); }

std::string AudioInput::begin_recording(int rate) {
  if (!recorder_ || record_ended_) return "";
  if (!recorder_->is_open()) {
    if (std::string error = recorder_->open(options_.record_path, rate); !error.empty())
      return "audio: --record-audio " + error;
    lost_at_ns_ = 0;
    recording_.store(true, std::memory_order_release);
    return "";
  }
  if (rate != recorder_->sample_rate()) {
    recording_.store(false, std::memory_order_release);
    record_ended_ = true;
    say("audio: the device is back at " + std::to_string(rate) + " Hz, the recording " + options_.record_path.string() +
        " is at " + std::to_string(recorder_->sample_rate()) + " Hz: it ends where the device was lost");
    return "";
  }
  if (lost_at_ns_ != 0) {  // the time the device was away, as silence
    const double away_s = static_cast<double>(std::max<std::int64_t>(0, steady_ns() - lost_at_ns_)) * 1e-9;
    recorder_->add_silence(static_cast<std::uint64_t>(std::llround(away_s * rate)));
    lost_at_ns_ = 0;
  }
  recording_.store(true, std::memory_order_release);
  return "";
}

void AudioInput::record_or_say(int rate) {
  if (std::string error = begin_recording(rate); !error.empty()) {
    record_ended_ = true;  // the sound goes on; the recording is not tried again
    say(error + "; the sound goes on unrecorded");
  }
}

std::string AudioInput::start_without_device(int sample_rate) {
  stop();
  if (!analysis_ || analysis_->options().sample_rate != sample_rate) {
    AnalysisOptions analysis = options_.analysis;
    analysis.sample_rate = sample_rate;
    analysis_ = std::make_unique<AudioAnalysis>(analysis);
  }
  fill_ = 0;
  sample_rate_.store(sample_rate, std::memory_order_relaxed);
  return begin_recording(sample_rate);
}

void AudioInput::say(std::string line) {
  std::lock_guard lock(mutex_);
  if (messages_.size() < 64) messages_.push_back(std::move(line));
}

std::vector<std::string> AudioInput::take_messages() {
  std::lock_guard lock(mutex_);
  return std::exchange(messages_, {});
}

std::string AudioInput::opened_name() const {
  std::lock_guard lock(mutex_);
  return opened_name_;
}

void AudioInput::on_samples(const float* interleaved, unsigned frames, unsigned channels) {
  if (!interleaved) {  // JACK: one port, mono
#if CUBISM_WITH_JACK
    interleaved = static_cast<const float*>(jack_port_get_buffer(jack_port_, frames));
    channels = 1;
#else
    return;
#endif
  } else if (channels == 0) {  // RtAudio: the channels the stream was opened with
    channels = static_cast<unsigned>(std::max(1, static_cast<int>(rtaudio_channels_)));
  }
  const float scale = 1.0f / static_cast<float>(channels);
  for (unsigned i = 0; i < frames; ++i) {
    float sum = 0.0f;
    for (unsigned c = 0; c < channels; ++c) sum += interleaved[i * channels + c];
    hop_[fill_++] = sum * scale;
    if (fill_ == AudioAnalysis::kHop) {
      fill_ = 0;
      if (recording_.load(std::memory_order_acquire)) recorder_->push(hop_.data(), AudioAnalysis::kHop);
      if (!ring_.push(analysis_->process(hop_.data()))) dropped_.fetch_add(1, std::memory_order_relaxed);
      blocks_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  last_samples_ns_.store(steady_ns(), std::memory_order_relaxed);
}

std::string AudioInput::open_jack() {
#if !CUBISM_WITH_JACK
  return "audio (JACK): " + capture::built_without("JACK", "CUBISM_WITH_JACK");
#else
  jack_status_t status{};
  if (options_.jack_server.empty())
    jack_ = jack_client_open(options_.jack_client.c_str(), JackNoStartServer, &status);
  else
    jack_ = jack_client_open(options_.jack_client.c_str(), static_cast<jack_options_t>(JackNoStartServer | JackServerName),
                             &status, options_.jack_server.c_str());
  if (!jack_) {
    const char* server = options_.jack_server.empty() ? std::getenv("JACK_DEFAULT_SERVER") : options_.jack_server.c_str();
    return std::string("audio (JACK): no JACK server to join") + (server ? std::string(" named ") + server : "") +
           " (is a JACK server running?)";
  }
  jack_port_ = jack_port_register(jack_, "audio_in", JACK_DEFAULT_AUDIO_TYPE, JackPortIsInput, 0);
  if (!jack_port_) {
    jack_client_close(jack_);
    jack_ = nullptr;
    return "audio (JACK): could not make the port " + options_.jack_client + ":audio_in";
  }
  const int rate = static_cast<int>(jack_get_sample_rate(jack_));
  if (!analysis_ || analysis_->options().sample_rate != rate) {
    AnalysisOptions analysis = options_.analysis;
    analysis.sample_rate = rate;
    analysis_ = std::make_unique<AudioAnalysis>(analysis);
  }
  fill_ = 0;
  sample_rate_.store(rate, std::memory_order_relaxed);
  record_or_say(rate);
  jack_set_process_callback(jack_, jack_process, this);
  jack_on_shutdown(jack_, jack_shutdown, this);
  last_samples_ns_.store(steady_ns(), std::memory_order_relaxed);
  if (jack_activate(jack_) != 0) {
    jack_client_close(jack_);
    jack_ = nullptr;
    jack_port_ = nullptr;
    return "audio (JACK): could not activate the client " + options_.jack_client;
  }
  std::lock_guard lock(mutex_);
  opened_name_ = jack_port_name(jack_port_);
  return "";
#endif
}

std::string AudioInput::open_rtaudio() {
  // Which device: "API:" first keeps to that API; then "default", an index, or a part of a name.
  std::string spec = options_.device;
  RtAudio::Api only = RtAudio::UNSPECIFIED;
  if (const std::size_t colon = spec.find(':'); colon != std::string::npos && api_named(spec.substr(0, colon)) != RtAudio::UNSPECIFIED) {
    only = api_named(spec.substr(0, colon));
    spec = spec.substr(colon + 1);
  }
  std::vector<AudioDevice> devices;
  const std::string listing_failures = list_audio_devices(devices);
  const AudioDevice* chosen = nullptr;
  const bool is_index = !spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos;
  for (const AudioDevice& d : devices) {
    if (only != RtAudio::UNSPECIFIED && api_named(d.api) != only) continue;
    const bool match = spec == "default"  ? d.is_default
                       : is_index         ? d.index == std::atoi(spec.c_str())
                                          : d.name.find(spec) != std::string::npos;
    if (match) {
      chosen = &d;
      break;
    }
  }
  if (!chosen)
    return "audio: no capture device \"" + options_.device + "\" (`cubism devices` lists them)" +
           (listing_failures.empty() ? "" : "; " + listing_failures);
  const RtAudio::Api api = api_named(chosen->api);
  std::string error;
  try {
    CerrQuiet quiet;
    rtaudio_ = std::make_unique<RtAudio>(api);
    rtaudio_->showWarnings(false);
    // The device's index within its API: find it again by name (the list skips output-only devices).
    unsigned id = 0;
    bool found = false;
    const unsigned count = rtaudio_->getDeviceCount();
    for (unsigned i = 0; i < count && !found; ++i) {
      const RtAudio::DeviceInfo info = rtaudio_->getDeviceInfo(i);
      if (info.probed && info.inputChannels > 0 && info.name == chosen->name) {
        id = i;
        found = true;
      }
    }
    if (!found) throw RtAudioError("the device went away", RtAudioError::INVALID_DEVICE);
    const RtAudio::DeviceInfo info = rtaudio_->getDeviceInfo(id);
    unsigned rate = info.preferredSampleRate;
    for (unsigned r : info.sampleRates)
      if (static_cast<int>(r) == options_.sample_rate) rate = r;
    RtAudio::StreamParameters parameters;
    parameters.deviceId = id;
    parameters.nChannels = std::min(2u, info.inputChannels);
    rtaudio_channels_ = parameters.nChannels;
    RtAudio::StreamOptions stream_options;
    stream_options.streamName = options_.jack_client;
    unsigned frames = AudioAnalysis::kHop;
    if (!analysis_ || analysis_->options().sample_rate != static_cast<int>(rate)) {
      AnalysisOptions analysis = options_.analysis;
      analysis.sample_rate = static_cast<int>(rate);
      analysis_ = std::make_unique<AudioAnalysis>(analysis);
    }
    fill_ = 0;
    sample_rate_.store(static_cast<int>(rate), std::memory_order_relaxed);
    record_or_say(static_cast<int>(rate));
    rtaudio_open_error = &error;
    rtaudio_->openStream(nullptr, &parameters, RTAUDIO_FLOAT32, rate, &frames, rtaudio_callback, this, &stream_options,
                         on_rtaudio_error);
    if (error.empty() && rtaudio_->isStreamOpen()) {
      rtaudio_errors_at_open_ = rtaudio_runtime_errors.load(std::memory_order_relaxed);
      last_samples_ns_.store(steady_ns(), std::memory_order_relaxed);
      rtaudio_->startStream();
    }
    rtaudio_open_error = nullptr;
    if (error.empty() && !rtaudio_->isStreamRunning()) error = "the stream did not start";
  } catch (const RtAudioError& e) {
    rtaudio_open_error = nullptr;
    error = e.getMessage();
  }
  if (!error.empty()) {
    close_device();
    return "audio (" + chosen->api + "): " + chosen->name + ": " + error;
  }
  std::lock_guard lock(mutex_);
  opened_name_ = chosen->name;
  return "";
}

std::string AudioInput::open_device() {
  quiet_libraries();
  lost_.store(false, std::memory_order_relaxed);
  std::string error = options_.device == "jack" ? open_jack() : open_rtaudio();
  if (error.empty()) connected_.store(true, std::memory_order_release);
  return error;
}

void AudioInput::close_device() {
  connected_.store(false, std::memory_order_release);
  if (recording_.load(std::memory_order_relaxed) && lost_at_ns_ == 0) lost_at_ns_ = steady_ns();
#if CUBISM_WITH_JACK
  if (jack_) {
    jack_deactivate(jack_);  // after it returns no process callback runs
    jack_client_close(jack_);
    jack_ = nullptr;
    jack_port_ = nullptr;
  }
#endif
  if (rtaudio_) {
    try {
      CerrQuiet quiet;
      rtaudio_open_error = nullptr;
      if (rtaudio_->isStreamRunning()) rtaudio_->abortStream();
      if (rtaudio_->isStreamOpen()) rtaudio_->closeStream();  // joins RtAudio's callback thread
    } catch (const RtAudioError&) {
    }
    rtaudio_.reset();
  }
}

std::string AudioInput::start() {
  stop();
  // A recording that cannot begin is said now, whatever `wait` says (the device may be long in coming).
  if (recorder_ && !record_ended_)
    if (std::string error = WavRecorder::check(options_.record_path); !error.empty()) return "audio: --record-audio " + error;
  std::string error = open_device();
  if (!error.empty() && !options_.wait) return error;
  if (!error.empty()) say(error + "; waiting for it");
  running_ = true;
  watcher_ = std::thread([this] { watch(); });
  return "";
}

std::string AudioInput::stop() {
  {
    std::lock_guard lock(wake_mutex_);
    running_ = false;
  }
  wake_.notify_all();
  if (watcher_.joinable()) watcher_.join();
  close_device();
  if (!recorder_ || !recorder_->is_open()) return "";
  // No callback runs now: the samples of the block not yet whole go into the file too.
  if (recording_.load(std::memory_order_relaxed) && fill_ > 0) recorder_->push(hop_.data(), static_cast<std::uint32_t>(fill_));
  recording_.store(false, std::memory_order_relaxed);
  lost_at_ns_ = 0;
  return recorder_->finish();
}

void AudioInput::watch() {
  capture::CameraRequest timing;
  timing.first_retry_ms = options_.first_retry_ms;
  timing.max_retry_ms = options_.max_retry_ms;
  capture::ReconnectBackoff backoff(timing);
  bool open = connected();
  if (!open) backoff.start(false);
  std::unique_lock lock(wake_mutex_);
  while (running_) {
    wake_.wait_for(lock, std::chrono::milliseconds(50));
    if (!running_) break;
    lock.unlock();
    if (open) {
      const bool stalled = steady_ns() - last_samples_ns_.load(std::memory_order_relaxed) >
                           static_cast<std::int64_t>(options_.stall_ms) * 1'000'000;
      const bool failed = rtaudio_ && rtaudio_runtime_errors.load(std::memory_order_relaxed) != rtaudio_errors_at_open_;
      if (lost_.load(std::memory_order_acquire) || stalled || failed) {
        const std::string name = opened_name();
        close_device();
        open = false;
        say("audio: lost " + name + (stalled ? " (no samples for " + std::to_string(options_.stall_ms) + " ms)" : "") +
            "; looking for it again");
        backoff.start(true);
      }
    }
    if (!open && backoff.due()) {
      if (open_device().empty()) {
        open = true;
        reconnects_.fetch_add(1, std::memory_order_relaxed);
        say("audio: " + opened_name() + " is back");
      } else {
        backoff.failed();
      }
    }
    lock.lock();
  }
}

}  // namespace cubism::audio
