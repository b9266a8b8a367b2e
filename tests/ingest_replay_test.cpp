// An `ingest` parameter (docs/architecture.md, "Time"): a change stamped t reaches
// the frames ingested after it was applied, that is the frames after t + L,
// in live and in a replay alike; frames already grown keep what they grew with.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <mutex>
#include <thread>

#include "app/controls.hpp"
#include "capture/frame_source.hpp"
#include "live/clock.hpp"
#include "live/engine.hpp"
#include "live/style.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;

// Remembers, per ingested frame, the value of its one ingest-time parameter.
class ProbeStyle final : public live::Style {
 public:
  std::string_view name() const override { return "probe"; }
  std::string_view description() const override { return "records what ingest saw"; }
  void declare(live::ParamSet& params) override {
    level_ = params.add_real("probe.level", 0.0, 10.0, 1.0, "", "read when a frame is ingested", live::ReadAt::ingest);
  }
  live::StyleNeeds needs(const live::ParamSnapshot&) const override { return {}; }
  void ingest(const live::VideoCube&, std::int64_t n, const live::ParamSnapshot& params) override {
    std::lock_guard lock(mutex_);
    if (seen_.size() <= static_cast<std::size_t>(n)) seen_.resize(static_cast<std::size_t>(n) + 1, -1.0);
    seen_[static_cast<std::size_t>(n)] = params[level_];
  }
  void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}
  std::vector<double> seen() {
    std::lock_guard lock(mutex_);
    return seen_;
  }

 private:
  live::ParamId level_ = -1;
  std::mutex mutex_;
  std::vector<double> seen_;
};

constexpr int kLookahead = 5;

// The render loop's order, as run_render does it: ingest up to t + L, then
// apply the controls stamped <= t and publish them to the ingest side.
std::vector<double> render_with(const std::filesystem::path& log, int frames) {
  live::ParamSet params;
  ProbeStyle probe;
  probe.declare(params);
  app::Controls controls(params);
  EXPECT_EQ(controls.replay(log), "");
  live::EngineOptions options;
  options.lookahead = kLookahead;
  live::Engine engine(test::open_source("synth:ball", false), {&probe}, 0, params, options);
  const live::RenderClock clock(25.0, 25.0, kLookahead);
  live::ParamSnapshot snapshot;
  for (int k = 0; k < frames; ++k) {
    const double t = clock.time_of(k);
    engine.step_until(clock.ingest_target(t, engine.last_frame()));
    controls.before_slice(t, static_cast<std::int64_t>(t * 40e6));
    params.apply_posted();
    params.snapshot(snapshot);
    engine.publish_params(snapshot);
  }
  return probe.seen();
}

TEST(IngestParameter, AReplayedChangeReachesTheFramesIngestedAfterIt) {
  test::TempFolder folder("ingest");
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  std::ofstream(log) << "{\"t\": 10.0, \"source\": \"param\", \"name\": \"probe.level\", \"value\": 7.0}\n";
  const std::vector<double> seen = render_with(log, 30);
  ASSERT_GE(seen.size(), 30u);
  for (std::size_t n = 0; n < seen.size(); ++n) {
    const double expected = n <= 10 + kLookahead ? 1.0 : 7.0;
    EXPECT_EQ(seen[n], expected) << "frame " << n << " (the change is applied at t = 10, when "
                                 << 10 + kLookahead << " is the newest frame ingested)";
  }
  EXPECT_EQ(render_with(log, 30), seen) << "the same log renders the same";
}

TEST(IngestParameter, LiveAChangeReachesOnlyFramesIngestedAfterItWasPublished) {
  live::ParamSet params;
  ProbeStyle probe;
  probe.declare(params);
  live::Engine engine(test::open_source("synth:ball", true), {&probe}, 0, params, {});
  engine.start();
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (engine.cube().newest() < 5 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(2ms);
  params.set(*params.find("probe.level"), 3.0);
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  const std::int64_t newest_when_published = engine.cube().newest();
  engine.publish_params(snapshot);
  while (engine.cube().newest() < newest_when_published + 5 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(2ms);
  engine.stop();
  const std::vector<double> seen = probe.seen();
  ASSERT_GT(seen.size(), static_cast<std::size_t>(newest_when_published + 2));
  for (std::int64_t n = 0; n <= newest_when_published; ++n)
    EXPECT_EQ(seen[static_cast<std::size_t>(n)], 1.0) << "frame " << n << " was grown before the change";
  // At most the frame being ingested while it was published still saw the old value.
  EXPECT_EQ(seen.back(), 3.0);
  for (std::size_t n = static_cast<std::size_t>(newest_when_published) + 2; n < seen.size(); ++n)
    EXPECT_EQ(seen[n], 3.0) << "frame " << n;
}

}  // namespace
}  // namespace cubism
