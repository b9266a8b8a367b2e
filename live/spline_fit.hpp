// Parameter curves as quadratic B-splines on uniform knots in absolute frame
// time (docs/architecture.md, "Styles"). The curve is
//   C(t) = sum_j c_j N(t / h - j),
// N the centred quadratic cardinal B-spline (support 3 knots, a partition of
// unity that reproduces every quadratic). Control point c_j sits at knot
// time j h. It comes from a least-squares quadratic over the samples of a
// fixed window around its knot (frames j h - r .. j h + r): c_j = q(0) -
// q''(0) h^2 / 8, which is exact for any quadratic. (A least-squares fit of
// the spline itself over one window is underdetermined: the window touches
// more control points than it has samples.) The weights of the window are
// rows of the pseudo-inverse (SVD) of one small design matrix, computed
// once and shared by every control point of every curve of every stroke.
// At stroke ends the rows of missing samples are dropped: one precomputed
// variant per count missing at the front and at the back.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

namespace cubism::live {

// The three non-zero basis weights at time t, and the first of the three
// control points they apply to: C(t) = w[0] c[first] + w[1] c[first + 1] + w[2] c[first + 2].
struct SplineWeights {
  std::int64_t first = 0;
  std::array<float, 3> w{};
};
SplineWeights spline_weights(double t, int knot_spacing);

class SplineFit {
 public:
  // Knots every `knot_spacing` frames; windows of +-`radius` frames (radius >= knot_spacing).
  SplineFit(int knot_spacing, int radius);

  int knot_spacing() const { return h_; }
  int radius() const { return r_; }
  // Frames j h - r .. j h + r: 2 r + 1 samples.
  int window() const { return 2 * r_ + 1; }

  // The weights for control point j over its window's samples, oldest first,
  // when `front` samples are missing at its start and `back` at its end (a
  // stroke born or ended inside the window). The span has window() - front - back
  // entries. At least 3 samples must remain (else the span is empty).
  std::span<const double> weights(int front, int back) const;

  // Control point j from the samples of its window (those present).
  template <typename T>
  T control_point(std::span<const T> samples, int front, int back) const {
    const std::span<const double> w = weights(front, back);
    T sum{};
    for (std::size_t i = 0; i < w.size(); ++i) {
      if constexpr (std::is_same_v<T, double>) sum += samples[i] * w[i];
      else sum += samples[i] * static_cast<float>(w[i]);  // float and glm vectors of float
    }
    return sum;
  }

 private:
  int h_, r_;
  std::vector<std::vector<double>> variants_;  // [front * window + back]
};

}  // namespace cubism::live
