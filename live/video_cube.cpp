// VideoCube: ring indexing, publication, sampling.
#include "live/video_cube.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cubism::live {

VideoCube::VideoCube(int past, int lookahead) : past_(past), lookahead_(lookahead) {
  if (past < 0 || lookahead < 0) throw std::invalid_argument("past and lookahead must be >= 0");
  slots_.resize(static_cast<std::size_t>(past + 1 + lookahead));
}

std::int64_t VideoCube::oldest() const {
  const std::int64_t n = newest();
  if (n < 0) return -1;
  return std::max(first_, n - capacity() + 1);
}

bool VideoCube::holds(std::int64_t n) const {
  const std::int64_t newest_index = newest();
  return newest_index >= 0 && n <= newest_index && n >= oldest();
}

CubeSlot& VideoCube::prepare(std::int64_t n, capture::Frame frame) {
  CubeSlot& slot = slots_[static_cast<std::size_t>(ring_index(n))];
  {
    std::lock_guard lock(frame_mutex_);
    slot.index = n;
    slot.frame = std::move(frame);
  }
  return slot;
}

void VideoCube::publish(std::int64_t n) {
  if (first_ < 0) first_ = n;
  newest_.store(n, std::memory_order_release);
}

capture::Frame VideoCube::frame(std::int64_t n) const {
  if (n < 0) return {};
  std::lock_guard lock(frame_mutex_);
  const CubeSlot& slot = slots_[static_cast<std::size_t>(ring_index(n))];
  if (slot.index != n || n > newest()) return {};
  return slot.frame;
}

glm::vec3 VideoCube::sample_frame(const capture::Frame& frame, float x, float y) const {
  const capture::PixelBuffer& px = *frame.pixels;
  x = std::clamp(x, 0.0f, static_cast<float>(px.width - 1));
  y = std::clamp(y, 0.0f, static_cast<float>(px.height - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, px.width - 1), y1 = std::min(y0 + 1, px.height - 1);
  const float fx = x - x0, fy = y - y0;
  auto at = [&](int xi, int yi) {
    const std::uint8_t* p = px.pixel(xi, yi);
    return glm::vec3(p[0], p[1], p[2]);
  };
  return (at(x0, y0) * (1 - fx) + at(x1, y0) * fx) * (1 - fy) + (at(x0, y1) * (1 - fx) + at(x1, y1) * fx) * fy;
}

glm::vec3 VideoCube::sample(float x, float y, double t) const {
  const std::int64_t lo = oldest(), hi = newest();
  if (hi < 0) return glm::vec3(0);
  t = std::clamp(t, static_cast<double>(lo), static_cast<double>(hi));
  const auto n0 = static_cast<std::int64_t>(std::floor(t));
  const std::int64_t n1 = std::min(n0 + 1, hi);
  const auto w = static_cast<float>(t - static_cast<double>(n0));
  const glm::vec3 a = sample_frame(slot(n0).frame, x, y);
  if (w == 0.0f || n1 == n0) return a;
  return a * (1 - w) + sample_frame(slot(n1).frame, x, y) * w;
}

}  // namespace cubism::live
