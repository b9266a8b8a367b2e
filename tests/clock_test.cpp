// The time model: the live window N - L - 1 < t <= N - L under any arrival
// pattern, freeze and release, and the render mapping t = k * f_in / F.
#include <gtest/gtest.h>

#include <random>

#include "live/clock.hpp"

namespace cubism::live {
namespace {

TEST(LiveClock, WaitsUntilTheLookaheadHasFilled) {
  LiveClock clock(5, 30, 25.0);
  for (std::int64_t n = -1; n < 5; ++n) EXPECT_FALSE(clock.next(n, 0.04).has_value()) << n;
  ASSERT_TRUE(clock.next(5, 0.04).has_value());
}

// Property: for random arrival jitter, output rates and look-aheads, every
// presented t lies in (N - L - 1, N - L] and never runs backwards.
TEST(LiveClock, EveryFrameLiesInTheLatencyWindow) {
  std::mt19937 random(7);
  for (int trial = 0; trial < 50; ++trial) {
    const int lookahead = static_cast<int>(random() % 12);
    const double input_fps = 15.0 + static_cast<double>(random() % 50);
    const double output_fps = 10.0 + static_cast<double>(random() % 140);
    LiveClock clock(lookahead, 60, input_fps);
    std::uniform_real_distribution<double> jitter(0.3, 1.9);
    double input_clock = 0.0, output_clock = 0.0, previous_t = -1e9;
    std::int64_t newest = -1;
    for (int step = 0; step < 400; ++step) {
      output_clock += jitter(random) / output_fps;
      while (input_clock <= output_clock) {
        ++newest;
        input_clock += jitter(random) / input_fps;
      }
      const std::optional<double> t = clock.next(newest, jitter(random) / output_fps);
      if (!t) continue;
      const double hi = static_cast<double>(newest - lookahead);
      ASSERT_GT(*t, hi - 1.0) << "trial " << trial << " step " << step;
      ASSERT_LE(*t, hi) << "trial " << trial << " step " << step;
      ASSERT_GE(*t, previous_t);
      previous_t = *t;
    }
  }
}

TEST(LiveClock, AdvancesSmoothlyAtTheInputRate) {
  LiveClock clock(2, 10, 25.0);
  ASSERT_EQ(clock.next(10, 0.0).value(), 8.0);
  // Input arrives well ahead; t runs at 25 frames per second of output time.
  EXPECT_DOUBLE_EQ(clock.next(40, 0.02).value(), 37.0 + 1.0 / 64.0);  // pulled into the window first
  EXPECT_NEAR(clock.next(40, 0.02).value(), 37.0 + 1.0 / 64.0 + 0.5, 1e-9);
  EXPECT_EQ(clock.caught_up(), 1);
}

TEST(LiveClock, FreezeHoldsWhileTheCubeFillsAndReleaseReturnsToLive) {
  LiveClock clock(3, 20, 25.0);
  ASSERT_EQ(clock.next(13, 0.04).value(), 10.0);
  clock.set_frozen(true);
  EXPECT_EQ(clock.next(14, 0.04).value(), 10.0);
  EXPECT_EQ(clock.next(30, 0.04).value(), 10.0);
  // Held only as far back as the ring reaches: N - L - past.
  EXPECT_EQ(clock.next(40, 0.04).value(), 17.0);
  clock.set_frozen(false);
  EXPECT_EQ(clock.next(41, 0.04).value(), 38.0);
}

TEST(LiveClock, SeekingFreezesAtATimeWithinWhatAFreezeMayHold) {
  LiveClock clock(3, 20, 25.0);
  ASSERT_EQ(clock.next(30, 0.04).value(), 27.0);
  EXPECT_EQ(clock.earliest(30), 7.0);
  EXPECT_EQ(clock.latest(30), 27.0);
  clock.seek(12.5);
  EXPECT_TRUE(clock.frozen());
  EXPECT_EQ(clock.next(30, 0.04).value(), 12.5);
  EXPECT_EQ(clock.next(31, 0.04).value(), 12.5) << "held while the cube fills";
  clock.seek(11.5);
  EXPECT_EQ(clock.next(31, 0.04).value(), 11.5) << "a step back";
  clock.seek(2.0);
  EXPECT_EQ(clock.next(31, 0.04).value(), 8.0) << "no earlier than the ring holds";
  clock.seek(40.0);
  EXPECT_EQ(clock.next(31, 0.04).value(), 28.0) << "no later than live";
  clock.set_frozen(false);
  EXPECT_EQ(clock.next(32, 0.04).value(), 29.0);
}

TEST(LiveClock, AfterTheEndTimeRunsOnToTheLastFrame) {
  LiveClock clock(4, 20, 25.0);
  ASSERT_EQ(clock.next(10, 0.04).value(), 6.0);
  EXPECT_NEAR(clock.next(10, 0.04, 10).value(), 7.0, 1e-9);
  EXPECT_NEAR(clock.next(10, 0.08, 10).value(), 9.0, 1e-9);
  EXPECT_EQ(clock.next(10, 1.0, 10).value(), 10.0);
}

TEST(RenderClock, OutputFrameKShowsKTimesInputOverOutputRate) {
  const RenderClock same(25.0, 25.0, 10);
  EXPECT_EQ(same.time_of(0), 0.0);
  EXPECT_EQ(same.time_of(17), 17.0);
  const RenderClock twice(25.0, 50.0, 10);
  EXPECT_EQ(twice.time_of(17), 8.5);
  const RenderClock odd(25.0, 30.0, 3);
  EXPECT_NEAR(odd.time_of(6), 5.0, 1e-12);
  EXPECT_EQ(odd.ingest_target(odd.time_of(6), -1), 8);
}

TEST(RenderClock, IngestsExactlyUpToFloorTPlusLookaheadClampedToTheEnd) {
  const RenderClock clock(25.0, 50.0, 10);
  EXPECT_EQ(clock.ingest_target(0.0, -1), 10);
  EXPECT_EQ(clock.ingest_target(4.5, -1), 14);
  EXPECT_EQ(clock.ingest_target(4.5, 12), 12);
  const RenderClock no_lookahead(25.0, 25.0, 0);
  EXPECT_EQ(no_lookahead.ingest_target(3.0, -1), 3);
}

}  // namespace
}  // namespace cubism::live
