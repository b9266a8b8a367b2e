// Analysis of the cube: the 3D summed-area ring against brute force, optical
// flow on a known translation (at the analysis size and at half of it, one
// direction or both), orientation on straight edges, the gradient against a
// brute-force Sobel, importance blends, sub-pixel sampling, and what each
// style's needs switch on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <deque>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "app/session.hpp"
#include "capture/frame.hpp"
#include "render/render_target.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/style.hpp"
#include "live/summed_area_ring.hpp"
#include "live/video_cube.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

capture::Frame frame_of(const cv::Mat& rgb, std::int64_t index = 0) {
  auto pixels = std::make_shared<capture::PixelBuffer>();
  pixels->resize(rgb.cols, rgb.rows);
  cv::Mat(rgb.rows, rgb.cols, CV_8UC3, pixels->rgb.data()) = rgb.clone();
  rgb.copyTo(cv::Mat(rgb.rows, rgb.cols, CV_8UC3, pixels->rgb.data()));
  capture::Frame frame;
  frame.index = index;
  frame.width = rgb.cols;
  frame.height = rgb.rows;
  frame.pixels = std::move(pixels);
  return frame;
}

// Smooth random texture, larger than a frame, so shifted crops stay inside it.
cv::Mat texture(int width, int height, std::uint64_t seed) {
  cv::Mat noise(height, width, CV_32FC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  cv::Mat out;
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  noise.convertTo(out, CV_8UC3);
  return out;
}

// The texture shifted by (dx, dy) pixels, sub-pixel, cropped to w x h.
cv::Mat shifted(const cv::Mat& source, float dx, float dy, int w, int h) {
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx + 20, 0, 1, dy + 20);
  cv::Mat out;
  cv::warpAffine(source, out, m, source.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  return out(cv::Rect(20, 20, w, h)).clone();
}

live::AnalysisSettings settings_at(int height) {
  live::AnalysisSettings s;
  s.height = height;
  return s;
}

// Both cells: 64-bit with values over the whole 32-bit range, 32-bit with
// 8-bit values (colour), whose window sums fit.
template <typename Ring>
void check_against_brute_force(std::uint32_t value_mask) {
  constexpr int W = 13, H = 7, C = 2, F = 9;
  Ring ring(W, H, C, F);
  std::mt19937_64 random(7);
  std::deque<std::vector<std::uint32_t>> window;
  std::vector<std::uint32_t> frame(W * H * C);
  std::int64_t checked = 0;
  for (std::int64_t n = 100; n < 3100; ++n) {
    for (auto& v : frame) v = static_cast<std::uint32_t>(random()) & value_mask;
    ring.push(n, frame);
    window.push_back(frame);
    if (window.size() > F) window.pop_front();
    ASSERT_EQ(ring.newest(), n);
    ASSERT_EQ(ring.oldest(), std::max<std::int64_t>(100, n - F + 1));
    if (n % 7 != 0 && n > 3090) continue;
    for (int k = 0; k < 20; ++k) {
      int x0 = static_cast<int>(random() % (W + 1)), x1 = static_cast<int>(random() % (W + 1));
      int y0 = static_cast<int>(random() % (H + 1)), y1 = static_cast<int>(random() % (H + 1));
      if (x0 > x1) std::swap(x0, x1);
      if (y0 > y1) std::swap(y0, y1);
      const std::int64_t span = static_cast<std::int64_t>(window.size());
      std::int64_t t0 = n - static_cast<std::int64_t>(random() % span), t1 = n - static_cast<std::int64_t>(random() % span);
      if (t0 > t1) std::swap(t0, t1);
      const int c = static_cast<int>(random() % C);
      std::uint64_t expected = 0;
      for (std::int64_t t = t0; t <= t1; ++t) {
        const auto& f = window[static_cast<std::size_t>(t - (n - span + 1))];
        for (int y = y0; y < y1; ++y)
          for (int x = x0; x < x1; ++x) expected += f[(static_cast<std::size_t>(y) * W + x) * C + c];
      }
      ASSERT_EQ(ring.box_sum(c, x0, x1, y0, y1, t0, t1), expected)
          << "frame " << n << " box x " << x0 << ".." << x1 << " y " << y0 << ".." << y1 << " t " << t0 << ".." << t1;
      ++checked;
    }
  }
  EXPECT_GT(checked, 8000);
  // Outside the window: clamped to what it holds.
  EXPECT_EQ(ring.box_sum(0, 0, W, 0, H, 0, 3099), ring.box_sum(0, 0, W, 0, H, 3100 - F, 3099));
}

TEST(SummedAreaRing, BoxSumsEqualBruteForceAfterThousandsOfFrames) {
  check_against_brute_force<live::SummedAreaRing>(0xFFFFFFFFu);
  check_against_brute_force<live::SummedAreaRing32>(0xFFu);
}

TEST(OpticalFlow, RecoversASubPixelTranslationAndMasksTheDisoccludedBorder) {
  constexpr int W = 320, H = 240;
  const cv::Mat source = texture(W + 60, H + 60, 3);
  const float dx = 1.3f, dy = -0.7f;  // content moves this much a frame
  live::FrameAnalyser analyser;
  std::array<live::FrameAnalysis, 2> a;
  std::vector<std::uint32_t> sums;
  live::AnalysisNeeds needs;
  needs.flow_forward = needs.flow_backward = needs.flow_valid = true;
  for (int n = 0; n < 4; ++n) {
    // Frame n shows the texture moved by n * (dx, dy): a point at p is at p + (dx, dy) next frame.
    const capture::Frame f = frame_of(shifted(source, dx * n, dy * n, W, H), n);
    analyser.analyse(f, needs, settings_at(H), n > 0 ? &a[(n + 1) % 2] : nullptr, a[n % 2], sums);
  }
  const live::FrameAnalysis& last = a[1];
  ASSERT_EQ(last.width, W);
  double forward_error = 0, backward_error = 0;
  int count = 0, valid_inside = 0;
  for (int y = 16; y < H - 16; ++y)
    for (int x = 16; x < W - 16; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      forward_error += std::hypot(last.flow_forward[i].x - dx, last.flow_forward[i].y - dy);
      backward_error += std::hypot(last.flow_backward[i].x + dx, last.flow_backward[i].y + dy);
      valid_inside += last.flow_valid[i];
      ++count;
    }
  EXPECT_LT(forward_error / count, 0.25) << "mean forward error, px";
  EXPECT_LT(backward_error / count, 0.25) << "mean backward error, px";
  EXPECT_GT(valid_inside, 0.95 * count) << "consistent where nothing is hidden";
  // Content moves right by 1.3 px: frame n-1's last column lands outside frame n.
  int flagged = 0;
  for (int y = 16; y < H - 16; ++y) flagged += last.flow_valid[static_cast<std::size_t>(y) * W + (W - 1)] == 0;
  EXPECT_EQ(flagged, H - 32) << "the column that leaves the frame is flagged";
}

// Above analysis.flow_height rows the flow runs on the next pyramid level of
// the luma, seeded with the previous pair's flow kept at that size, and is
// scaled up: the translation is still found, both ways, in analysis pixels.
TEST(OpticalFlow, AtHalfTheAnalysisSizeRecoversTheTranslationInAnalysisPixels) {
  constexpr int W = 640, H = 480;
  const cv::Mat source = texture(W + 60, H + 60, 5);
  const float dx = 2.6f, dy = -1.4f;
  live::FrameAnalyser analyser;
  std::array<live::FrameAnalysis, 2> a;
  std::vector<std::uint32_t> sums;
  live::AnalysisNeeds needs;
  needs.flow_valid = true;  // the mask: both directions with it
  live::AnalysisSettings settings = settings_at(H);
  settings.flow_height = 240;
  for (int n = 0; n < 4; ++n) {
    const capture::Frame f = frame_of(shifted(source, dx * n, dy * n, W, H), n);
    analyser.analyse(f, needs, settings, n > 0 ? &a[(n + 1) % 2] : nullptr, a[n % 2], sums);
  }
  const live::FrameAnalysis& last = a[1];
  ASSERT_EQ(last.width, W);
  EXPECT_TRUE(last.computed.flow_forward && last.computed.flow_backward) << "the mask computes both directions";
  double forward_error = 0, backward_error = 0;
  int count = 0, valid_inside = 0;
  for (int y = 32; y < H - 32; ++y)
    for (int x = 32; x < W - 32; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      forward_error += std::hypot(last.flow_forward[i].x - dx, last.flow_forward[i].y - dy);
      backward_error += std::hypot(last.flow_backward[i].x + dx, last.flow_backward[i].y + dy);
      valid_inside += last.flow_valid[i];
      ++count;
    }
  EXPECT_LT(forward_error / count, 0.3) << "mean forward error, analysis px";
  EXPECT_LT(backward_error / count, 0.3) << "mean backward error, analysis px";
  EXPECT_GT(valid_inside, 0.95 * count);
}

// A style that reads only the forward flow gets no backward flow and no
// mask: one DIS pass a frame, the other fields not even allocated.
TEST(OpticalFlow, ForwardOnlyComputesNoBackwardFlowAndNoMask) {
  constexpr int W = 320, H = 240;
  const cv::Mat source = texture(W + 60, H + 60, 4);
  live::FrameAnalyser analyser;
  std::array<live::FrameAnalysis, 2> a;
  std::vector<std::uint32_t> sums;
  live::AnalysisNeeds needs;
  needs.flow_forward = true;
  for (int n = 0; n < 3; ++n)
    analyser.analyse(frame_of(shifted(source, 1.5f * n, 0.5f * n, W, H), n), needs, settings_at(H),
                     n > 0 ? &a[(n + 1) % 2] : nullptr, a[n % 2], sums);
  const live::FrameAnalysis& last = a[0];
  EXPECT_TRUE(last.computed.flow_forward);
  EXPECT_FALSE(last.computed.flow_backward);
  EXPECT_FALSE(last.computed.flow_valid);
  EXPECT_TRUE(last.flow_backward.empty()) << "not even allocated";
  EXPECT_TRUE(last.flow_valid.empty());
  const glm::vec2 middle = last.flow_forward[static_cast<std::size_t>(H / 2) * W + W / 2];
  EXPECT_NEAR(middle.x, 1.5f, 0.25f);
  EXPECT_NEAR(middle.y, 0.5f, 0.25f);
  // What a slot analysed so serves: the forward flow, not the backward or the mask.
  live::AnalysisNeeds backward;
  backward.flow_backward = true;
  live::AnalysisNeeds valid;
  valid.flow_valid = true;
  EXPECT_TRUE(last.computed.covers(needs));
  EXPECT_FALSE(last.computed.covers(backward));
  EXPECT_FALSE(last.computed.covers(valid));
  live::AnalysisNeeds both = needs;
  both |= backward;
  EXPECT_TRUE(both.flow_forward && both.flow_backward && !both.flow_valid);
}

// A straight edge at angle theta (image axes, y down), a ramp about 8 px wide.
cv::Mat edge(float theta, int size) {
  cv::Mat image(size, size, CV_8UC3);
  const float c = std::cos(theta), s = std::sin(theta), centre = size / 2.0f;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const float distance = -(x - centre) * s + (y - centre) * c;  // signed distance from the edge line
      const auto v = static_cast<std::uint8_t>(std::clamp(127.5f + 16.0f * distance, 0.0f, 255.0f));
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
    }
  return image;
}

