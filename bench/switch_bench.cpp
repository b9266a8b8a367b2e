// Style switches live (Google Benchmark): the time from a switch request to
// the new style being active, for every ordered pair of the six styles, on
// the 640x480 street recording delivered at its own rate with the engine's
// capture and analysis threads running. Counters: frames the capture queue
// dropped during the switch (the live clock held by a stalled analysis
// shows there) and the longest the cube's newest frame stood still.
#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_source.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/param_set.hpp"
#include "live/style.hpp"

namespace {

using namespace cubism;
using Clock = std::chrono::steady_clock;

// One live engine for every pair: all six styles, the street clip looping at 25 fps.
struct LiveRun {
  live::ParamSet params;
  std::vector<std::unique_ptr<live::Style>> styles;
  std::unique_ptr<live::Engine> engine;

  LiveRun() {
    std::vector<live::Style*> pointers;
    for (const live::StyleEntry& entry : live::style_catalog()) {
      styles.push_back(entry.make(1));
      styles.back()->declare(params);
      pointers.push_back(styles.back().get());
    }
    live::declare_analysis_params(params);
    std::string error;
    capture::SourceOptions options;
    options.paced = true;
    options.loop = true;
    auto source = capture::make_source(std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4", options, error);
    if (!source || !(error = source->open()).empty()) throw std::runtime_error("street-640x480.mp4: " + error);
    engine = std::make_unique<live::Engine>(std::move(source), pointers, 0, params, live::EngineOptions{});
    engine->start();
  }
  // Waits until `frames` more frames are in the cube.
  void wait_frames(int frames) const {
    const std::int64_t until = engine->cube().newest() + frames;
    while (engine->cube().newest() < until) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  void switch_and_wait(std::size_t index) const {
    engine->request_style(index);
    while (engine->active_style() != index) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
};

LiveRun& live_run() {
  static LiveRun run;
  return run;
}

void BM_Switch(benchmark::State& state, std::size_t from, std::size_t to) {
  LiveRun& run = live_run();
  double dropped = 0.0, stall_ms = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    run.switch_and_wait(from);
    run.wait_frames(30);  // the cube holds what `from` analyses, as in a show
    state.ResumeTiming();
    const std::int64_t dropped_before = run.engine->dropped();
    const Clock::time_point start = Clock::now();
    run.engine->request_style(to);
    std::int64_t newest = run.engine->cube().newest();
    Clock::time_point advanced = start;
    double longest = 0.0;
    while (run.engine->active_style() != to) {
      std::this_thread::sleep_for(std::chrono::microseconds(500));
      const Clock::time_point now = Clock::now();
      if (const std::int64_t n = run.engine->cube().newest(); n != newest) {
        newest = n;
        advanced = now;
      }
      longest = std::max(longest, std::chrono::duration<double, std::milli>(now - advanced).count());
    }
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - start).count());
    dropped += static_cast<double>(run.engine->dropped() - dropped_before);
    stall_ms = std::max(stall_ms, longest);
  }
  state.counters["dropped"] = benchmark::Counter(dropped, benchmark::Counter::kAvgIterations);
  state.counters["stall_ms"] = stall_ms;
}

}  // namespace

int main(int argc, char** argv) {
  const auto& catalog = live::style_catalog();
  for (std::size_t from = 0; from < catalog.size(); ++from)
    for (std::size_t to = 0; to < catalog.size(); ++to) {
      if (from == to) continue;
      const std::string name = "BM_Switch/" + std::string(catalog[from].name) + "->" + std::string(catalog[to].name);
      benchmark::RegisterBenchmark(name.c_str(), BM_Switch, from, to)
          ->UseManualTime()
          ->Iterations(3)
          ->Unit(benchmark::kMillisecond);
    }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  live_run().engine->stop();
  return 0;
}
