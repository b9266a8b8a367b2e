// The frame loop's interval with sound in and without (issue 21: p95
// within 0.5 ms): live, headless, 640x480 synth:pan at 30 fps, mosaic, 450
// frames (15 s; the first second left out), as end_to_end_bench's "live"
// case; "audio" adds `--audio-in jack --tempo audio` with a JACK client
// playing the 120 BPM kick track into cubism-audio:audio_in, looped, so every
// frame takes its three or four analysed blocks, hears them and, once aubio
// is sure of the tempo (after 8 s or so), moves the tempo clock. The cases
// alternate, `--rounds` times each, on the same JACK server (its own,
// tests/jack_server.sh, unless JACK_DEFAULT_SERVER names one): the
// machine's load falls on both alike. Then the frame loop's own share,
// measured directly: LiveAudio::take (pop every block since the last frame,
// Controls::hear each, the tempo) called every 33 ms for 10 s.
//
// usage: audio_live_bench [--rounds N] [--json FILE] (--help)
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <jack/jack.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "app/controls.hpp"
#include "app/live_audio.hpp"
#include "app/session.hpp"
#include "live/param_set.hpp"

namespace {

constexpr int kRate = 48000;

// The kick track of the tests (tests/audio_signals.hpp): 2 ms of noise over a 60 Hz body decaying in 30 ms, every 0.5 s.
std::vector<float> kick_loop() {
  std::vector<float> track(static_cast<std::size_t>(2 * kRate), 0.0f);
  std::mt19937 random(7);
  std::uniform_real_distribution<float> noise(-1.0f, 1.0f);
  for (double at : {0.25, 0.75, 1.25, 1.75}) {
    const auto start = static_cast<std::size_t>(std::lround(at * kRate));
    for (int i = 0; i < kRate * 60 / 1000; ++i) {
      const double t = static_cast<double>(i) / kRate;
      float x = static_cast<float>(0.8 * std::sin(2.0 * M_PI * 60.0 * t) * std::exp(-t / 0.010));
      if (i < kRate * 2 / 1000) x += 0.5f * noise(random);
      track[start + static_cast<std::size_t>(i)] += x;
    }
  }
  return track;
}

// A JACK client playing a track round and round.
class LoopPlayer {
 public:
  explicit LoopPlayer(std::vector<float> track) : track_(std::move(track)) {
    client_ = jack_client_open("cubism-bench-player", JackNoStartServer, nullptr);
    if (!client_) return;
    port_ = jack_port_register(client_, "out", JACK_DEFAULT_AUDIO_TYPE, JackPortIsOutput, 0);
    jack_set_process_callback(client_, process, this);
    jack_activate(client_);
  }
  ~LoopPlayer() {
    if (client_) jack_client_close(client_);
  }
  bool ok() const { return client_ && port_; }
  bool connect(const char* to) { return jack_connect(client_, jack_port_name(port_), to) == 0; }