TEST(Orientation, IsAlongStraightEdgesAtEveryAngleAndTheyDoNotCurve) {
  live::FrameAnalyser analyser;
  live::FrameAnalysis a;
  std::vector<std::uint32_t> sums;
  live::AnalysisNeeds needs;
  needs.gradient = needs.curvature = true;
  for (int degrees = 0; degrees < 180; degrees += 15) {
    const float theta = static_cast<float>(degrees * M_PI / 180.0);
    analyser.analyse(frame_of(edge(theta, 96)), needs, settings_at(96), nullptr, a, sums);
    double worst = 0;
    int checked = 0;
    for (int y = 30; y < 66; ++y)
      for (int x = 30; x < 66; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * 96 + x;
        // On the edge, where the 3x3 window sees the ramp and not its clamped ends.
        const float distance = -(x - 48.0f) * std::sin(theta) + (y - 48.0f) * std::cos(theta);
        if (std::abs(distance) > 3.0f) continue;
        double error = std::abs(a.orientation[i] - theta);
        error = std::min(error, M_PI - error);
        worst = std::max(worst, error);
        EXPECT_LT(a.curvature[i], 0.02) << degrees << " degrees: a straight edge does not curve";
        ++checked;
      }
    EXPECT_GT(checked, 20) << degrees;
    EXPECT_LT(worst * 180.0 / M_PI, 2.0) << degrees << " degrees";
  }
}

