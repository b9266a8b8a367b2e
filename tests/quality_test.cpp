// Adaptive quality (live/quality.hpp): the controller steps down fast and
// up slowly, deterministically in its measurements; the engine analyses
// each frame at the level a log gives it; the control log carries the
// decisions and the frames missing from a recording; and render stands the
// frame before in for a frame the recording lacks.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <mutex>
#include <vector>

#include "controllers/control_log.hpp"
#include "live/engine.hpp"
#include "live/quality.hpp"
#include "live/style.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using live::QualityController;

std::vector<int> levels_for(const std::vector<double>& lateness) {
  QualityController controller;
  std::vector<int> levels;
  for (const double l : lateness) levels.push_back(controller.observe(l));
  return levels;
}

TEST(QualityController, FarBehindStepsDownAtOnceThenSettlesBeforeTheNextStep) {
  // Far behind every frame: a step at once, then one every kSettleFrames.
  const std::vector<int> levels = levels_for(std::vector<double>(12, 2.0));
  const std::vector<int> expected = {1, 1, 1, 2, 2, 2, 3, 3, 3, 3, 3, 3};
  EXPECT_EQ(levels, expected);
}

TEST(QualityController, BehindTwiceInARowStepsDownOnceNotOnASingleLateFrame) {
  QualityController controller;
  EXPECT_EQ(controller.observe(0.9), 0) << "one late frame is not a trend";
  EXPECT_EQ(controller.observe(0.3), 0);
  EXPECT_EQ(controller.observe(0.9), 0);
  EXPECT_EQ(controller.observe(0.9), 1) << "two in a row: a step down";
  EXPECT_EQ(controller.changes(), 1);
}

TEST(QualityController, ComesBackOneStepAfterALongRunAtEase) {
  QualityController controller;
  controller.observe(2.0);
  controller.observe(2.0);
  controller.observe(2.0);
  ASSERT_EQ(controller.observe(2.0), 2);
  int frames = 0;
  while (controller.observe(0.2) == 2) ASSERT_LE(++frames, 1000);
  EXPECT_EQ(frames + 1, QualityController::kEaseFrames) << "up only after kEaseFrames at ease";
  EXPECT_EQ(controller.level(), 1);
  // A frame neither at ease nor behind starts the run over.
  for (int i = 0; i < QualityController::kEaseFrames - 1; ++i) ASSERT_EQ(controller.observe(0.2), 1);
  EXPECT_EQ(controller.observe(0.6), 1);
  for (int i = 0; i < QualityController::kEaseFrames - 1; ++i) ASSERT_EQ(controller.observe(0.2), 1) << i;
  EXPECT_EQ(controller.observe(0.2), 0);
  EXPECT_EQ(controller.changes(), 4);
}

TEST(QualityController, NaNAndNegativeCountAsOnTimeAndTheSameMeasurementsGiveTheSameLevels) {
  EXPECT_EQ(levels_for({NAN, -5.0, NAN, -1.0}), (std::vector<int>{0, 0, 0, 0}));
  std::vector<double> lateness;
  for (int i = 0; i < 500; ++i) lateness.push_back(0.5 + 0.9 * std::sin(i * 0.37) * std::sin(i * 0.011));
  const std::vector<int> once = levels_for(lateness), again = levels_for(lateness);
  EXPECT_EQ(once, again);
  int changes = 0;
  for (std::size_t i = 1; i < once.size(); ++i) {
    EXPECT_LE(std::abs(once[i] - once[i - 1]), 1) << "one step at a time";
    changes += once[i] != once[i - 1];
  }
  EXPECT_GT(changes, 1);
}

TEST(QualityLevels, EachLevelCostsNoMoreThanTheOneBelowAndKeepsTheAnalysisSize) {
  live::AnalysisSettings full;
  full.flow_preset = 2;
  live::AnalysisSettings previous = full;
  for (int level = 1; level < live::kQualityLevels; ++level) {
    const live::AnalysisSettings s = live::at_quality(full, level);
    EXPECT_EQ(s.height, full.height) << "the summed-area tables keep their size";
    EXPECT_EQ(s.flow_preset, 0);
    EXPECT_LE(s.flow_height, previous.flow_height);
    EXPECT_GE(s.flow_height, 60);
    EXPECT_LE(s.lowpass_radius, previous.lowpass_radius);
    previous = s;
  }
  EXPECT_LT(live::at_quality(full, 1).flow_height, full.flow_height);
  EXPECT_EQ(live::at_quality(full, 0).flow_height, full.flow_height);
  EXPECT_EQ(live::at_quality(full, 0).flow_preset, 2);
  EXPECT_EQ(live::at_quality(full, 99).flow_height, live::at_quality(full, live::kQualityLevels - 1).flow_height);
}

