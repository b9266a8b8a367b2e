// Adaptive quality (live/quality.hpp): the controller steps down fast and
// up slowly, deterministically in its measurements; the engine analyses
// each frame at the level a log gives it; the control log carries the
// decisions and the frames missing from a recording; and render stands the
// frame before in for a frame the recording lacks; from kFewerSolidsLevel
// on the styles seed fewer new solids, the same ones in every replay.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>
#include <vector>

#include "controllers/control_log.hpp"
#include "live/engine.hpp"
#include "live/quality.hpp"
#include "live/style.hpp"
#include "live/styles/impressionist.hpp"
#include "live/styles/voronoi.hpp"
#include "style_run.hpp"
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

TEST(QualityLevels, NewSolidsAreWholeBelowTheFewerSolidsLevelAndHalvedAtEachLevelFromIt) {
  EXPECT_EQ(live::new_solid_share(0), 1.0);
  for (int level = 1; level < live::kFewerSolidsLevel; ++level) EXPECT_EQ(live::new_solid_share(level), 1.0) << level;
  EXPECT_EQ(live::new_solid_share(live::kFewerSolidsLevel), 0.5);
  for (int level = live::kFewerSolidsLevel + 1; level < live::kQualityLevels; ++level)
    EXPECT_EQ(live::new_solid_share(level), 0.5 * live::new_solid_share(level - 1)) << level;
  EXPECT_EQ(live::new_solid_share(-4), 1.0) << "out of range: the nearest level";
  EXPECT_EQ(live::new_solid_share(99), live::new_solid_share(live::kQualityLevels - 1));
}

// A style on a render's engine whose frames from `decisions`' frames on are
// analysed at the levels they give (as a replay of a live run's log).
template <typename StyleType>
struct QualityRun : test::StyleRun<StyleType> {
  QualityRun(const std::string& uri, const std::vector<live::QualityDecision>& decisions,
             const std::vector<std::string>& sets = {})
      : test::StyleRun<StyleType>(uri, sets, 10, 20) {
    if (!decisions.empty()) this->engine->follow_quality(decisions);
  }
};

using Painter = QualityRun<live::ImpressionistStyle>;
using Diamonds = QualityRun<live::VoronoiStyle>;
constexpr const char* kBall = "synth:ball?size=320x240&frames=40";

void expect_same_strokes(const std::vector<live::Stroke>& a, const std::vector<live::Stroke>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].id, b[i].id) << i;
    ASSERT_EQ(a[i].first, b[i].first) << i;
    ASSERT_EQ(a[i].samples.size(), b[i].samples.size()) << i;
    for (std::size_t k = 0; k < a[i].samples.size(); ++k) {
      ASSERT_EQ(a[i].samples[k].position, b[i].samples[k].position) << i << " " << k;
      ASSERT_EQ(a[i].samples[k].colour, b[i].samples[k].colour) << i << " " << k;
    }
  }
}

void expect_same_seeds(const std::vector<live::VoronoiSeed>& a, const std::vector<live::VoronoiSeed>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].id, b[i].id) << i;
    ASSERT_EQ(a[i].position, b[i].position) << i;
    ASSERT_EQ(a[i].time, b[i].time) << i;
    ASSERT_EQ(a[i].colour, b[i].colour) << i;
  }
}

// Frame 0 is bare: every seeding cell gets a stroke, so its strokes count the cells.
std::vector<live::Stroke> first_frame_strokes(int level) {
  Painter painter(kBall, {{0, level}});
  painter.engine->step_until(0);
  return painter.style.strokes();
}

TEST(FewerSolids, ImpressionistSeedsAboutTheLevelsShareOfNewStrokesTheSameEveryTime) {
  const std::vector<live::Stroke> full = first_frame_strokes(0), flow_only = first_frame_strokes(1);
  const std::vector<live::Stroke> fewer = first_frame_strokes(live::kFewerSolidsLevel);
  const std::vector<live::Stroke> fewest = first_frame_strokes(live::kQualityLevels - 1);
  ASSERT_GT(full.size(), 300u);
  expect_same_strokes(flow_only, full);  // below kFewerSolidsLevel: only the flow is cheaper
  for (const auto* strokes : {&fewer, &fewest}) {
    const int level = strokes == &fewer ? live::kFewerSolidsLevel : live::kQualityLevels - 1;
    const double share = static_cast<double>(strokes->size()) / static_cast<double>(full.size());
    EXPECT_GT(share, 0.75 * live::new_solid_share(level)) << "level " << level;
    EXPECT_LT(share, 1.25 * live::new_solid_share(level)) << "level " << level;
  }
  expect_same_strokes(first_frame_strokes(live::kFewerSolidsLevel), fewer);
  // Over a run too: fewer strokes are born at the level than at level 1 (whose flow is as cheap).
  auto born = [](int level) {
    Painter painter(kBall, {{0, level}});
    painter.engine->step_until(30);
    std::uint64_t newest = 0;
    for (const live::Stroke& s : painter.style.strokes()) newest = std::max(newest, s.id);
    return static_cast<double>(newest + 1);
  };
  EXPECT_LT(born(live::kFewerSolidsLevel), 0.8 * born(1));
}

TEST(FewerSolids, VoronoiSeedsTheLevelsShareOfAFramesSeedsAndALevelReseedsNothingBefore) {
  // Frames 0-9 at level 0, 10-19 at kFewerSolidsLevel, 20 on at the last level.
  const std::vector<live::QualityDecision> decisions = {{10, live::kFewerSolidsLevel}, {20, live::kQualityLevels - 1}};
  Diamonds followed("synth:halves?size=320x240&frames=40", decisions, {"voronoi.seeds=16"});
  Diamonds plain("synth:halves?size=320x240&frames=40", {}, {"voronoi.seeds=16"});
  followed.engine->step_until(30);
  plain.engine->step_until(30);
  for (std::int64_t f = 0; f <= 30; ++f) {
    const std::size_t expected = f < 10 ? 16u : f < 20 ? 8u : 4u;
    EXPECT_EQ(followed.style.seeds(f, f).size(), expected) << "frame " << f;
  }
  // The frames before the first step down are seeded exactly as without one.
  expect_same_seeds(followed.style.seeds(0, 9), plain.style.seeds(0, 9));
  Diamonds flow_only("synth:halves?size=320x240&frames=40", {{0, 1}}, {"voronoi.seeds=16"});
  flow_only.engine->step_until(0);
  expect_same_seeds(flow_only.style.seeds(0, 0), plain.style.seeds(0, 0));
}

TEST(FewerSolids, ARenderFollowingLoggedLevelsEqualsItselfTwice) {
  const std::vector<live::QualityDecision> decisions = {
      {5, 1}, {9, live::kFewerSolidsLevel}, {14, live::kQualityLevels - 1}, {22, 1}, {27, 0}};
  auto paint = [&](const std::vector<live::QualityDecision>& levels) {
    Painter painter(kBall, levels);
    painter.engine->step_until(32);
    return painter.style.strokes();
  };
  const std::vector<live::Stroke> once = paint(decisions);
  expect_same_strokes(paint(decisions), once);
  EXPECT_NE(paint({}).size(), once.size()) << "the levels change what is seeded";

  auto seed = [&](const std::vector<live::QualityDecision>& levels) {
    Diamonds diamonds(kBall, levels, {"voronoi.follow_flow=0.5"});
    diamonds.engine->step_until(32);
    return diamonds.style.seeds(0, 32);
  };
  const std::vector<live::VoronoiSeed> seeds = seed(decisions);
  expect_same_seeds(seed(decisions), seeds);
  EXPECT_NE(seed({}).size(), seeds.size());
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