// Curvature of a circle is one over its radius, in radians per analysis
// pixel: at full size, and above analysis.flow_height rows, where it is
// computed at a fraction of the size and scaled up.
TEST(Curvature, OfACircleIsOneOverItsRadius) {
  for (const int size : {128, 400}) {
    const int radius = size * 3 / 16, centre = size / 2;
    cv::Mat image(size, size, CV_8UC3, cv::Scalar::all(30));
    cv::circle(image, cv::Point(centre, centre), radius, cv::Scalar::all(220), cv::FILLED, cv::LINE_AA);
    cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
    live::FrameAnalyser analyser;
    live::FrameAnalysis a;
    std::vector<std::uint32_t> sums;
    live::AnalysisNeeds needs;
    needs.curvature = true;
    analyser.analyse(frame_of(image), needs, settings_at(size), nullptr, a, sums);
    ASSERT_EQ(a.height, size);
    double total = 0;
    int count = 0;
    for (int k = 0; k < 64; ++k) {  // points on the circle
      const double angle = 2 * M_PI * k / 64;
      const int x = static_cast<int>(std::lround(centre + radius * std::cos(angle)));
      const int y = static_cast<int>(std::lround(centre + radius * std::sin(angle)));
      total += a.curvature[static_cast<std::size_t>(y) * size + x];
      ++count;
    }
    EXPECT_NEAR(total / count, 1.0 / radius, 0.4 / radius) << size << " rows, radians per pixel";
  }
}

// The luma's 3x3 Sobel gradient, by brute force (borders reflected as OpenCV's default, 101).
void brute_force_sobel(const std::vector<std::uint8_t>& grey, int w, int h, int x, int y, double& gx, double& gy) {
  auto at = [&](int i, int j) {
    i = i < 0 ? -i : i >= w ? 2 * w - 2 - i : i;
    j = j < 0 ? -j : j >= h ? 2 * h - 2 - j : j;
    return static_cast<double>(grey[static_cast<std::size_t>(j) * w + i]);
  };
  gx = (at(x + 1, y - 1) + 2 * at(x + 1, y) + at(x + 1, y + 1)) - (at(x - 1, y - 1) + 2 * at(x - 1, y) + at(x - 1, y + 1));
  gy = (at(x - 1, y + 1) + 2 * at(x, y + 1) + at(x + 1, y + 1)) - (at(x - 1, y - 1) + 2 * at(x, y - 1) + at(x + 1, y - 1));
}

// Magnitude and orientation are the 3x3 Sobel of the luma at the analysis
// size: against brute force, at the input's size and scaled down (where the
// luma is made from the input's luma, not from an averaged colour image,
// and stays within 1 of it).
TEST(Gradient, MatchesABruteForceSobelOfTheLumaAtTheAnalysisSize) {
  const cv::Mat image = texture(480, 360, 11);
  for (const int height : {360, 240}) {
    live::FrameAnalyser analyser;
    live::FrameAnalysis a;
    std::vector<std::uint32_t> sums;
    live::AnalysisNeeds needs;
    needs.gradient = true;
    analyser.analyse(frame_of(image), needs, settings_at(height), nullptr, a, sums);
    ASSERT_EQ(a.height, height);
    const int w = a.width, h = a.height;
    if (height == 360) {  // the input's size: the luma of each pixel
      cv::Mat luma;
      cv::cvtColor(image, luma, cv::COLOR_RGB2GRAY);
      ASSERT_EQ(std::vector<std::uint8_t>(luma.datastart, luma.dataend), a.grey);
    } else {  // scaled down: within 1 of the luma of the area-averaged colour
      live::AnalysisNeeds with_colour = needs;
      with_colour.importance = true;
      live::FrameAnalysis b;
      analyser.analyse(frame_of(image), with_colour, settings_at(height), nullptr, b, sums);
      int worst = 0;
      for (std::size_t i = 0; i < a.grey.size(); ++i) worst = std::max(worst, std::abs(a.grey[i] - b.grey[i]));
      EXPECT_LE(worst, 1) << "the two routes to the luma";
    }
    double worst_magnitude = 0, worst_angle = 0;
    for (int y = 0; y < h; y += 3)
      for (int x = 0; x < w; x += 3) {
        double gx = 0, gy = 0;
        brute_force_sobel(a.grey, w, h, x, y, gx, gy);
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        const double magnitude = std::hypot(gx, gy);
        worst_magnitude = std::max(worst_magnitude, std::abs(a.magnitude[i] - magnitude) / std::max(1.0, magnitude));
        if (magnitude < 4.0) continue;  // no direction to speak of
        double along = std::atan2(gy, gx) + M_PI / 2;  // along the edge, in [0, pi)
        along = std::fmod(along + 2 * M_PI, M_PI);
        double error = std::abs(a.orientation[i] - along);
        error = std::min(error, M_PI - error);
        worst_angle = std::max(worst_angle, error);
      }
    EXPECT_LT(worst_magnitude, 1e-4) << height << " rows: magnitude, relative";
    EXPECT_LT(worst_angle * 180.0 / M_PI, 0.5) << height << " rows: orientation, degrees";
  }
}