 private:
  static int process(jack_nframes_t frames, void* user) {
    auto* self = static_cast<LoopPlayer*>(user);
    auto* out = static_cast<float*>(jack_port_get_buffer(self->port_, frames));
    for (jack_nframes_t i = 0; i < frames; ++i) {
      out[i] = self->track_[self->at_];
      self->at_ = (self->at_ + 1) % self->track_.size();
    }
    return 0;
  }
  std::vector<float> track_;
  std::size_t at_ = 0;
  jack_client_t* client_ = nullptr;
  jack_port_t* port_ = nullptr;
};

struct Figures {
  double p95_ms = 0.0, median_ms = 0.0;
  long long missed = 0;
  unsigned long long blocks = 0, beats = 0, dropped = 0;
  std::string tempo_source;
};

bool run_case(bool audio, LoopPlayer* player, Figures& out) {
  cubism::app::SessionOptions options;
  options.input = "synth:pan?size=640x480&fps=30";
  options.style = "mosaic";
  options.window = false;
  options.frames = 450;
  options.presets_folder = "/nonexistent";
  options.osc_port = -1;
  options.oscquery_port = -1;
  if (audio) {
    options.audio_in = "jack";
    options.tempo = "audio";
  }
  std::vector<double> intervals_ms;
  intervals_ms.reserve(static_cast<std::size_t>(options.frames));
  std::chrono::steady_clock::time_point last{};
  bool connected = !audio;
  const cubism::app::SessionResult result = cubism::app::run_live(options, [&](cubism::app::FrameReport& r) {
    if (!connected) connected = player->connect("cubism-audio:audio_in");
    const auto now = std::chrono::steady_clock::now();
    if (r.k > 30) intervals_ms.push_back(std::chrono::duration<double, std::milli>(now - last).count());
    last = now;
  });
  if (result.exit_code != 0 || !connected) {
    std::fprintf(stderr, "audio_live_bench: %s\n", connected ? result.error.c_str() : "cubism-audio:audio_in not found");
    return false;
  }
  std::sort(intervals_ms.begin(), intervals_ms.end());
  out.p95_ms = intervals_ms.empty() ? 0.0 : intervals_ms[intervals_ms.size() * 95 / 100];
  out.median_ms = intervals_ms.empty() ? 0.0 : intervals_ms[intervals_ms.size() / 2];
  out.missed = static_cast<long long>(result.stats.missed_deadlines);
  out.tempo_source = result.stats.tempo_source;
  if (result.stats.audio) {
    out.blocks = result.stats.audio->blocks;
    out.beats = result.stats.audio->beats;
    out.dropped = result.stats.audio->dropped;
  }
  return true;
}

// LiveAudio::take every 33 ms for `seconds`, the player connected: its
// durations (median, p95, max in ms) and the blocks it took.
bool time_take(LoopPlayer& player, double seconds, double& median_ms, double& p95_ms, double& max_ms,
               unsigned long long& blocks) {
  cubism::app::SessionOptions options;
  options.audio_in = "jack";
  options.tempo = "audio";
  const std::unique_ptr<cubism::app::LiveAudio> audio = cubism::app::LiveAudio::start(options);
  if (!audio || !player.connect("cubism-audio:audio_in")) return false;
  cubism::live::ParamSet params;
  cubism::app::Controls controls(params);
  std::vector<double> took_ms;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
    const auto t0 = std::chrono::steady_clock::now();
    audio->take(controls, std::chrono::duration_cast<std::chrono::nanoseconds>(t0.time_since_epoch()).count());
    took_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  blocks = audio->finish().blocks;
  std::sort(took_ms.begin(), took_ms.end());
  median_ms = took_ms[took_ms.size() / 2];
  p95_ms = took_ms[took_ms.size() * 95 / 100];
  max_ms = took_ms.back();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 3;
  std::string json_path;
  CLI::App cli{"The frame loop's interval with sound in (live --audio-in jack --tempo audio) and without."};
  cli.add_option("--rounds", rounds, "runs of each case")->capture_default_str()->check(CLI::PositiveNumber);
  cli.add_option("--json", json_path, "write the figures here");
  CLI11_PARSE(cli, argc, argv);
  // A JACK server of our own unless one is named.
  std::string pidfile;
  if (!std::getenv("JACK_DEFAULT_SERVER")) {
    const std::string name = "cubism-bench-jack-" + std::to_string(::getpid());
    pidfile = (std::filesystem::temp_directory_path() / (name + ".pid")).string();
    ::setenv("JACK_DEFAULT_SERVER", name.c_str(), 1);
    if (std::system(("sh '" CUBISM_SOURCE_DIR "/tests/jack_server.sh' start '" + pidfile + "'").c_str()) != 0) {
      std::fprintf(stderr, "audio_live_bench: no JACK server could be started (jackd, from the package jackd2)\n");
      return 1;
    }
  }
  int status = 0;
  nlohmann::json results = nlohmann::json::array();
  {
    LoopPlayer player(kick_loop());
    if (!player.ok()) {
      std::fprintf(stderr, "audio_live_bench: the player could not join the JACK server\n");
      status = 1;
    }
    std::vector<double> off_p95, on_p95;
    for (int round = 0; round < rounds && status == 0; ++round) {
      for (bool audio : {false, true}) {
        Figures f;
        if (!run_case(audio, &player, f)) {
          status = 1;
          break;
        }
        (audio ? on_p95 : off_p95).push_back(f.p95_ms);
        std::printf("%-10s round %d: interval median %7.3f ms, p95 %7.3f ms, %lld missed deadlines", audio ? "audio" : "no audio",
                    round, f.median_ms, f.p95_ms, f.missed);
        if (audio)
          std::printf(", %llu blocks taken (%llu dropped), %llu beats, tempo %s", f.blocks, f.dropped, f.beats,
                      f.tempo_source.c_str());
        std::printf("\n");
        results.push_back({{"case", audio ? "live audio" : "live"}, {"round", round}, {"interval_median_ms", f.median_ms},
                           {"interval_p95_ms", f.p95_ms}, {"missed_deadlines", f.missed}, {"audio_blocks", f.blocks},
                           {"audio_dropped", f.dropped}, {"audio_beats", f.beats}});
      }
    }
    if (status == 0) {
      auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
      };
      const double off = median(off_p95), on = median(on_p95);
      std::printf("interval p95 (median of %d rounds): no audio %.3f ms, audio %.3f ms (%+.3f ms; the aim: within 0.5 ms)\n",
                  rounds, off, on, on - off);
      double median_ms = 0, p95_ms = 0, max_ms = 0;
      unsigned long long blocks = 0;
      if (time_take(player, 10.0, median_ms, p95_ms, max_ms, blocks)) {
        std::printf("LiveAudio::take a frame (every 33 ms, %llu blocks in all): median %.4f ms, p95 %.4f ms, max %.4f ms\n",
                    blocks, median_ms, p95_ms, max_ms);
        results.push_back({{"case", "take"}, {"median_ms", median_ms}, {"p95_ms", p95_ms}, {"max_ms", max_ms},
                           {"blocks", blocks}});
      } else {
        std::fprintf(stderr, "audio_live_bench: the audio input for the take timing could not start\n");
        status = 1;
      }
    }
  }
  if (!pidfile.empty()) {
    std::system(("sh '" CUBISM_SOURCE_DIR "/tests/jack_server.sh' stop '" + pidfile + "'").c_str());
    std::filesystem::remove(pidfile + ".log");
  }
  if (!json_path.empty()) std::ofstream(json_path) << results.dump(2) << "\n";
  return status;
}
