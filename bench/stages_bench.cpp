// Per-stage CPU benchmarks (Google Benchmark): the work each frame costs on
// the threads that are not GL. The GPU side is measured end to end by
// end_to_end_bench, through glFinish.
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include "capture/frame_source.hpp"
#include "capture/input_recorder.hpp"
#include "capture/synthetic_source.hpp"
#include "live/frame_analyser.hpp"
#include "live/param_set.hpp"
#include "live/slice_batch.hpp"
#include "live/style.hpp"
#include "live/video_cube.hpp"

namespace {

using namespace cubism;

// Decoding a synthetic 640x480 frame (the capture thread's work for synth: inputs).
void BM_SyntheticBallFrame(benchmark::State& state) {
  std::string error;
  auto source = capture::make_source("synth:ball?size=640x480", {}, error);
  source->open();
  for (auto _ : state) benchmark::DoNotOptimize(source->next(std::chrono::milliseconds(100)));
}
BENCHMARK(BM_SyntheticBallFrame)->Unit(benchmark::kMillisecond);

// Recording the input (--record-input): one 640x480 frame handed to the recorder and
// encoded (FFV1) by its thread. items_per_second is the encoder's rate in fps; live
// keeps up while it is above the input's rate.
void BM_RecordInputFrame(benchmark::State& state) {
  std::string error;
  auto source = capture::make_source("synth:pan?size=640x480", {}, error);
  source->open();
  std::vector<capture::Frame> frames;
  for (int k = 0; k < 8; ++k) frames.push_back(source->next(std::chrono::milliseconds(100)).frame);
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("cubism-bench-record-" + std::to_string(::getpid()) + ".mkv");
  capture::InputRecorder recorder;
  if (std::string e = recorder.open(file, 640, 480, 25.0); !e.empty()) {
    state.SkipWithError(e.c_str());
    return;
  }
  std::size_t k = 0;
  for (auto _ : state) {
    recorder.write(frames[k++ % frames.size()]);
    while (recorder.stats().written < recorder.stats().queued)
      std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  state.SetItemsProcessed(state.iterations());
  recorder.abort();
}
BENCHMARK(BM_RecordInputFrame)->Unit(benchmark::kMillisecond)->UseRealTime();

// The analysis thread's per-frame work today: luma at <= 320 rows and mean colour.
void BM_AnalyseFrame(benchmark::State& state) {
  std::string error;
  auto source = capture::make_source("synth:pan?size=640x480", {}, error);
  source->open();
  const capture::Frame frame = source->next(std::chrono::milliseconds(100)).frame;
  live::FrameAnalyser analyser;
  live::FrameAnalysis analysis;
  for (auto _ : state) analyser.analyse(frame, analysis);
}
BENCHMARK(BM_AnalyseFrame)->Unit(benchmark::kMillisecond);

// Storing a frame into the cube ring (prepare + publish).
void BM_CubeStore(benchmark::State& state) {
  std::string error;
  auto source = capture::make_source("synth:pan?size=640x480", {}, error);
  source->open();
  const capture::Frame frame = source->next(std::chrono::milliseconds(100)).frame;
  live::VideoCube cube(60, 10);
  std::int64_t n = 0;
  for (auto _ : state) {
    cube.prepare(n, frame);
    cube.publish(n);
    ++n;
  }
}
BENCHMARK(BM_CubeStore);

// One immutable parameter snapshot per sliced frame.
void BM_ParamSnapshot(benchmark::State& state) {
  live::ParamSet params;
  auto style = live::find_style("mosaic")->make(1);
  style->declare(params);
  live::ParamSnapshot snapshot;
  for (auto _ : state) {
    params.apply_posted();
    params.snapshot(snapshot);
    benchmark::DoNotOptimize(snapshot);
  }
}
BENCHMARK(BM_ParamSnapshot);

// The mosaic's slice: one sprite per tile, with perturbations. Argument: tiles across (rows = 3/4 of it).
void BM_MosaicSlice(benchmark::State& state) {
  live::ParamSet params;
  auto style = live::find_style("mosaic")->make(1);
  style->declare(params);
  const int across = static_cast<int>(state.range(0));
  const std::string error = params.set_text("mosaic.grid_x=" + std::to_string(across)) +
                            params.set_text("mosaic.grid_y=" + std::to_string(across * 3 / 4));
  if (!error.empty()) {
    state.SkipWithError(error.c_str());
    return;
  }
  params.set_text("mosaic.rotation.var=10");
  params.set_text("mosaic.time_offset.var=4");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  const live::SliceContext context{0, 70, 640, 480, 640, 480};
  live::SliceBatch batch;
  double t = 60.0;
  for (auto _ : state) {
    batch.clear();
    style->slice(t, snapshot, context, batch);
    t += 0.25;
    if (t > 65) t = 60.0;
  }
  state.SetItemsProcessed(state.iterations() * across * (across * 3 / 4));
}
BENCHMARK(BM_MosaicSlice)->Arg(16)->Arg(32)->Arg(64);

// Reading the frame index back from pixels (what the latency tests do per frame).
void BM_ReadIndexPattern(benchmark::State& state) {
  capture::PixelBuffer pixels;
  pixels.resize(640, 480);
  capture::draw_index_pattern(123456, pixels);
  for (auto _ : state)
    benchmark::DoNotOptimize(capture::read_index_pattern(pixels.rgb.data(), pixels.width, pixels.height,
                                                         pixels.width * 3, false));
}
BENCHMARK(BM_ReadIndexPattern);

}  // namespace

BENCHMARK_MAIN();