TEST(LowPass, KeepsFlatColourSmoothsTextureAndSmoothsInTime) {
  constexpr int W = 160, H = 120;
  live::FrameAnalyser analyser;
  std::array<live::FrameAnalysis, 2> a;
  std::vector<std::uint32_t> sums;
  live::AnalysisNeeds needs;
  needs.lowpass = true;
  live::AnalysisSettings settings = settings_at(H);
  analyser.analyse(frame_of(cv::Mat(H, W, CV_8UC3, cv::Scalar(200, 100, 50))), needs, settings, nullptr, a[0], sums);
  for (const glm::vec3& c : a[0].lowpass) ASSERT_LT(std::abs(c.x - 200.0f) + std::abs(c.y - 100.0f) + std::abs(c.z - 50.0f), 0.01f);
  cv::Mat noise(H, W, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(256));  // white noise
  analyser.analyse(frame_of(noise), needs, settings, nullptr, a[1], sums);
  auto spread = [](const std::vector<glm::vec3>& v) {
    double mean = 0, square = 0;
    for (const glm::vec3& c : v) mean += c.x, square += c.x * c.x;
    mean /= static_cast<double>(v.size());
    return square / static_cast<double>(v.size()) - mean * mean;
  };
  cv::Mat noise_float;
  noise.convertTo(noise_float, CV_32FC3);
  std::vector<glm::vec3> raw(reinterpret_cast<glm::vec3*>(noise_float.data),
                             reinterpret_cast<glm::vec3*>(noise_float.data) + W * H);
  EXPECT_LT(spread(a[1].lowpass), 0.05 * spread(raw)) << "the noise is smoothed";
  // Temporal: half of the previous (flat) frame stays.
  settings.lowpass_temporal = 0.5;
  live::FrameAnalysis smoothed;
  analyser.analyse(frame_of(noise), needs, settings, &a[0], smoothed, sums);
  const std::size_t middle = static_cast<std::size_t>(H / 2) * W + W / 2;
  EXPECT_NEAR(smoothed.lowpass[middle].x, 0.5f * 200.0f + 0.5f * a[1].lowpass[middle].x, 0.01f);
}

TEST(Importance, BlendZeroIsVolumeAndBlendOneFavoursTexture) {
  constexpr int W = 64, H = 48;
  cv::Mat image(H, W, CV_8UC3, cv::Scalar::all(128));
  texture(W / 2, H, 9).copyTo(image(cv::Rect(0, 0, W / 2, H)));  // left textured, right flat
  live::VideoCube cube(2, 2);
  live::FrameAnalyser analyser;
  std::vector<std::uint32_t> sums;
  live::AnalysisNeeds needs;
  needs.importance = true;
  for (std::int64_t n = 0; n < 4; ++n) {
    live::CubeSlot& slot = cube.prepare(n, frame_of(image, n));
    analyser.analyse(slot.frame, needs, settings_at(H), nullptr, slot.analysis, sums);
    cube.add_sums(n, slot.analysis.width, slot.analysis.height, sums);
    cube.publish(n);
  }
  const live::CubeBox whole{0, W, 0, H, 0, 3}, left{0, W / 2, 0, H, 0, 3}, right{W / 2, W, 0, H, 0, 3};
  EXPECT_DOUBLE_EQ(cube.importance(left, whole, 0.0), 0.5);
  EXPECT_DOUBLE_EQ(cube.importance(right, whole, 0.0), 0.5);
  EXPECT_GT(cube.importance(left, whole, 1.0), 0.9) << "the texture holds the variance";
  EXPECT_LT(cube.importance(right, whole, 1.0), 0.1);
  EXPECT_NEAR(cube.importance(left, whole, 1.0) + cube.importance(right, whole, 1.0), 1.0, 1e-12);
  // Colour sums are exact: the flat half is 128 everywhere (the variance
  // window reaches 2 px into it, the colour does not).
  const live::CubeBox flat{W / 2 + 4, W, 0, H, 1, 2};
  EXPECT_EQ(cube.colour_sum(flat).x, 128.0 * flat.volume());
}

TEST(Sampling, IsBilinearInSpaceAndLinearInTime) {
  live::VideoCube cube(2, 2);
  for (std::int64_t n = 0; n < 3; ++n) {
    live::CubeSlot& slot = cube.prepare(n, frame_of(cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(0)), n));
    live::FrameAnalysis& a = slot.analysis;
    a.width = 8;
    a.height = 8;
    a.magnitude.resize(64);
    a.flow_forward.resize(64);
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) {
        a.magnitude[static_cast<std::size_t>(y) * 8 + x] = 2.0f * x + 3.0f * y + 10.0f * static_cast<float>(n);
        a.flow_forward[static_cast<std::size_t>(y) * 8 + x] = glm::vec2(x, -y) * static_cast<float>(n + 1);
      }
    cube.publish(n);
  }
  EXPECT_FLOAT_EQ(cube.sample_field(&live::FrameAnalysis::magnitude, 1.25f, 2.5f, 1.0), 2.5f + 7.5f + 10.0f);
  EXPECT_FLOAT_EQ(cube.sample_field(&live::FrameAnalysis::magnitude, 1.25f, 2.5f, 1.25), 2.5f + 7.5f + 12.5f);
  const glm::vec2 f = cube.sample_flow_forward(3.5f, 1.5f, 0.5);
  EXPECT_FLOAT_EQ(f.x, 3.5f * 1.5f);
  EXPECT_FLOAT_EQ(f.y, -1.5f * 1.5f);
  EXPECT_FLOAT_EQ(cube.sample_field(&live::FrameAnalysis::magnitude, -5.0f, 100.0f, 9.0), 0.0f + 21.0f + 20.0f)
      << "clamped to the frame and to the frames held";
}

