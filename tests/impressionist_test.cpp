// The impressionist style: parameter curves (quadratic B-splines on uniform
// knots with one shared least-squares fit) and stroke-solids.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/core.hpp>

#include "live/spline_fit.hpp"

namespace cubism {
namespace {

TEST(SplineWeights, AreAPartitionOfUnityOnThreeControlPoints) {
  for (double t = -7.0; t < 31.0; t += 0.37) {
    const live::SplineWeights w = live::spline_weights(t, 4);
    EXPECT_NEAR(w.w[0] + w.w[1] + w.w[2], 1.0, 1e-6) << t;
    for (float v : w.w) EXPECT_GE(v, 0.0f);
    EXPECT_NEAR(static_cast<double>(w.first + 1) * 4.0, t, 2.0 + 1e-9) << "the middle knot is the nearest";
  }
}

// Control points fitted from samples of a quadratic, evaluated anywhere
// inside: the quadratic again, exactly (to rounding).
TEST(SplineFit, ReproducesAQuadraticExactly) {
  for (const auto& [h, r] : {std::pair{1, 2}, std::pair{2, 4}, std::pair{4, 6}}) {
    const live::SplineFit fit(h, r);
    auto p = [](double t) { return 0.02 * t * t - 1.3 * t + 7.0; };
    std::vector<double> controls;
    const int first_knot = 2, last_knot = 40;
    for (int j = first_knot; j <= last_knot; ++j) {
      std::vector<float> samples;
      for (int m = j * h - fit.radius(); m <= j * h + fit.radius(); ++m) samples.push_back(static_cast<float>(p(m)));
      controls.push_back(fit.control_point<float>(samples, 0, 0));
    }
    for (double t = (first_knot + 1.5) * h; t < (last_knot - 1.5) * h; t += 0.29) {
      const live::SplineWeights w = live::spline_weights(t, h);
      double value = 0;
      for (int k = 0; k < 3; ++k) value += w.w[k] * controls[static_cast<std::size_t>(w.first + k - first_knot)];
      EXPECT_NEAR(value, p(t), 2e-4 * std::max(1.0, std::abs(p(t)))) << "h " << h << " r " << r << " t " << t;
    }
  }
}

// The shared weights against a least-squares solve built for one window,
// with and without samples missing at the ends.
TEST(SplineFit, SharedWeightsEqualABruteForceSolve) {
  const int h = 3, r = 5;
  const live::SplineFit fit(h, r);
  std::mt19937 random(3);
  std::uniform_real_distribution<double> value(-10, 10);
  for (int front = 0; front <= 4; front += 2)
    for (int back = 0; back <= 4; back += 2) {
      std::vector<double> samples;
      for (int i = 0; i < fit.window() - front - back; ++i) samples.push_back(value(random));
      // Brute force: a least-squares quadratic over the window's samples, by
      // SVD, and its B-spline coefficient at the knot.
      cv::Mat a(static_cast<int>(samples.size()), 3, CV_64F);
      for (int row = 0; row < a.rows; ++row) {
        const double m = front + row - r;
        a.at<double>(row, 0) = 1;
        a.at<double>(row, 1) = m;
        a.at<double>(row, 2) = m * m;
      }
      cv::Mat q;
      cv::solve(a, cv::Mat(samples), q, cv::DECOMP_SVD);
      const double expected = q.at<double>(0) - q.at<double>(2) * h * h / 4.0;
      EXPECT_NEAR(fit.control_point<double>(samples, front, back), expected, 1e-9)
          << "front " << front << " back " << back;
    }
}

// Refitting on knots twice as far apart smooths: a noisy constant's curve varies less.
TEST(SplineFit, FewerKnotsSmoothANoisyCurve) {
  std::mt19937 random(5);
  std::normal_distribution<double> noise(0, 1);
  std::vector<double> samples(400);
  for (double& s : samples) s = 5.0 + noise(random);
  auto curve_variance = [&](int h) {
    const live::SplineFit fit(h, h + 1);
    std::vector<double> controls;
    const int first = 2, last = 380 / h;
    for (int j = first; j <= last; ++j) {
      std::span<const double> window(samples.data() + j * h - fit.radius(), static_cast<std::size_t>(fit.window()));
      controls.push_back(fit.control_point<double>(window, 0, 0));
    }
    double sum = 0, square = 0;
    int n = 0;
    for (double t = (first + 2) * h; t < (last - 2) * h; t += 1.0) {
      const live::SplineWeights w = live::spline_weights(t, h);
      double v = 0;
      for (int k = 0; k < 3; ++k) v += w.w[k] * controls[static_cast<std::size_t>(w.first + k - first)];
      sum += v;
      square += v * v;
      ++n;
    }
    return square / n - (sum / n) * (sum / n);
  };
  const double fine = curve_variance(2), smooth = curve_variance(4), smoother = curve_variance(8);
  EXPECT_LT(smooth, 0.7 * fine);
  EXPECT_LT(smoother, 0.7 * smooth);
}

}  // namespace
}  // namespace cubism
