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

#include <array>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "capture/frame_source.hpp"
#include "capture/input_recorder.hpp"
#include "capture/pixel_convert.hpp"
#include "capture/synthetic_source.hpp"
#include "live/frame_analyser.hpp"
#include "live/stage_times.hpp"
#include "live/summed_area_ring.hpp"
#include "live/param_set.hpp"
#include "live/slice_batch.hpp"
#include "live/style.hpp"
#include "live/video_cube.hpp"
#include "live/arrangement.hpp"
#include "live/edge_snap.hpp"
#include "live/engine.hpp"
#include "live/quality.hpp"
#include "live/styles/impressionist.hpp"
#include "live/styles/mondrian.hpp"
#include "live/styles/voronoi.hpp"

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

// The analysis thread's per-frame work, everything on (flow both ways with
// its mask, gradient and curvature, variance, the summed-area layer,
// low-pass), on one thread (the other core is the renderer's), frame after
// frame of a real clip so the flow is seeded as in a run. Arguments: the DIS
// preset (0 ultrafast, 1 fast, 2 medium) and the input (0: the bundled
// 640x480 street clip at 240p; 1: the same at 1280x720 (bench/run.sh makes
// it from the bundled one) at 360p, if present).
// Counters: the median of each part in ms.
void BM_AnalyseFrame(benchmark::State& state) {
  const int preset = static_cast<int>(state.range(0));
  const bool large = state.range(1) == 1;
  const std::string input = large ? std::string(CUBISM_LARGE_CLIP)
                                  : std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4";
  std::string error;
  auto source = capture::make_source(input, {}, error);
  if (!source || !source->open().empty()) {
    state.SkipWithError(("cannot open " + input).c_str());
    return;
  }
  std::vector<capture::Frame> frames;
  for (int k = 0; k < 48; ++k) {
    capture::NextResult next = source->next(std::chrono::milliseconds(1000));
    if (next.status != capture::NextStatus::frame) break;
    frames.push_back(std::move(next.frame));
  }
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  live::AnalysisSettings settings;
  settings.height = large ? 360 : 240;
  settings.flow_preset = preset;
  live::FrameAnalyser analyser;
  std::array<live::FrameAnalysis, 2> analyses;
  std::vector<std::uint32_t> sums;
  std::unique_ptr<live::VideoCube> cube;
  // Warm-up, untimed: buffers sized, DIS made, the ring allocated.
  for (int i = 0; i < 3; ++i)
    analyser.analyse(frames[static_cast<std::size_t>(i)], live::AnalysisNeeds::all(), settings,
                     i > 0 ? &analyses[static_cast<std::size_t>(i + 1) % 2] : nullptr,
                     analyses[static_cast<std::size_t>(i) % 2], sums);
  cube = std::make_unique<live::VideoCube>(60, 10);  // the summed-area rings as a run keeps them
  std::size_t k = 0;
  for (; k < 2 * static_cast<std::size_t>(cube->capacity()); ++k)  // every layer touched once
    cube->add_sums(static_cast<std::int64_t>(k), analyses[0].width, analyses[0].height, sums);
  live::StageTimes times;
  for (auto _ : state) {
    live::FrameAnalysis& out = analyses[k % 2];
    const live::FrameAnalysis* previous = k > 0 && k % frames.size() != 0 ? &analyses[(k + 1) % 2] : nullptr;
    const auto start = std::chrono::steady_clock::now();
    analyser.analyse(frames[k % frames.size()], live::AnalysisNeeds::all(), settings, previous, out, sums, &times);
    {
      live::ScopedStage sat(times, live::Stage::sat);  // the summed-area layer, as the cube adds it
      cube->add_sums(static_cast<std::int64_t>(k), out.width, out.height, sums);
    }
    times.record(live::Stage::analysis, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    ++k;
  }
  cv::setNumThreads(threads);
  for (live::Stage stage : {live::Stage::analysis, live::Stage::flow, live::Stage::gradient, live::Stage::importance,
                            live::Stage::sat, live::Stage::lowpass})
    state.counters[std::string(live::kStageNames[static_cast<std::size_t>(stage)]) + "_ms"] =
        times.summary(stage).median_ms;
}
BENCHMARK(BM_AnalyseFrame)->Args({0, 0})->Args({1, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kMillisecond);

// The analysis a render does for one style: its own needs at the render's
// 320 analysis rows of the 640x480 street clip, frame after frame (flow
// seeded), on one thread. Argument: the style's place in the catalogue.
// Counters: the median of each part in ms.
void BM_AnalyseFrameForStyle(benchmark::State& state) {
  const live::StyleEntry& entry = live::style_catalog()[static_cast<std::size_t>(state.range(0))];
  state.SetLabel(std::string(entry.name));
  const std::string input = std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4";
  std::string error;
  auto source = capture::make_source(input, {}, error);
  if (!source || !source->open().empty()) {
    state.SkipWithError(("cannot open " + input).c_str());
    return;
  }
  std::vector<capture::Frame> frames;
  for (int k = 0; k < 48; ++k) {
    capture::NextResult next = source->next(std::chrono::milliseconds(1000));
    if (next.status != capture::NextStatus::frame) break;
    frames.push_back(std::move(next.frame));
  }
  live::ParamSet params;
  const std::unique_ptr<live::Style> style = entry.make(1);
  style->declare(params);
  const live::AnalysisParamIds ids = live::declare_analysis_params(params);
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  const live::AnalysisNeeds needs = style->needs(snapshot).analysis;
  const live::AnalysisSettings settings = ids.read(snapshot);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  live::FrameAnalyser analyser;
  std::array<live::FrameAnalysis, 2> analyses;
  std::vector<std::uint32_t> sums;
  live::StageTimes times;
  std::size_t k = 0;
  for (; k < 3; ++k)  // warm-up, untimed
    analyser.analyse(frames[k], needs, settings, k > 0 ? &analyses[(k + 1) % 2] : nullptr, analyses[k % 2], sums);
  for (auto _ : state) {
    live::FrameAnalysis& out = analyses[k % 2];
    const live::FrameAnalysis* previous = k % frames.size() != 0 ? &analyses[(k + 1) % 2] : nullptr;
    const auto start = std::chrono::steady_clock::now();
    analyser.analyse(frames[k % frames.size()], needs, settings, previous, out, sums, &times);
    times.record(live::Stage::analysis, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    ++k;
  }
  cv::setNumThreads(threads);
  for (live::Stage stage : {live::Stage::analysis, live::Stage::flow, live::Stage::gradient, live::Stage::importance,
                            live::Stage::lowpass})
    state.counters[std::string(live::kStageNames[static_cast<std::size_t>(stage)]) + "_ms"] =
        times.summary(stage).median_ms;
}
BENCHMARK(BM_AnalyseFrameForStyle)->DenseRange(0, static_cast<int>(cubism::live::style_catalog().size()) - 1)->Unit(benchmark::kMillisecond);

// The bundled street clip, looping, opened; nullptr (the benchmark skipped, saying why) if it cannot be.
std::unique_ptr<capture::FrameSource> open_street_looping(benchmark::State& state) {
  const std::string input = std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4";
  capture::SourceOptions options;
  options.loop = true;
  std::string error;
  auto source = capture::make_source(input, options, error);
  if (!source || !source->open().empty()) {
    state.SkipWithError(("cannot open " + input).c_str());
    return nullptr;
  }
  return source;
}

// Voronoi seed selection for one new frame (the style's ingest: strata from
// the summed-area table, a seed in each, its colour, the index), 640x480
// input analysed at 320 rows, `voronoi.seeds` = range(0). The paper took
// 2-3 s for a whole 10 s clip at 320x240; the target here is 1 ms a frame.
void BM_VoronoiSeeding(benchmark::State& state) {
  std::unique_ptr<capture::FrameSource> source = open_street_looping(state);
  if (!source) return;
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  live::ParamSet params;
  live::VoronoiStyle style(1);
  style.declare(params);
  live::declare_analysis_params(params);
  params.set_text("voronoi.seeds=" + std::to_string(state.range(0)));
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::EngineOptions engine_options;
  live::Engine engine(std::move(source), {&style}, 0, params, engine_options);
  engine.publish_params(snapshot);
  std::int64_t n = engine.step_until(20);  // warm-up (its 21 samples are a tenth of the median's)
  for (auto _ : state) n = engine.step_until(n + 1);
  cv::setNumThreads(threads);
  state.counters["seeding_ms"] = engine.times().summary(live::Stage::ingest).median_ms;
  state.counters["analysis_ms"] = engine.times().summary(live::Stage::analysis).median_ms;
}
BENCHMARK(BM_VoronoiSeeding)->Arg(16)->Arg(64)->Arg(256)->Unit(benchmark::kMillisecond)->Iterations(200);

// A style's ingest (the analysis thread's work for its solids, after the
// analysis) at a quality level (live/quality.hpp), every frame at that
// level as a replay of its log makes them: the street clip, 640x480 input
// analysed at the default rows, the style's defaults. Arguments: the style
// (0 impressionist, 1 voronoi, 2 voronoi at 256 seeds) and the level; from
// kFewerSolidsLevel on a frame seeds fewer new solids, and level 1 (only
// the flow cheaper) is the baseline that step is measured against.
// Counters: the ingest's median and 95th percentile, the analysis' median, in ms.
void BM_IngestAtQuality(benchmark::State& state) {
  std::unique_ptr<capture::FrameSource> source = open_street_looping(state);
  if (!source) return;
  const int level = static_cast<int>(state.range(1));
  std::unique_ptr<live::Style> style;
  if (state.range(0) == 0) style = std::make_unique<live::ImpressionistStyle>(1);
  else style = std::make_unique<live::VoronoiStyle>(1);
  state.SetLabel(std::string(style->name()) + (state.range(0) == 2 ? " 256 seeds" : "") + " level " +
                 std::to_string(level));
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  live::ParamSet params;
  style->declare(params);
  live::declare_analysis_params(params);
  if (state.range(0) == 2) params.set_text("voronoi.seeds=256");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::Engine engine(std::move(source), {style.get()}, 0, params, live::EngineOptions{});
  engine.follow_quality({{0, level}});
  engine.publish_params(snapshot);
  std::int64_t n = engine.step_until(20);  // warm-up (its 21 samples are a fifteenth of the median's)
  for (auto _ : state) n = engine.step_until(n + 1);
  cv::setNumThreads(threads);
  state.counters["ingest_ms"] = engine.times().summary(live::Stage::ingest).median_ms;
  state.counters["ingest_p95_ms"] = engine.times().summary(live::Stage::ingest).p95_ms;
  state.counters["analysis_ms"] = engine.times().summary(live::Stage::analysis).median_ms;
}
BENCHMARK(BM_IngestAtQuality)
    ->ArgsProduct({{0, 1, 2}, {0, 1, 2, 3}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(300);

// A fresh Mondrian kd-tree (a start or a cut) weighed over 8 frames of
// 640x480 input analysed at 320 rows, `mondrian.cells` = range(0).
// The paper's summed-area table took seconds; the target is 2 ms a block.
void BM_MondrianBlock(benchmark::State& state) {
  const std::string input = std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4";
  std::string error;
  auto source = capture::make_source(input, {}, error);
  if (!source || !source->open().empty()) {
    state.SkipWithError(("cannot open " + input).c_str());
    return;
  }
  live::ParamSet params;
  live::MondrianStyle style(1);
  style.declare(params);
  live::declare_analysis_params(params);
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::Engine engine(std::move(source), {&style}, 0, params, live::EngineOptions{});
  engine.publish_params(snapshot);
  const std::int64_t n = engine.step_until(20);
  live::MondrianStyle::TreeSettings settings;
  settings.cells = static_cast<int>(state.range(0));
  std::vector<live::CubeBox> leaves;
  for (auto _ : state) {
    live::MondrianStyle::partition(engine.cube(), n - 7, n, settings, 1, leaves);
    benchmark::DoNotOptimize(leaves.data());
  }
  state.counters["leaves"] = static_cast<double>(leaves.size());
}
BENCHMARK(BM_MondrianBlock)->Arg(16)->Arg(64)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond);

// The arrangement of range(0) lines in a 4:3 frame (the shards style's
// work a frame): the target is 1 ms for 32 lines. Random lines, a fixed seed.
void BM_Arrangement(benchmark::State& state) {
  std::vector<live::ArrangementLine> lines;
  std::uint32_t x = 12345;
  auto next = [&] { return (x = x * 1664525u + 1013904223u) / 4294967296.0; };
  for (int i = 0; i < state.range(0); ++i) {
    const glm::dvec2 p(next() * 4.0 / 3.0, next());
    const double angle = next() * 3.14159265358979;
    lines.push_back({p, p + glm::dvec2(std::cos(angle), std::sin(angle))});
  }
  live::Arrangement arrangement;
  for (auto _ : state) {
    live::arrange(lines, 4.0 / 3.0, 1.0, arrangement);
    benchmark::DoNotOptimize(arrangement.polygons.data());
  }
  state.counters["polygons"] = static_cast<double>(arrangement.polygons.size());
}
BENCHMARK(BM_Arrangement)->Arg(8)->Arg(32)->Arg(64)->Unit(benchmark::kMillisecond);

// The shard editor's "snap to edge": one line on a 640x480 frame of the
// street clip (an editing action, not per frame).
void BM_EdgeSnap(benchmark::State& state) {
  std::string error;
  auto source = capture::make_source(std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4", {}, error);
  if (!source || !source->open().empty()) {
    state.SkipWithError("no street clip");
    return;
  }
  const capture::Frame frame = source->next(std::chrono::seconds(5)).frame;
  const live::LineKey line{0.0, {0.30, 0.0}, {0.42, 1.0}};
  for (auto _ : state) benchmark::DoNotOptimize(live::snap_to_edge(*frame.pixels, line));
}
BENCHMARK(BM_EdgeSnap)->Unit(benchmark::kMillisecond);

// A camera's frame to RGB at 1280x720 (targets: YUYV <= 2 ms, MJPEG <= 6 ms).
// The picture: the street clip's first frame scaled up, so the JPEG is a
// photograph's size, not a flat test pattern's.
cv::Mat street_720p() {
  std::string error;
  auto source = capture::make_source(std::string(CUBISM_RECORDINGS_DIR) + "/street-640x480.mp4", {}, error);
  cv::Mat rgb(720, 1280, CV_8UC3, cv::Scalar(90, 120, 150));
  if (source && source->open().empty()) {
    const capture::Frame frame = source->next(std::chrono::seconds(5)).frame;
    const cv::Mat small(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.pixels->rgb.data()));
    cv::resize(small, rgb, rgb.size());
  }
  return rgb;
}

void BM_YuyvToRgb720p(benchmark::State& state) {
  cv::setNumThreads(1);  // as on the capture thread (the analysis thread holds OpenCV to one)
  std::vector<std::uint8_t> yuyv(1280 * 720 * 2);
  for (std::size_t i = 0; i < yuyv.size(); ++i) yuyv[i] = static_cast<std::uint8_t>((i * 7) & 0xff);
  capture::PixelBuffer out;
  out.resize(1280, 720);
  for (auto _ : state) {
    capture::yuyv_to_rgb(yuyv.data(), 1280 * 2, 1280, 720, out);
    benchmark::DoNotOptimize(out.rgb.data());
  }
}
BENCHMARK(BM_YuyvToRgb720p)->Unit(benchmark::kMillisecond);

void BM_Nv12ToRgb720p(benchmark::State& state) {
  std::vector<std::uint8_t> nv12(1280 * 720 * 3 / 2);
  for (std::size_t i = 0; i < nv12.size(); ++i) nv12[i] = static_cast<std::uint8_t>((i * 13) & 0xff);
  capture::PixelBuffer out;
  out.resize(1280, 720);
  for (auto _ : state) {
    capture::nv12_to_rgb(nv12.data(), 1280, nv12.data() + 1280 * 720, 1280, 1280, 720, out);
    benchmark::DoNotOptimize(out.rgb.data());
  }
}
BENCHMARK(BM_Nv12ToRgb720p)->Unit(benchmark::kMillisecond);

void BM_MjpegDecode720p(benchmark::State& state) {
  cv::Mat bgr;
  cv::cvtColor(street_720p(), bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> jpeg;
  cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85});  // a webcam's MJPEG quality
  capture::JpegDecoder decoder;
  capture::PixelBuffer out;
  for (auto _ : state) {
    decoder.decode(jpeg.data(), jpeg.size(), out);
    benchmark::DoNotOptimize(out.rgb.data());
  }
  state.counters["jpeg_kB"] = static_cast<double>(jpeg.size()) / 1024.0;
}
BENCHMARK(BM_MjpegDecode720p)->Unit(benchmark::kMillisecond);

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
