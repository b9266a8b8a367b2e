// The audio analysis' cost on the audio thread (Google Benchmark): one
// 512-sample block (aubio's hop, 10.7 ms of sound at 48 kHz) through
// audio::AudioAnalysis: level, three bands from the phase vocoder, aubio's
// onset and tempo. The signal is a generated 120 BPM kick and hi-hat track,
// looped. The block's budget is the 10.7 ms it lasts (at 44.1 kHz, 11.6 ms).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "audio/audio_analysis.hpp"

namespace {

using cubism::audio::AudioAnalysis;

std::vector<float> kick_and_hat_track(int rate, double seconds) {
  std::vector<float> track(static_cast<std::size_t>(seconds * rate), 0.0f);
  std::mt19937 random(1);
  std::uniform_real_distribution<float> noise(-1.0f, 1.0f);
  for (double beat = 0.0; beat < seconds; beat += 0.5) {
    const auto kick = static_cast<std::size_t>(beat * rate);
    for (int i = 0; i < rate * 60 / 1000 && kick + i < track.size(); ++i) {
      const double t = static_cast<double>(i) / rate;
      track[kick + i] += static_cast<float>(0.8 * std::sin(2.0 * M_PI * 60.0 * t) * std::exp(-t / 0.010)) +
                         (i < rate / 500 ? 0.5f * noise(random) : 0.0f);
    }
    const auto hat = static_cast<std::size_t>((beat + 0.25) * rate);
    for (int i = 0; i < rate * 30 / 1000 && hat + i < track.size(); ++i)
      track[hat + i] += 0.2f * noise(random) * static_cast<float>(std::exp(-(static_cast<double>(i) / rate) / 0.008));
  }
  return track;
}

void BM_AudioAnalysisBlock(benchmark::State& state) {
  const int rate = static_cast<int>(state.range(0));
  const std::vector<float> track = kick_and_hat_track(rate, 8.0);
  cubism::audio::AnalysisOptions options;
  options.sample_rate = rate;
  AudioAnalysis analysis(options);
  std::size_t at = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(analysis.process(track.data() + at));
    at += AudioAnalysis::kHop;
    if (at + AudioAnalysis::kHop > track.size()) at = 0;
  }
  state.counters["onsets"] = static_cast<double>(analysis.latest().onsets);
}
BENCHMARK(BM_AudioAnalysisBlock)->Arg(48000)->Arg(44100)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