TEST(Orientation, InterpolatesThroughItsDoubledAngle) {
  live::FrameAnalysis a;
  a.width = 2;
  a.height = 1;
  a.orientation = {static_cast<float>(M_PI) - 0.1f, 0.1f};  // 174 and 6 degrees: 0 between them, not 90
  const float middle = a.sample_orientation(0.5f, 0.0f);
  EXPECT_LT(std::min(middle, static_cast<float>(M_PI) - middle), 1e-4f);
}

// A style that reads nothing of the analysis costs none; one that reads flow gets it.
class NeedsStyle final : public live::Style {
 public:
  explicit NeedsStyle(live::AnalysisNeeds needs) : needs_(needs) {}
  std::string_view name() const override { return "needs"; }
  std::string_view description() const override { return ""; }
  void declare(live::ParamSet&) override {}
  live::StyleNeeds needs(const live::ParamSnapshot&) const override { return {0, 0, needs_}; }
  void ingest(const live::VideoCube&, std::int64_t, const live::ParamSnapshot&) override {}
  void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}

 private:
  live::AnalysisNeeds needs_;
};

TEST(AnalysisNeeds, OnlyWhatTheActiveStyleReadsIsComputed) {
  live::ParamSet params;
  live::declare_analysis_params(params);
  live::AnalysisNeeds flow_needs;
  flow_needs.flow_forward = true;
  NeedsStyle nothing({}), flow_only(flow_needs);
  live::Engine engine(test::open_source("synth:ball", false), {&nothing, &flow_only}, 0, params, {});
  engine.step_until(5);
  EXPECT_FALSE(engine.cube().analysis(5).computed.any());
  EXPECT_TRUE(engine.cube().analysis(5).flow_forward.empty()) << "not even allocated";
  EXPECT_EQ(engine.times().summary(live::Stage::flow).samples, 0);
  EXPECT_FALSE(engine.cube().has_sums());
  engine.request_style(1);
  engine.switch_style_if_idle();
  engine.step_until(8);
  for (std::int64_t n = engine.cube().oldest(); n <= 8; ++n) {
    EXPECT_TRUE(engine.cube().analysis(n).computed.flow_forward) << "frame " << n << " (held frames analysed again on the switch)";
    EXPECT_FALSE(engine.cube().analysis(n).computed.gradient);
  }
  EXPECT_GT(engine.times().summary(live::Stage::flow).samples, 0);
}

// Each style asks for the fields it reads and no more: the impressionist
// both flows, their mask and orientation (no curvature); shards following
// the flow the forward flow and the gradient magnitude; voronoi following
// the flow both directions without the mask.
TEST(AnalysisNeeds, EachStyleAsksOnlyForTheFlowDirectionsItReads) {
  auto needs_of = [](std::string_view name, std::vector<std::string> sets) {
    live::ParamSet params;
    const std::unique_ptr<live::Style> style = live::find_style(name)->make(1);
    style->declare(params);
    live::declare_analysis_params(params);
    for (const std::string& set : sets) EXPECT_EQ(params.set_text(set), "") << set;
    live::ParamSnapshot snapshot;
    params.snapshot(snapshot);
    return style->needs(snapshot).analysis;
  };
  const live::AnalysisNeeds impressionist = needs_of("impressionist", {});
  EXPECT_TRUE(impressionist.flow_forward && impressionist.flow_backward && impressionist.flow_valid && impressionist.gradient);
  EXPECT_FALSE(impressionist.curvature || impressionist.importance || impressionist.lowpass);
  const live::AnalysisNeeds shards = needs_of("shards", {"shards.follow_flow=0.5"});
  EXPECT_TRUE(shards.flow_forward && shards.gradient);
  EXPECT_FALSE(shards.flow_backward || shards.flow_valid || shards.curvature);
  EXPECT_FALSE(needs_of("shards", {}).any());
  const live::AnalysisNeeds voronoi = needs_of("voronoi", {"voronoi.follow_flow=1"});
  EXPECT_TRUE(voronoi.flow_forward && voronoi.flow_backward && voronoi.importance && voronoi.colour_sums);
  EXPECT_FALSE(voronoi.flow_valid || voronoi.gradient);
  EXPECT_FALSE(needs_of("voronoi", {}).flow_forward);
}

// `--show analysis`: every overlay draws over the output, and the colour
// wheel shows the pan's direction and speed (content moves 2 px right, 1 px
// down a frame: hue 207 degrees, brightness 2.24 / 4).
TEST(AnalysisOverlay, EachModeDrawsAndTheWheelShowsThePansDirection) {
  auto last_frame = [](std::string show, std::vector<std::string> sets) {
    app::SessionOptions o;
    o.input = "synth:pan?size=320x240&frames=8";
    o.presets_folder = "/nonexistent";
    o.show = std::move(show);
    o.sets = std::move(sets);
    capture::PixelBuffer last;
    const app::SessionResult result = app::run_render(o, [&](app::FrameReport& r) { last = r.target->read_back(); });
    EXPECT_EQ(result.exit_code, 0) << result.error;
    return last;
  };
  const capture::PixelBuffer plain = last_frame("", {});
  for (const char* mode : {"flow", "flow_arrows", "importance", "orientation"}) {
    const capture::PixelBuffer shown = last_frame("analysis", {std::string("analysis.overlay=") + mode});
    EXPECT_NE(shown.rgb, plain.rgb) << mode << " draws nothing";
  }
  const capture::PixelBuffer wheel = last_frame("analysis", {"analysis.overlay=flow", "analysis.overlay_opacity=1"});
  const std::uint8_t* centre = wheel.pixel(160, 120);
  EXPECT_NEAR(centre[0], 0, 12);
  EXPECT_NEAR(centre[1], 80, 15);
  EXPECT_NEAR(centre[2], 143, 15);
}

