// Replays that never drift, under load: with a CPU hog beside it (a
// spinning thread per core, started by the test), a live show records its
// input and its controls; the render of that recording with that log shows
// every presented frame again, pixel for pixel, whatever the live run
// dropped or whatever quality it gave way to: the mosaic under the
// analysis overlay (a step of quality shows in the flow's colours), and the
// impressionist, whose strokes are sliced live while the next frame is
// being ingested. And the input recorder never
// loses a frame the cube took, however far its encoder falls behind.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "app/session.hpp"
#include "capture/input_recorder.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;

// One thread per core, spinning until the hog goes.
class CpuHog {
 public:
  CpuHog() {
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    for (unsigned i = 0; i < cores; ++i)
      threads_.emplace_back([this] {
        volatile std::uint64_t x = 0;
        while (!stop_.load(std::memory_order_relaxed)) x = x * 6364136223846793005ull + 1442695040888963407ull;
      });
  }
  ~CpuHog() { stop(); }
  void stop() {
    stop_.store(true);
    for (std::thread& t : threads_)
      if (t.joinable()) t.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

// The show's quality, auto (the default) or fixed, and its style; either way the replay equals it.
struct LoadCase {
  const char* quality;
  const char* style;
};
class LoadReplay : public ::testing::TestWithParam<LoadCase> {};

TEST_P(LoadReplay, UnderACpuHogTheRenderOfTheRecordingEqualsTheShowFrameForFrame) {
  test::TempFolder dir("load_replay");
  const auto log = dir.path() / "controls.jsonl";
  const auto video = dir.path() / "input.mkv";
  app::SessionOptions live;
  // Everything analysed, at twice the usual rate, and the flow drawn over
  // the picture (its colour wheel): a step of quality shows in the pixels.
  live.input = "synth:ball?fps=50&size=480x360";
  live.show = "analysis";
  live.window = false;
  live.frames = 50;
  live.osc_port = -1;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  live.record_input = video.string();
  live.quality = GetParam().quality;
  live.style = GetParam().style;
  std::vector<capture::PixelBuffer> presented;
  std::vector<double> times;
  app::SessionResult result;
  {
    CpuHog hog;
    result = app::run_live(live, [&](app::FrameReport& r) {
      presented.push_back(r.target->read_back());
      times.push_back(r.t);
    });
  }
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 50u);
  // The figures of the loaded run (how loaded depends on the machine: not asserted).
  std::printf("loaded live run, %s, quality %s: %lld frames in, %lld dropped by capture (%lld stood in), %lld quality changes (level %d at the end), "
              "%lld recorded, %lld dropped by the recorder, %lld missing from the recording\n",
              GetParam().style, GetParam().quality, static_cast<long long>(result.stats.frames_in),
              static_cast<long long>(result.stats.dropped), static_cast<long long>(result.stats.stood_in),
              static_cast<long long>(result.stats.quality_changes), result.stats.quality_level,
              static_cast<long long>(result.stats.recorded_frames), static_cast<long long>(result.stats.recording_dropped),
              static_cast<long long>(result.stats.recording_gaps));
  EXPECT_EQ(result.stats.recording_dropped, 0) << "the recording holds every frame the cube took";
  EXPECT_EQ(result.stats.recording_gaps, 0);

  app::SessionOptions o;
  o.input = video.string();
  o.show = "analysis";
  o.controls_file = log.string();
  o.presets_folder = "/nonexistent";
  o.style = GetParam().style;
  std::vector<capture::PixelBuffer> rendered;
  std::vector<double> rendered_times;
  const app::SessionResult replay = app::run_render(o, [&](app::FrameReport& r) {
    rendered.push_back(r.target->read_back());
    rendered_times.push_back(r.t);
  });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  EXPECT_EQ(replay.stats.quality_changes, result.stats.quality_changes) << "render made every decision live made";
  int equal = 0;
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    EXPECT_EQ(rendered_times[k], times[k]) << "frame " << k;
    const bool same = std::isinf(test::psnr(rendered[k], presented[k]));
    EXPECT_TRUE(same) << "frame " << k << " at t " << times[k];
    equal += same;
  }
  std::printf("replay: %d of %zu frames equal to the show\n", equal, rendered.size());

