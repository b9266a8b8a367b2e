// Generated sound for the audio tests (audio_test, audio_live_test): a 120
// BPM kick track (48 kHz: a 2 ms noise click over a 60 Hz body decaying in
// 30 ms, every 0.5 s), kicks with hi-hats, white noise, sine sweeps; and a
// JACK client that plays a track into a port.
#pragma once

#include <jack/jack.h>

#include <atomic>
#include <cmath>
#include <cstddef>
#include <random>
#include <string>
#include <vector>

namespace cubism::test {

constexpr int kRate = 48000;

// A kick: a 2 ms noise click over a 60 Hz body decaying in 30 ms (time constant 10 ms, cut at 60 ms).
inline void add_kick(std::vector<float>& track, double at_s, std::mt19937& random) {
  std::uniform_real_distribution<float> noise(-1.0f, 1.0f);
  const auto start = static_cast<std::size_t>(std::lround(at_s * kRate));
  for (int i = 0; i < kRate * 60 / 1000 && start + i < track.size(); ++i) {
    const double t = static_cast<double>(i) / kRate;
    float x = static_cast<float>(0.8 * std::sin(2.0 * M_PI * 60.0 * t) * std::exp(-t / 0.010));
    if (i < kRate * 2 / 1000) x += 0.5f * noise(random);
    track[start + i] += x;
  }
}

// A closed hi-hat: 30 ms of differentiated (high-passed) noise decaying with a 8 ms time constant.
inline void add_hat(std::vector<float>& track, double at_s, std::mt19937& random) {
  std::uniform_real_distribution<float> noise(-1.0f, 1.0f);
  const auto start = static_cast<std::size_t>(std::lround(at_s * kRate));
  float previous = 0.0f;
  for (int i = 0; i < kRate * 30 / 1000 && start + i < track.size(); ++i) {
    const float n = noise(random);
    track[start + i] += 0.25f * (n - previous) * static_cast<float>(std::exp(-(static_cast<double>(i) / kRate) / 0.008));
    previous = n;
  }
}

// 120 BPM: 24 kicks in 12 s (or `kicks` in kicks / 2 s), the first at 0.25 s.
inline std::vector<double> kick_times(int kicks = 24) {
  std::vector<double> times;
  for (int k = 0; k < kicks; ++k) times.push_back(0.25 + 0.5 * k);
  return times;
}

inline std::vector<float> kick_track(bool with_hats = false, int kicks = 24) {
  std::vector<float> track(static_cast<std::size_t>(kicks * kRate / 2), 0.0f);
  std::mt19937 random(7);
  for (double t : kick_times(kicks)) {
    add_kick(track, t, random);
    if (with_hats) add_hat(track, t + 0.25, random);  // off the beat: eighth notes with the kicks
  }
  return track;
}

inline std::vector<float> white_noise(double seconds, float amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> noise(-amplitude, amplitude);
  std::vector<float> out(static_cast<std::size_t>(seconds * kRate));
  for (float& x : out) x = noise(random);
  return out;
}

// A logarithmic sweep from f0 to f1 over `seconds`; frequency_at(t) says where it is.
struct Sweep {
  double f0 = 40.0, f1 = 12000.0, seconds = 10.0;
  double frequency_at(double t) const { return f0 * std::pow(f1 / f0, t / seconds); }
  double time_of(double f) const { return seconds * std::log(f / f0) / std::log(f1 / f0); }
  std::vector<float> samples(float amplitude) const {
    std::vector<float> out(static_cast<std::size_t>(seconds * kRate));
    const double k = std::log(f1 / f0) / seconds;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double t = static_cast<double>(i) / kRate;
      out[i] = static_cast<float>(amplitude * std::sin(2.0 * M_PI * f0 * (std::exp(k * t) - 1.0) / k));
    }
    return out;
  }
};

// A JACK client with one output port that plays a track once `play` is set,
// then silence; on the default server (JACK_DEFAULT_SERVER), or `server`.
class Player {
 public:
  explicit Player(std::vector<float> track, const char* name = "cubism-test-player", const char* server = nullptr)
      : track_(std::move(track)) {
    client_ = server ? jack_client_open(name, static_cast<jack_options_t>(JackNoStartServer | JackServerName), nullptr,
                                        server)
                     : jack_client_open(name, JackNoStartServer, nullptr);
    if (!client_) return;
    port_ = jack_port_register(client_, "out", JACK_DEFAULT_AUDIO_TYPE, JackPortIsOutput, 0);
    jack_set_process_callback(client_, process, this);
    jack_activate(client_);
  }
  ~Player() {
    if (client_) jack_client_close(client_);
  }
  bool ok() const { return client_ && port_; }
  int rate() const { return static_cast<int>(jack_get_sample_rate(client_)); }
  std::string port() const { return jack_port_name(port_); }
  bool connect(const std::string& to) { return jack_connect(client_, port().c_str(), to.c_str()) == 0; }
  void play() { playing_.store(true); }
  bool done() const { return position_.load() >= track_.size(); }

 private:
  static int process(jack_nframes_t frames, void* user) {
    auto* self = static_cast<Player*>(user);
    auto* out = static_cast<float*>(jack_port_get_buffer(self->port_, frames));
    std::size_t at = self->position_.load(std::memory_order_relaxed);
    const bool playing = self->playing_.load(std::memory_order_relaxed);
    for (jack_nframes_t i = 0; i < frames; ++i) out[i] = playing && at < self->track_.size() ? self->track_[at++] : 0.0f;
    self->position_.store(at, std::memory_order_relaxed);
    return 0;
  }
  std::vector<float> track_;
  jack_client_t* client_ = nullptr;
  jack_port_t* port_ = nullptr;
  std::atomic<bool> playing_ = false;
  std::atomic<std::size_t> position_ = 0;
};

}  // namespace cubism::test