// Records, per ingested frame, the engine's quality level and the source index of the frame in its slot.
class ProbeStyle final : public live::Style {
 public:
  explicit ProbeStyle(const live::Engine* const* engine) : engine_(engine) {}
  std::string_view name() const override { return "probe"; }
  std::string_view description() const override { return "records what ingest saw"; }
  void declare(live::ParamSet&) override {}
  live::StyleNeeds needs(const live::ParamSnapshot&) const override {
    live::StyleNeeds needs;
    needs.analysis.flow_forward = true;
    return needs;
  }
  void ingest(const live::VideoCube& cube, std::int64_t n, const live::ParamSnapshot&) override {
    std::lock_guard lock(mutex_);
    levels.resize(static_cast<std::size_t>(n) + 1, -1);
    sources.resize(static_cast<std::size_t>(n) + 1, -1);
    levels[static_cast<std::size_t>(n)] = (*engine_)->quality_level();
    sources[static_cast<std::size_t>(n)] = cube.slot(n).frame.index;
  }
  void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}
  std::vector<int> levels;
  std::vector<std::int64_t> sources;

 private:
  const live::Engine* const* engine_;
  std::mutex mutex_;
};

TEST(QualityFollowed, RenderAnalysesEachFrameAtTheLevelTheLogGivesIt) {
  live::ParamSet params;
  live::declare_analysis_params(params);
  const live::Engine* engine_ptr = nullptr;
  ProbeStyle probe(&engine_ptr);
  live::Engine engine(test::open_source("synth:ball?frames=30&size=64x48", false), {&probe}, 0, params, {});
  engine_ptr = &engine;
  engine.follow_quality({{10, 2}, {14, 3}, {20, 1}, {25, 0}});
  engine.step_until(29);
  ASSERT_EQ(probe.levels.size(), 30u);
  for (std::size_t n = 0; n < 30; ++n) {
    const int expected = n < 10 ? 0 : n < 14 ? 2 : n < 20 ? 3 : n < 25 ? 1 : 0;
    EXPECT_EQ(probe.levels[n], expected) << "frame " << n;
  }
  EXPECT_EQ(engine.quality_changes(), 4);
}

TEST(RecordingGaps, AFrameMissingFromTheRecordingIsStoodInForAndTheLaterFramesKeepTheirPlace) {
  live::ParamSet params;
  live::declare_analysis_params(params);
  const live::Engine* engine_ptr = nullptr;
  ProbeStyle probe(&engine_ptr);
  // The recording of a show whose cube frames 5 and 9 the recorder lost: it
  // holds the show's frames 0-4, 6-8, 10-... as its frames 0, 1, 2, ...
  live::Engine engine(test::open_source("synth:ball?frames=20&size=64x48", false), {&probe}, 0, params, {});
  engine_ptr = &engine;
  engine.fill_recording_gaps({9, 5});
  engine.step_until(15);
  ASSERT_GE(probe.sources.size(), 16u);
  const std::vector<std::int64_t> expected = {0, 1, 2, 3, 4, 4, 5, 6, 7, 7, 8, 9, 10, 11, 12, 13};
  for (std::size_t n = 0; n < expected.size(); ++n)
    EXPECT_EQ(probe.sources[n], expected[n]) << "cube frame " << n << " shows the recording's frame";
  EXPECT_EQ(engine.recording_gaps_filled(), 2);
}

TEST(ControlLog, QualityAndRecordingLinesAreWrittenAndReadBack) {
  test::TempFolder folder("quality_log");
  const auto path = folder.path() / "controls.jsonl";
  {
    controllers::ControlLogWriter writer;
    ASSERT_EQ(writer.open(path), "");
    EXPECT_EQ(writer.quality(3.0, 14, 1), 1);
    EXPECT_EQ(writer.recording_gap(3.5, 20), 2);
    EXPECT_EQ(writer.quality(4.0, 30, 0), 3);
    writer.frame(4.0);
  }
  live::ParamSet params;
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(path, params, events), "");
  const controllers::ControlReplay replay(std::move(events));
  ASSERT_EQ(replay.quality_decisions().size(), 2u);
  EXPECT_EQ(replay.quality_decisions()[0].frame, 14);
  EXPECT_EQ(replay.quality_decisions()[0].level, 1);
  EXPECT_EQ(replay.quality_decisions()[1].frame, 30);
  EXPECT_EQ(replay.quality_decisions()[1].level, 0);
  EXPECT_EQ(replay.recording_gaps(), std::vector<std::int64_t>{20});
  EXPECT_EQ(replay.frame_times().size(), 1u);
}

TEST(ControlLog, AQualityLineOutOfRangeIsOneLineNamingIt) {
  test::TempFolder folder("quality_bad");
  live::ParamSet params;
  std::vector<controllers::LoggedEvent> events;
  for (const std::string line : {R"({"t": 1.0, "source": "quality", "frame": 3, "level": 9})",
                                 R"({"t": 1.0, "source": "quality", "frame": -3, "level": 1})",
                                 R"({"t": 1.0, "source": "quality", "frame": 3.5, "level": 1})",
                                 R"({"t": 1.0, "source": "quality", "level": 1})",
                                 R"({"t": 1.0, "source": "recording", "missing": "x"})"}) {
    const auto path = folder.path() / "bad.jsonl";
    std::ofstream(path) << line << "\n";
    const std::string error = controllers::read_control_log(path, params, events);
    EXPECT_NE(error.find("bad.jsonl:1: missing"), std::string::npos) << line << " -> " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos);
    EXPECT_TRUE(events.empty());
  }
}

}  // namespace
}  // namespace cubism