// Frames too small for DIS's pyramid (issue 19: 40x11 crashed inside it,
// 8x8 and 1x1 threw, 640x10 failed in a resize of a level to nothing) are
// analysed on a grid enlarged for DIS: every field is sized and finite, at
// every preset, also when the grid changes between frames.
TEST(SmallFrames, EveryFieldIsFiniteAtEveryPresetDownToOnePixel) {
  const cv::Size sizes[] = {{1, 1}, {8, 8}, {40, 11}, {640, 10}, {11, 40}, {2, 300}, {33, 31}};
  const cv::Mat source = texture(700, 360, 5);
  for (int preset = 0; preset <= 2; ++preset) {
    live::FrameAnalyser analyser;  // one instance across sizes, as a style switch or a new input would reuse it
    live::AnalysisSettings settings;
    settings.flow_preset = preset;
    for (const cv::Size size : sizes) {
      SCOPED_TRACE(std::to_string(size.width) + "x" + std::to_string(size.height) + " preset " + std::to_string(preset));
      live::FrameAnalysis analyses[2];
      std::vector<std::uint32_t> sums;
      for (int n = 0; n < 3; ++n) {
        live::FrameAnalysis& out = analyses[n % 2];
        const live::FrameAnalysis* previous = n == 0 ? nullptr : &analyses[(n + 1) % 2];
        analyser.analyse(frame_of(shifted(source, 0.7f * n, 0.3f * n, size.width, size.height), n),
                         live::AnalysisNeeds::all(), settings, previous, out, sums);
        const std::size_t pixels = static_cast<std::size_t>(size.width) * size.height;
        ASSERT_EQ(out.width, size.width);
        ASSERT_EQ(out.height, size.height);
        ASSERT_EQ(out.flow_forward.size(), pixels);
        ASSERT_EQ(out.flow_backward.size(), pixels);
        ASSERT_EQ(out.flow_valid.size(), pixels);
        ASSERT_EQ(out.curvature.size(), pixels);
        for (std::size_t i = 0; i < pixels; ++i) {
          ASSERT_TRUE(std::isfinite(out.flow_forward[i].x) && std::isfinite(out.flow_forward[i].y)) << i;
          ASSERT_TRUE(std::isfinite(out.flow_backward[i].x) && std::isfinite(out.flow_backward[i].y)) << i;
          ASSERT_TRUE(std::isfinite(out.curvature[i]) && std::isfinite(out.orientation[i])) << i;
          ASSERT_TRUE(std::isfinite(out.lowpass[i].x)) << i;
        }
      }
    }
  }
}

// A flow on a grid stretched for DIS is brought back to the analysis pixels
// per axis: a 640x10 strip panning right reads as a pan right.
TEST(SmallFrames, AFlowOnAStretchedGridIsInAnalysisPixels) {
  const cv::Mat source = texture(700, 60, 9);
  live::FrameAnalyser analyser;
  live::AnalysisSettings settings;
  live::AnalysisNeeds needs;
  needs.flow_forward = true;
  live::FrameAnalysis analyses[2];
  std::vector<std::uint32_t> sums;
  for (int n = 0; n < 2; ++n)
    analyser.analyse(frame_of(shifted(source, 2.0f * n, 0.0f, 640, 10), n), needs, settings,
                     n == 0 ? nullptr : &analyses[0], analyses[n], sums);
  glm::dvec2 mean(0.0);
  for (const glm::vec2& v : analyses[1].flow_forward) mean += glm::dvec2(v);
  mean /= static_cast<double>(analyses[1].flow_forward.size());
  EXPECT_NEAR(mean.x, 2.0, 0.6);
  EXPECT_NEAR(mean.y, 0.0, 0.6);
}

// End to end, as the report found them: tiny clips through the flow's
// styles and the analysis overlay render with status 0 (before: 139 at 40x11, 1 at 8x8,
// 1x1 and 640x10).
TEST(SmallFrames, ClipsDownToOnePixelRenderWithTheFlow) {
  ASSERT_EQ(std::system("ffmpeg -version >/dev/null 2>&1"), 0) << "the ffmpeg CLI is missing (make test installs it)";
  test::TempFolder folder("small_frames");
  const char* sizes[] = {"1x1", "8x8", "40x11", "640x10", "11x40"};
  // The styles that read the flow and the overlay that draws it (every
  // style's fields are covered above; each render here costs seconds).
  const char* runs[] = {"--style impressionist --show analysis --set analysis.overlay=flow_arrows",
                        "--style voronoi --show analysis"};
  for (const char* size : sizes) {
    const std::filesystem::path clip = folder.path() / (std::string(size) + ".mkv");
    ASSERT_EQ(std::system(("ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc=size=" + std::string(size) +
                           ":rate=25 -frames:v 6 -c:v ffv1 '" + clip.string() + "'")
                              .c_str()),
              0);
    for (const char* run : runs) {
      const std::filesystem::path out = folder.path() / "out";
      std::filesystem::remove_all(out);
      const test::CommandResult result =
          test::run_cubism("-q render --input '" + clip.string() + "' " + run + " --frames 4 --out '" + out.string() + "/'");
      EXPECT_EQ(result.status, 0) << size << " " << run << ": " << result.output;
    }
  }
}

