// The cube's ring: indexing across wrap-around, what it still holds, sampling in time.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace cubism::live
