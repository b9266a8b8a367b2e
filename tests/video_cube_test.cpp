// The cube's ring: indexing across wrap-around, what it still holds, sampling in time.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "live/video_cube.hpp"

namespace cubism::live {
namespace {

capture::Frame solid_frame(std::int64_t index, std::uint8_t level) {
  auto pixels = std::make_shared<capture::PixelBuffer>();
  pixels->resize(4, 3);
  std::fill(pixels->rgb.begin(), pixels->rgb.end(), level);
  capture::Frame frame;
  frame.index = index;
  frame.width = 4;
  frame.height = 3;
  frame.pixels = pixels;
  return frame;
}

void store(VideoCube& cube, std::int64_t n, std::uint8_t level) {
  cube.prepare(n, solid_frame(n, level));
  cube.publish(n);
}

TEST(VideoCube, CapacityIsPastPlusOnePlusLookahead) {
  VideoCube cube(6, 3);
  EXPECT_EQ(cube.capacity(), 10);
  EXPECT_EQ(cube.newest(), -1);
  EXPECT_EQ(cube.oldest(), -1);
  EXPECT_FALSE(cube.frame(0).valid());
}

TEST(VideoCube, RingIndexingAcrossWrapAround) {
  VideoCube cube(4, 2);  // 7 slots
  for (std::int64_t n = 0; n < 40; ++n) {
    store(cube, n, static_cast<std::uint8_t>(n * 5));
    EXPECT_EQ(cube.newest(), n);
    EXPECT_EQ(cube.oldest(), std::max<std::int64_t>(0, n - 6));
    // Every frame the ring holds reads back as itself; the one just overwritten does not.
    for (std::int64_t m = cube.oldest(); m <= n; ++m) {
      const capture::Frame frame = cube.frame(m);
      ASSERT_TRUE(frame.valid()) << "n=" << n << " m=" << m;
      EXPECT_EQ(frame.pixels->rgb[0], static_cast<std::uint8_t>(m * 5));
      EXPECT_EQ(cube.ring_index(m), m % 7);
      EXPECT_TRUE(cube.holds(m));
    }
    if (n >= 7) {
      EXPECT_FALSE(cube.frame(n - 7).valid());
      EXPECT_FALSE(cube.holds(n - 7));
    }
    EXPECT_FALSE(cube.frame(n + 1).valid());
  }
}

TEST(VideoCube, SamplingIsLinearInTimeAndClampedToTheRing) {
  VideoCube cube(3, 0);
  store(cube, 0, 10);
  store(cube, 1, 50);
  store(cube, 2, 90);
  EXPECT_FLOAT_EQ(cube.sample(1.0f, 1.0f, 0.25).r, 20.0f);
  EXPECT_FLOAT_EQ(cube.sample(1.0f, 1.0f, 1.5).g, 70.0f);
  EXPECT_FLOAT_EQ(cube.sample(1.0f, 1.0f, 7.0).b, 90.0f);   // after the newest
  EXPECT_FLOAT_EQ(cube.sample(1.0f, 1.0f, -3.0).b, 10.0f);  // before the oldest
}

TEST(VideoCube, SamplingIsBilinearInSpace) {
  VideoCube cube(0, 0);
  auto pixels = std::make_shared<capture::PixelBuffer>();
  pixels->resize(2, 2);
  const std::uint8_t levels[4] = {0, 100, 200, 40};
  for (int i = 0; i < 4; ++i) std::fill_n(pixels->rgb.begin() + i * 3, 3, levels[i]);
  capture::Frame frame;
  frame.index = 0;
  frame.width = frame.height = 2;
  frame.pixels = pixels;
  cube.prepare(0, frame);
  cube.publish(0);
  EXPECT_FLOAT_EQ(cube.sample(0.5f, 0.5f, 0.0).r, 85.0f);
  EXPECT_FLOAT_EQ(cube.sample(1.0f, 0.5f, 0.0).r, 70.0f);
}

TEST(VideoCube, AHoldIsNeverGivenOnTheSlotBeingRewritten) {
  VideoCube cube(2, 0);  // 3 slots
  for (std::int64_t n = 0; n < 5; ++n) store(cube, n, 0);  // holds 2..4
  cube.prepare(5, solid_frame(5, 0));  // rewrites frame 2's slot, not yet published
  {
    const VideoCube::AnalysisHold held = cube.hold_analysis(2);
    ASSERT_NE(held.analysis(), nullptr);
    EXPECT_EQ(held.index(), 3);
  }
  {
    const VideoCube::AnalysisHold held = cube.hold_analysis(4);
    EXPECT_EQ(held.index(), 4);
    EXPECT_EQ(held.analysis(), &cube.analysis(4));
  }
  cube.publish(5);
  EXPECT_EQ(cube.hold_analysis(-3).index(), 3);  // clamped to the frames held
  EXPECT_EQ(cube.hold_analysis(99).index(), 5);

  VideoCube single(0, 0);  // the only slot is the one being rewritten: nothing to hold
  store(single, 0, 0);
  single.prepare(1, solid_frame(1, 0));
  EXPECT_EQ(single.hold_analysis(0).analysis(), nullptr);
  single.publish(1);
  EXPECT_EQ(single.hold_analysis(0).index(), 1);
  EXPECT_EQ(VideoCube(1, 1).hold_analysis(0).analysis(), nullptr);  // before any frame
}

TEST(VideoCube, PrepareWaitsWhileTheSlotItReusesIsHeld) {
  VideoCube cube(2, 0);  // 3 slots
  for (std::int64_t n = 0; n < 3; ++n) {
    cube.prepare(n, solid_frame(n, 0)).analysis.width = 7;
    cube.publish(n);
  }
  std::atomic<bool> rewritten{false};
  std::thread analysis;
  bool rewritten_while_held = false;
  {
    const VideoCube::AnalysisHold held = cube.hold_analysis(0);
    ASSERT_EQ(held.index(), 0);
    analysis = std::thread([&] {
      cube.prepare(3, solid_frame(3, 0)).analysis.width = 99;  // frame 0's slot
      cube.publish(3);
      rewritten = true;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_EQ(held.analysis()->width, 7);  // read while the analysis thread waits
    rewritten_while_held = rewritten;
  }
  analysis.join();
  // Unless a loaded machine kept this thread away past the wait's bound.
  if (cube.hold_timeouts() == 0) {
    EXPECT_FALSE(rewritten_while_held);
  }
  EXPECT_LE(cube.hold_waits(), 1);
  EXPECT_EQ(cube.analysis(3).width, 99);
}

}  // namespace
}  // namespace cubism::live