  // The decisions show in the pixels: the same log rendered at fixed quality differs from the show.
  if (result.stats.quality_changes == 0) return;
  o.quality = "fixed";
  int differ = 0;
  const app::SessionResult fixed = app::run_render(o, [&](app::FrameReport& r) {
    differ += !std::isinf(test::psnr(r.target->read_back(), presented[static_cast<std::size_t>(r.k)]));
  });
  ASSERT_EQ(fixed.exit_code, 0) << fixed.error;
  EXPECT_EQ(fixed.stats.quality_changes, 0);
  EXPECT_GT(differ, 0) << "the quality decisions changed nothing";
  std::printf("the same log at --quality fixed: %d of %zu frames differ from the show\n", differ, rendered.size());
}

INSTANTIATE_TEST_SUITE_P(Quality, LoadReplay,
                         ::testing::Values(LoadCase{"auto", "mosaic"}, LoadCase{"fixed", "mosaic"},
                                           LoadCase{"auto", "impressionist"}),
                         [](const ::testing::TestParamInfo<LoadCase>& info) {
                           return std::string(info.param.quality) + "_" + info.param.style;
                         });

// The cube took a frame: the recording has it, even with a recorder whose
// queue holds one frame and whose encoder must share the machine with a hog.
TEST(InputRecordingUnderLoad, TheInputRecorderNeverLosesAFrameTheCubeTookEvenWhenItsEncoderFallsBehind) {
  test::TempFolder dir("record_under_load");
  live::ParamSet params;
  live::declare_analysis_params(params);
  capture::InputRecorder recorder(1);
  const auto source_uri = "synth:ball?fps=100&size=640x480";
  auto source = test::open_source(source_uri, true);
  const capture::SourceInfo info = source->describe();
  ASSERT_EQ(recorder.open(dir.path() / "input.mkv", info.width, info.height, info.fps), "");
  class NoStyle final : public live::Style {
   public:
    std::string_view name() const override { return "none"; }
    std::string_view description() const override { return "reads nothing"; }
    void declare(live::ParamSet&) override {}
    live::StyleNeeds needs(const live::ParamSnapshot&) const override { return {}; }
    void ingest(const live::VideoCube&, std::int64_t, const live::ParamSnapshot&) override {}
    void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}
  } style;
  std::int64_t newest = -1, stood_in = -1;
  {
    CpuHog hog;
    live::Engine engine(std::move(source), {&style}, 0, params, {});
    engine.record_to(&recorder, 1);
    engine.start();
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (engine.cube().newest() < 100 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
    engine.stop();
    newest = engine.cube().newest();
    stood_in = engine.frames_stood_in();
    std::int64_t gap = -1;
    EXPECT_FALSE(engine.take_recording_gap(gap)) << "cube frame " << gap << " is missing from the recording";
    std::printf("recorder under load: %lld frames entered the cube, %lld of them stand-ins for the %lld dropped by capture\n",
                static_cast<long long>(newest + 1), static_cast<long long>(stood_in),
                static_cast<long long>(engine.dropped()));
    // What capture dropped the cube stands in for (its time is the source's:
    // where the recorder held the analysis past a whole cube, the time base
    // started again instead); stand-ins are not recorded.
    EXPECT_LE(stood_in, engine.dropped());
  }
  ASSERT_GE(newest, 100);
  const capture::RecorderStats stats = recorder.stats();
  EXPECT_EQ(stats.dropped, 0);
  EXPECT_EQ(stats.queued, newest + 1 - stood_in) << "every frame the cube took from the source went to the recorder";
  EXPECT_EQ(recorder.finish(), "");
}

}  // namespace
}  // namespace cubism
