// VideoCube: ring indexing, publication, sampling.
#include "live/video_cube.hpp"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <utility>

namespace cubism::live {

VideoCube::VideoCube(int past, int lookahead) : past_(past), lookahead_(lookahead) {
  if (past < 0 || lookahead < 0) throw std::invalid_argument("past and lookahead must be >= 0");
  slots_.resize(static_cast<std::size_t>(past + 1 + lookahead));
}

std::int64_t VideoCube::oldest() const {
  const std::int64_t n = newest();
  if (n < 0) return -1;
  return std::max(first_.load(std::memory_order_relaxed), n - capacity() + 1);
}

bool VideoCube::holds(std::int64_t n) const {
  const std::int64_t newest_index = newest();
  return newest_index >= 0 && n <= newest_index && n >= oldest();
}

CubeSlot& VideoCube::prepare(std::int64_t n, capture::Frame frame, bool stands_in) {
  CubeSlot& slot = slots_[static_cast<std::size_t>(ring_index(n))];
  writing_.store(n, std::memory_order_seq_cst);
  auto slot_held = [&] {
    const std::int64_t read = reading_.load(std::memory_order_seq_cst);
    return read >= 0 && read != n && ring_index(read) == ring_index(n);
  };
  if (slot_held()) {
    hold_waits_.fetch_add(1, std::memory_order_relaxed);
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(kHoldWaitMs);
    while (slot_held()) {
      if (std::chrono::steady_clock::now() >= give_up) {
        hold_timeouts_.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  }
  {
    std::lock_guard lock(frame_mutex_);
    slot.index = n;
    slot.frame = std::move(frame);
    slot.stands_in = stands_in;
  }
  return slot;
}

void VideoCube::publish(std::int64_t n) {
  if (first_.load(std::memory_order_relaxed) < 0) first_.store(n, std::memory_order_relaxed);
  newest_.store(n, std::memory_order_release);
  writing_.store(-1, std::memory_order_seq_cst);
}

VideoCube::AnalysisHold::AnalysisHold(AnalysisHold&& other) noexcept
    : cube_(other.cube_), index_(other.index_), analysis_(other.analysis_) {
  other.cube_ = nullptr;
  other.analysis_ = nullptr;
}

VideoCube::AnalysisHold& VideoCube::AnalysisHold::operator=(AnalysisHold&& other) noexcept {
  if (this == &other) return *this;
  release();
  cube_ = std::exchange(other.cube_, nullptr);
  index_ = other.index_;
  analysis_ = std::exchange(other.analysis_, nullptr);
  return *this;
}

void VideoCube::AnalysisHold::release() {
  if (cube_) cube_->reading_.store(-1, std::memory_order_seq_cst);
  cube_ = nullptr;
  analysis_ = nullptr;
}

VideoCube::AnalysisHold VideoCube::hold_analysis(std::int64_t n) const {
  // Each try either holds a frame or moves to a newer one; a cube of c
  // frames has at most one being rewritten, so two tries find one unless
  // the analysis laps the reader.
  for (int tries = 0; tries < 4; ++tries) {
    const std::int64_t newest_index = newest();
    if (newest_index < 0) return {};
    const std::int64_t lo = std::max(first_.load(std::memory_order_relaxed), newest_index - capacity() + 1);
    const std::int64_t m = std::clamp(n, lo, newest_index);
    reading_.store(m, std::memory_order_seq_cst);
    const std::int64_t written = writing_.load(std::memory_order_seq_cst);
    const bool rewritten = written >= 0 && written != m && ring_index(written) == ring_index(m);
    if (!rewritten && m >= oldest()) return AnalysisHold(this, m, &slots_[static_cast<std::size_t>(ring_index(m))].analysis);
    reading_.store(-1, std::memory_order_seq_cst);
    n = m + 1;
  }
  return {};
}

bool VideoCube::stands_in(std::int64_t n) const {
  if (n < 0) return false;
  std::lock_guard lock(frame_mutex_);
  const CubeSlot& slot = slots_[static_cast<std::size_t>(ring_index(n))];
  return slot.index == n && n <= newest() && slot.stands_in;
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

namespace cubism::live {

AnalysisNeeds& AnalysisNeeds::operator|=(const AnalysisNeeds& other) {
  flow_forward |= other.flow_forward;
  flow_backward |= other.flow_backward;
  flow_valid |= other.flow_valid;
  gradient |= other.gradient;
  curvature |= other.curvature;
  importance |= other.importance;
  colour_sums |= other.colour_sums;
  lowpass |= other.lowpass;
  return *this;
}

bool AnalysisNeeds::covers(const AnalysisNeeds& wanted) const {
  return (flow_forward || !wanted.flow_forward) && (flow_backward || !wanted.flow_backward) &&
         (flow_valid || !wanted.flow_valid) && (gradient || !wanted.gradient) && (curvature || !wanted.curvature) &&
         (importance || !wanted.importance) && (colour_sums || !wanted.colour_sums) && (lowpass || !wanted.lowpass);
}

namespace {

// The four neighbours of (x, y) and their weights, clamped to the frame.
struct Bilinear {
  std::size_t i00, i10, i01, i11;
  float fx, fy;
  Bilinear(int width, int height, float x, float y) {
    x = std::clamp(x, 0.0f, static_cast<float>(width - 1));
    y = std::clamp(y, 0.0f, static_cast<float>(height - 1));
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
    fx = x - static_cast<float>(x0);
    fy = y - static_cast<float>(y0);
    const auto w = static_cast<std::size_t>(width);
    i00 = static_cast<std::size_t>(y0) * w + static_cast<std::size_t>(x0);
    i10 = static_cast<std::size_t>(y0) * w + static_cast<std::size_t>(x1);
    i01 = static_cast<std::size_t>(y1) * w + static_cast<std::size_t>(x0);
    i11 = static_cast<std::size_t>(y1) * w + static_cast<std::size_t>(x1);
  }
  template <typename T>
  T of(const std::vector<T>& f) const {
    return (f[i00] * (1 - fx) + f[i10] * fx) * (1 - fy) + (f[i01] * (1 - fx) + f[i11] * fx) * fy;
  }
};

}  // namespace

float FrameAnalysis::sample(const std::vector<float>& field, float x, float y) const {
  if (field.empty()) return 0.0f;
  return Bilinear(width, height, x, y).of(field);
}

glm::vec2 FrameAnalysis::sample(const std::vector<glm::vec2>& field, float x, float y) const {
  if (field.empty()) return glm::vec2(0);
  return Bilinear(width, height, x, y).of(field);
}

glm::vec3 FrameAnalysis::sample(const std::vector<glm::vec3>& field, float x, float y) const {
  if (field.empty()) return glm::vec3(0);
  return Bilinear(width, height, x, y).of(field);
}

float FrameAnalysis::sample_orientation(float x, float y) const {
  if (orientation.empty()) return 0.0f;
  const Bilinear b(width, height, x, y);
  auto doubled = [&](std::size_t i) { return glm::vec2(std::cos(2 * orientation[i]), std::sin(2 * orientation[i])); };
  const glm::vec2 v = (doubled(b.i00) * (1 - b.fx) + doubled(b.i10) * b.fx) * (1 - b.fy) +
                      (doubled(b.i01) * (1 - b.fx) + doubled(b.i11) * b.fx) * b.fy;
  float angle = 0.5f * std::atan2(v.y, v.x);
  if (angle < 0) angle += static_cast<float>(M_PI);
  return angle;
}

template <typename T, typename Sample>
T VideoCube::in_time(double t, Sample&& sample) const {
  const std::int64_t lo = oldest(), hi = newest();
  if (hi < 0) return T(0);
  t = std::clamp(t, static_cast<double>(lo), static_cast<double>(hi));
  const auto n0 = static_cast<std::int64_t>(std::floor(t));
  const std::int64_t n1 = std::min(n0 + 1, hi);
  const auto w = static_cast<float>(t - static_cast<double>(n0));
  const T a = sample(slot(n0).analysis);
  if (w == 0.0f || n1 == n0) return a;
  return a * (1 - w) + sample(slot(n1).analysis) * w;
}

float VideoCube::sample_field(std::vector<float> FrameAnalysis::*field, float x, float y, double t) const {
  return in_time<float>(t, [&](const FrameAnalysis& a) { return a.sample(a.*field, x, y); });
}

glm::vec2 VideoCube::sample_flow_forward(float x, float y, double t) const {
  return in_time<glm::vec2>(t, [&](const FrameAnalysis& a) { return a.sample(a.flow_forward, x, y); });
}

glm::vec2 VideoCube::sample_flow_backward(float x, float y, double t) const {
  return in_time<glm::vec2>(t, [&](const FrameAnalysis& a) { return a.sample(a.flow_backward, x, y); });
}

glm::vec3 VideoCube::sample_lowpass(float x, float y, double t) const {
  return in_time<glm::vec3>(t, [&](const FrameAnalysis& a) { return a.sample(a.lowpass, x, y); });
}

float VideoCube::sample_orientation(float x, float y, double t) const {
  // Doubled angles interpolate in time too.
  const glm::vec2 v = in_time<glm::vec2>(t, [&](const FrameAnalysis& a) {
    const float angle = a.sample_orientation(x, y);
    return glm::vec2(std::cos(2 * angle), std::sin(2 * angle));
  });
  float angle = 0.5f * std::atan2(v.y, v.x);
  if (angle < 0) angle += static_cast<float>(M_PI);
  return angle;
}

void VideoCube::add_sums(std::int64_t n, int width, int height, std::span<const std::uint32_t> values) {
  reserve_sums(width, height);
  if (sums_->holds(n)) return;
  if (sums_->newest() < 0 || n != sums_->newest() + 1) sums_->clear();
  sums_->push(n, values);
}

bool VideoCube::repeat_sums(std::int64_t n) {
  if (!sums_ || sums_->newest() < 0 || sums_->newest() != n - 1) return false;
  sums_->repeat(n);
  return true;
}

void VideoCube::reserve_sums(int width, int height, bool map_now) {
  if (sums_ && sums_->width() == width && sums_->height() == height) return;
  sums_.reset();  // the old tables go before the new are made: never both at once
  sums_ = std::make_unique<SummedAreaRing>(width, height, 4, capacity());
  if (map_now) sums_->map_now();
  ++sums_made_;
}

std::uint64_t VideoCube::variance_sum(const CubeBox& box) const {
  return sums_ ? sums_->box_sum(0, box.x0, box.x1, box.y0, box.y1, box.t0, box.t1) : 0;
}

glm::dvec3 VideoCube::colour_sum(const CubeBox& box) const {
  if (!sums_) return glm::dvec3(0);
  auto sum = [&](int c) {
    return static_cast<double>(sums_->box_sum(c, box.x0, box.x1, box.y0, box.y1, box.t0, box.t1));
  };
  return {sum(1), sum(2), sum(3)};
}

double VideoCube::importance(const CubeBox& box, const CubeBox& whole, double blend) const {
  const double volume = whole.volume() > 0 ? box.volume() / whole.volume() : 0.0;
  const double total = static_cast<double>(variance_sum(whole));
  const double variance = total > 0 ? static_cast<double>(variance_sum(box)) / total : volume;
  return (1.0 - blend) * volume + blend * variance;
}

}  // namespace cubism::live
