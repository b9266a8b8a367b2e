#include "live/spline_fit.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

namespace cubism::live {
namespace {

// The centred quadratic cardinal B-spline.
double basis(double x) {
  x = std::abs(x);
  if (x <= 0.5) return 0.75 - x * x;
  if (x < 1.5) return 0.5 * (1.5 - x) * (1.5 - x);
  return 0.0;
}

}  // namespace

SplineWeights spline_weights(double t, int knot_spacing) {
  const double x = t / knot_spacing;
  const auto nearest = static_cast<std::int64_t>(std::floor(x + 0.5));
  SplineWeights out;
  out.first = nearest - 1;
  for (int k = 0; k < 3; ++k) out.w[k] = static_cast<float>(basis(x - static_cast<double>(nearest - 1 + k)));
  return out;
}

SplineFit::SplineFit(int knot_spacing, int radius) : h_(std::max(1, knot_spacing)), r_(std::max(radius, knot_spacing)) {
  const int n = window();
  variants_.resize(static_cast<std::size_t>(n * n));
  for (int front = 0; front < n; ++front) {
    for (int back = 0; front + back < n; ++back) {
      const int rows = n - front - back;
      if (rows < 3) continue;
      // Least squares of a quadratic a + b m + c m^2 over the window's samples
      // (m: frames from the knot), through the pseudo-inverse of its design.
      cv::Mat design(rows, 3, CV_64F);
      for (int row = 0; row < rows; ++row) {
        const double m = static_cast<double>(front + row - r_);
        design.at<double>(row, 0) = 1.0;
        design.at<double>(row, 1) = m;
        design.at<double>(row, 2) = m * m;
      }
      cv::Mat inverse;
      cv::invert(design, inverse, cv::DECOMP_SVD);
      // The B-spline coefficient of that quadratic at its knot: for the
      // centred quadratic basis (variance 1/4 knot^2), c_j = q(0) - q''(0) h^2 / 8 = a - c h^2 / 4.
      std::vector<double>& w = variants_[static_cast<std::size_t>(front * n + back)];
      w.resize(static_cast<std::size_t>(rows));
      const double h2 = static_cast<double>(h_) * h_;
      for (int row = 0; row < rows; ++row)
        w[static_cast<std::size_t>(row)] = inverse.at<double>(0, row) - 0.25 * h2 * inverse.at<double>(2, row);
    }
  }
}

std::span<const double> SplineFit::weights(int front, int back) const {
  const int n = window();
  if (front < 0 || back < 0 || front + back >= n) return {};
  return variants_[static_cast<std::size_t>(front * n + back)];
}

}  // namespace cubism::live