// Shot cuts, as the engine finds them: each frame's cut score and flag,
// through a style that reads no analysis (the detection is always on).
struct CutRun {
  std::vector<float> scores;
  std::vector<std::int64_t> cuts;
  std::vector<live::CutParts> parts;  // frame n against n - 1 (none for frame 0)
};

CutRun cuts_of(const std::string& uri, const std::vector<std::string>& sets = {}) {
  live::ParamSet params;
  live::declare_analysis_params(params);
  for (const std::string& set : sets) EXPECT_EQ(params.set_text(set), "") << set;
  NeedsStyle nothing({});
  live::Engine engine(test::open_source(uri, false), {&nothing}, 0, params, {});
  CutRun run;
  for (std::int64_t n = 0; engine.step_until(n) >= n; ++n) {
    const live::FrameAnalysis& a = engine.cube().analysis(n);
    run.scores.push_back(a.cut_score);
    if (a.cut) run.cuts.push_back(n);
    run.parts.push_back(n > 0 ? live::cut_parts(engine.cube().analysis(n - 1).cut_signature, a.cut_signature)
                              : live::CutParts{});
  }
  return run;
}

// The bundled street recording is one shot: no cut, every score well under
// the default threshold. With CUBISM_CUT_SCORES=CLIP it reads that clip
// instead and prints each frame's score and its parts (to calibrate
// analysis.cut_threshold on real footage), asserting nothing of it.
TEST(CutDetection, OneShotHasNoCutAndAnyClipsScoresCanBePrinted) {
  const char* clip = std::getenv("CUBISM_CUT_SCORES");
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  const CutRun run = cuts_of(clip ? std::string(clip) : street);
  if (clip) {
    for (std::size_t n = 0; n < run.scores.size(); ++n)
      std::printf("%4zu score %.3f structure %.3f colour %.3f difference %.3f%s\n", n, run.scores[n],
                  run.parts[n].structure, run.parts[n].colour, run.parts[n].difference,
                  std::find(run.cuts.begin(), run.cuts.end(), static_cast<std::int64_t>(n)) != run.cuts.end() ? "  CUT" : "");
    return;
  }
  ASSERT_GT(run.scores.size(), 30u);
  EXPECT_TRUE(run.cuts.empty());
  EXPECT_LT(*std::max_element(run.scores.begin(), run.scores.end()), 0.25f);
}

// A clip made by ffmpeg in `folder` from `filter` (a -filter_complex over
// the street and mandelbrot recordings, its output [v]); lossless.
std::string clip_of(const test::TempFolder& folder, const std::string& name, const std::string& filter) {
  EXPECT_EQ(std::system("ffmpeg -version >/dev/null 2>&1"), 0) << "the ffmpeg CLI is missing (make test installs it)";
  const std::filesystem::path clip = folder.path() / (name + ".mkv");
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  const std::string mandelbrot = (test::recordings_folder() / "mandelbrot-640x480.mp4").string();
  const std::string command = "ffmpeg -nostdin -loglevel error -y -i '" + street + "' -i '" + mandelbrot +
                              "' -filter_complex \"" + filter + "\" -map '[v]' -c:v ffv1 '" + clip.string() + "'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return clip.string();
}

// The street's first 30 frames, then the mandelbrot's: frame 30 begins a new shot.
const char* kStreetThenMandelbrot =
    "[0:v]trim=end_frame=30,setpts=PTS-STARTPTS[a];[1:v]trim=end_frame=20,setpts=PTS-STARTPTS[b];"
    "[a][b]concat=n=2:v=1[v]";

TEST(CutDetection, AHardCutBetweenTwoRecordingsIsFoundAtItsFrameAndNowhereElse) {
  test::TempFolder folder("cut_detection");
  const CutRun run = cuts_of(clip_of(folder, "cut", kStreetThenMandelbrot));
  ASSERT_EQ(run.scores.size(), 50u);
  EXPECT_EQ(run.cuts, std::vector<std::int64_t>{30});
  EXPECT_GT(run.scores[30], 0.8f) << "well above the default threshold";
  for (std::size_t n = 0; n < run.scores.size(); ++n)
    if (n != 30) {
      EXPECT_LT(run.scores[n], 0.25f) << "frame " << n;
    }
  EXPECT_EQ(run.scores[0], 0.0f) << "the first frame compares to nothing";
}

TEST(CutDetection, ThresholdOneFindsNone) {
  test::TempFolder folder("cut_never");
  const CutRun run = cuts_of(clip_of(folder, "cut", kStreetThenMandelbrot), {"analysis.cut_threshold=1"});
  EXPECT_TRUE(run.cuts.empty());
  EXPECT_GT(run.scores[30], 0.8f) << "the score is still computed";
}

// Motion is no cut: pans slow and fast, a bouncing ball, the street's own
// traffic and camera bob, the mandelbrot's zoom; nor is light: a fade to black, one from black, a flash
// (an offset), a brighter exposure (a gain of 1.6); nor a dissolve between shots.
TEST(CutDetection, MotionFadesAndFlashesAreNoCuts) {
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  const std::string mandelbrot = (test::recordings_folder() / "mandelbrot-640x480.mp4").string();
  for (const std::string& uri : {std::string("synth:pan?frames=60"), std::string("synth:pan?frames=40&size=640x480"),
                                 std::string("synth:ball?frames=60"), street, mandelbrot}) {
    const CutRun run = cuts_of(uri);
    EXPECT_TRUE(run.cuts.empty()) << uri << ": " << run.cuts.size() << " cuts, the first at " << run.cuts.front();
    EXPECT_LT(*std::max_element(run.scores.begin(), run.scores.end()), 0.25f) << uri;
  }
  test::TempFolder folder("cut_light");
  const std::pair<const char*, const char*> clips[] = {
      {"fast_pan", "[0:v]trim=end_frame=30,crop=320:240:'n*10':'n*4'[v]"},  // a thirtieth of the width a frame
      {"fade_out", "[0:v]trim=end_frame=40,fade=t=out:start_frame=10:nb_frames=25[v]"},
      {"fade_in", "[0:v]trim=end_frame=40,fade=t=in:start_frame=10:nb_frames=25[v]"},
      {"dissolve", "[0:v]trim=end_frame=30,setpts=PTS-STARTPTS[a];[1:v]trim=end_frame=30,setpts=PTS-STARTPTS[b];"
                   "[a][b]xfade=transition=fade:duration=0.6:offset=0.4[v]"},
      {"flash", "[0:v]trim=end_frame=40,eq=brightness=0.35:enable='between(n,20,21)'[v]"},
      {"gain", "[0:v]trim=end_frame=40,lutrgb=r=val*1.6:g=val*1.6:b=val*1.6:enable='between(n,20,21)'[v]"}};
  for (const auto& [name, filter] : clips) {
    const CutRun run = cuts_of(clip_of(folder, name, filter));
    EXPECT_TRUE(run.cuts.empty()) << name << ": " << run.cuts.size() << " cuts, the first at " << run.cuts.front();
    EXPECT_LT(*std::max_element(run.scores.begin(), run.scores.end()), 0.35f) << name;
  }
}

// A frame standing in for one the source skipped is no cut, and the cut
// moves to the new shot's first frame the cube takes: with frame 30 (the
// mandelbrot's first) left out, 30 is the street's 29 again, 31 the cut.
TEST(CutDetection, AStandInIsNoCutAndTheCutIsTheNextRealFrame) {
  test::TempFolder folder("cut_stand_in");
  const std::string clip = clip_of(folder, "cut", kStreetThenMandelbrot);
  live::ParamSet params;
  live::declare_analysis_params(params);
  NeedsStyle nothing({});
  live::Engine engine(test::open_source(clip, false), {&nothing}, 0, params, {});
  engine.follow_stand_ins({30});
  std::vector<std::int64_t> cuts;
  for (std::int64_t n = 0; engine.step_until(n) >= n && n < 40; ++n)
    if (engine.cube().analysis(n).cut) cuts.push_back(n);
  EXPECT_EQ(engine.frames_stood_in(), 1);
  EXPECT_TRUE(engine.cube().slot(30).stands_in);
  EXPECT_EQ(engine.cube().analysis(30).cut_score, 0.0f);
  EXPECT_EQ(cuts, std::vector<std::int64_t>{31});
}

// A switch to a style that reads the flow analyses the held frames again
// (AnalysisNeeds test above): the cut is found again at its frame, and
// only there, whether the frame before was held or not.
TEST(CutDetection, AFrameAnalysedAgainOnASwitchKeepsItsCut) {
  test::TempFolder folder("cut_reanalysed");
  const std::string clip = clip_of(folder, "cut", kStreetThenMandelbrot);
  // Held 27..33: 30 analysed again after 29; held 30..36: 30 is the oldest, without the frame before.
  for (const std::int64_t newest : {33, 36}) {
    live::ParamSet params;
    live::declare_analysis_params(params);
    live::AnalysisNeeds flow_needs;
    flow_needs.flow_forward = true;
    NeedsStyle nothing({}), flow_only(flow_needs);
    live::EngineOptions options;
    options.past = 4;
    options.lookahead = 2;
    live::Engine engine(test::open_source(clip, false), {&nothing, &flow_only}, 0, params, options);
    engine.step_until(newest);
    const std::int64_t oldest = engine.cube().oldest();
    ASSERT_EQ(oldest, newest - 6);
    engine.request_style(1, 0, oldest);  // caught up from the oldest frame held
    engine.switch_style_if_idle();
    ASSERT_EQ(engine.active_style(), 1u);
    for (std::int64_t n = oldest; n <= newest; ++n) {
      ASSERT_TRUE(engine.cube().analysis(n).computed.flow_forward) << "frame " << n << " analysed again";
      EXPECT_EQ(engine.cube().analysis(n).cut, n == 30) << "frame " << n << ", held from " << oldest;
    }
  }
}

// The stats count the cuts shown, at the render clock: a render that stops
// before the cut's frame is shown counts none, though the look-ahead
// analysed it; one through it counts it, with its frame.
TEST(CutDetection, TheStatsCountTheCutsShown) {
  test::TempFolder folder("cut_stats");
  const std::string clip = clip_of(folder, "cut", kStreetThenMandelbrot);
  auto render = [&](int frames, const std::string& stats_file) {
    app::SessionOptions o;
    o.input = clip;
    o.style = "mosaic";
    o.width = 160;
    o.height = 120;
    o.frames = frames;
    o.presets_folder = "/nonexistent";
    o.stats_file = stats_file;
    const app::SessionResult result = app::run_render(o, {});
    EXPECT_EQ(result.exit_code, 0) << result.error;
    return result.stats;
  };
  const app::SessionStats before = render(28, "");
  EXPECT_EQ(before.cuts, 0) << "frame 30 analysed (L = 10) but not shown";
  const std::filesystem::path file = folder.path() / "stats.json";
  const app::SessionStats through = render(-1, file.string());
  EXPECT_EQ(through.cuts, 1);
  EXPECT_EQ(through.cut_frames, std::vector<std::int64_t>{30});
  std::ifstream in(file);
  const nlohmann::json json = nlohmann::json::parse(in);
  EXPECT_EQ(json["cuts"], 1);
  EXPECT_EQ(json["cut_frames"], nlohmann::json::array({30}));
}

}  // namespace
}  // namespace cubism
