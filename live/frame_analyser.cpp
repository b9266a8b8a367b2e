// FrameAnalyser: the fields of one frame, each part only when asked for.
#include "live/frame_analyser.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace cubism::live {

namespace {

constexpr int kDisPresets[] = {cv::DISOpticalFlow::PRESET_ULTRAFAST, cv::DISOpticalFlow::PRESET_FAST,
                               cv::DISOpticalFlow::PRESET_MEDIUM};

// A vector's storage seen as an OpenCV image (no copy).
template <typename T>
cv::Mat view(std::vector<T>& data, int width, int height, int type) {
  data.resize(static_cast<std::size_t>(width) * height);
  return cv::Mat(height, width, type, data.data());
}

class PartTimer {
 public:
  PartTimer(StageTimes* times, Stage stage) : times_(times), stage_(stage), start_(std::chrono::steady_clock::now()) {}
  ~PartTimer() {
    if (times_)
      times_->record(stage_, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count());
  }
  PartTimer(const PartTimer&) = delete;
  PartTimer& operator=(const PartTimer&) = delete;

 private:
  StageTimes* times_;
  Stage stage_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

namespace {
// The cut signature averages the frame over kCutCells x kCutCells cells (any
// aspect): its colour histogram is made of them, its structure of them
// pooled 2 x 2 (FrameAnalysis::CutSignature::kGrid).
constexpr int kCutCells = 2 * FrameAnalysis::CutSignature::kGrid;
}  // namespace

struct FrameAnalyser::Scratch {
  cv::Ptr<cv::DISOpticalFlow> dis[3];
  cv::Mat colour_small, grey_full, colour_float, mean, mean_square;
  cv::Mat gx, gy, gx_small, gy_small, xx, yy, xy, bx, by, doubled_angle, curvature_small;
  // At the flow's size: the luma of this frame and the last (alternating),
  // the last flows (the next pair's seeds, computed in place) and the mask.
  cv::Mat grey_small[2], forward_small, backward_small, valid_small;
  int level_parity = 0;  // which grey_small this frame writes
  // What the images above hold of the analysis written last (last_out, at flow size last_small).
  struct Kept {
    bool grey_small = false, forward_small = false, backward_small = false;
  };
  const FrameAnalysis* last_out = nullptr;
  cv::Size last_small;
  Kept kept;
  cv::Mat lowpass_now, colour_half, colour_half_float, lowpass_half;
  // The cut signature's cell sums (R, G, B, pixels per cell).
  std::array<std::uint32_t, kCutCells * kCutCells * 4> cut_sums{};

  // One frame's analysis under way: its sizes, what it reads, what it fills.
  struct Pass {
    const AnalysisNeeds& wanted;
    const AnalysisSettings& settings;
    const FrameAnalysis* previous;
    FrameAnalysis& out;
    int w = 0, h = 0, divisor = 1;
    cv::Size small;       // the flow's grid (flow_grid)
    bool at_size = true;  // small is the analysis size: the flow is computed in the fields themselves
    bool stretched = false;  // small was enlarged on an axis for DIS: its scale differs between x and y
    bool sized = false;  // previous is at this frame's analysis size
    Kept kept;           // what the images above held of previous
    int now_level = 0;
    StageTimes* times = nullptr;
    cv::Mat colour, grey, now_small;
  };
  // The parts of analyse(), in order; each only where `wanted` asks for it.
  void colour_and_luma(Pass& p, const cv::Mat& rgb, bool full_size);
  void luma_at_flow_size(Pass& p);  // now_small, made once
  void flow(Pass& p);
  void gradient(Pass& p);  // after the Sobel of the luma into gx, gy
  void curvature(Pass& p);
  void importance(Pass& p, std::vector<std::uint32_t>& sums);
  void lowpass(Pass& p);
};

AnalysisSettings AnalysisParamIds::read(const ParamSnapshot& params) const {
  AnalysisSettings s;
  if (height >= 0) s.height = params.integer(height);
  if (flow_height >= 0) s.flow_height = params.integer(flow_height);
  if (flow_preset >= 0) s.flow_preset = params.integer(flow_preset);
  if (variance_radius >= 0) s.variance_radius = params.integer(variance_radius);
  if (lowpass_radius >= 0) s.lowpass_radius = params.integer(lowpass_radius);
  if (lowpass_temporal >= 0) s.lowpass_temporal = params[lowpass_temporal];
  if (cut_threshold >= 0) s.cut_threshold = params[cut_threshold];
  return s;
}

AnalysisParamIds declare_analysis_params(ParamSet& params, int default_height) {
  AnalysisParamIds ids;
  ids.height = params.add_integer("analysis.height", 60, 1080, std::clamp(default_height, 60, 1080),
                                  "analysis resolution: the input scaled to at most this many rows", ReadAt::ingest);
  ids.flow_height = params.add_integer("analysis.flow_height", 60, 1080, 240,
                                       "optical flow: computed at most this many rows, scaled up to the analysis "
                                       "resolution (flow is smooth; DIS costs more than its area)",
                                       ReadAt::ingest);
  ids.flow_preset = params.add_choice("analysis.flow_preset", {"ultrafast", "fast", "medium"}, 0,
                                      "DIS optical flow preset: faster or finer", ReadAt::ingest);
  ids.variance_radius = params.add_integer("analysis.variance_radius", 1, 16, 2,
                                           "importance: colour variance over a (2r+1)^2 window", ReadAt::ingest);
  ids.lowpass_radius = params.add_integer("analysis.lowpass_radius", 0, 32, 6,
                                          "low-pass colour: spatial blur radius in analysis pixels", ReadAt::ingest);
  ids.lowpass_temporal = params.add_real("analysis.lowpass_temporal", 0.0, 0.95, 0.0, "",
                                         "low-pass colour: share of the previous frame kept (temporal smoothing)",
                                         ReadAt::ingest);
  ids.cut_threshold = params.add_real("analysis.cut_threshold", 0.05, 1.0, 0.5, "",
                                      "shot cuts: how different a frame must be from the one before to begin a "
                                      "new shot (styles end their solids there); 1: never",
                                      ReadAt::ingest);
  ids.overlay = params.add_choice("analysis.overlay", {"flow", "flow_arrows", "importance", "orientation"}, 0,
                                  "--show analysis: the flow as a colour wheel or arrows, importance as a heat "
                                  "map, or orientation strokes");
  ids.overlay_opacity = params.add_real("analysis.overlay_opacity", 0.0, 1.0, 0.7, "",
                                        "--show analysis: how much of the overlay covers the output");
  return ids;
}

AnalysisParamIds find_analysis_params(const ParamSet& params) {
  AnalysisParamIds ids;
  auto id = [&](const char* name) { return params.find(name).value_or(-1); };
  ids.height = id("analysis.height");
  ids.flow_preset = id("analysis.flow_preset");
  ids.flow_height = id("analysis.flow_height");
  ids.variance_radius = id("analysis.variance_radius");
  ids.lowpass_radius = id("analysis.lowpass_radius");
  ids.lowpass_temporal = id("analysis.lowpass_temporal");
  ids.cut_threshold = id("analysis.cut_threshold");
  ids.overlay = id("analysis.overlay");
  ids.overlay_opacity = id("analysis.overlay_opacity");
  return ids;
}

namespace {

constexpr float kPi = static_cast<float>(M_PI);

// Whether the analysis makes the luma image (every field computed from it).
bool reads_grey(const AnalysisNeeds& needs) {
  return needs.flow_forward || needs.flow_backward || needs.gradient || needs.curvature;
}

// Analysis rows per flow row: the flow (and curvature) is computed at a
// whole fraction of the analysis size, at most analysis.flow_height rows.
int flow_divisor(int height, const AnalysisSettings& settings) {
  return std::max(1, (height + settings.flow_height - 1) / std::max(1, settings.flow_height));
}

cv::Size flow_size(int width, int height, int divisor) {
  if (divisor == 1) return {width, height};
  const double fraction = 1.0 / divisor;
  return {std::max(8, static_cast<int>(width * fraction + 0.5)), std::max(8, static_cast<int>(height * fraction + 0.5))};
}

// The smallest grid DIS computes on as asked. OpenCV 4.6's DIS finds its
// coarsest level as min(round(log2(longer side / (4 patch))),
// floor(log2(shorter side / patch))) (integer division); under its preset's
// finest level it re-chooses its levels and patch size from the width alone,
// for good on that instance, and on a grid short in the other axis it reads
// past the rows it has (a 40x11 frame: a crash) or resizes a level to nothing
// (640x10); under level 0 it throws (8x8, 1x1). The strictest preset,
// ultrafast and fast (patch 8, finest level 2), needs a shorter side of 8 * 4
// and a longer side of 32 * 2^1.5 (91); medium (patch 12, level 1) needs less.
constexpr int kDisShortSide = 32;
constexpr int kDisLongSide = 96;

// The flow's grid: `size` enlarged on an axis where DIS needs more pixels
// (the luma is scaled up to it, the flow scaled back). Frames big enough for
// DIS keep their grid.
cv::Size flow_grid(cv::Size size) {
  cv::Size grid(std::max(size.width, kDisShortSide), std::max(size.height, kDisShortSide));
  if (std::max(grid.width, grid.height) < kDisLongSide) (grid.width >= grid.height ? grid.width : grid.height) = kDisLongSide;
  return grid;
}

// An image brought down to `size`. Under half the size, the area average;
// above it, bilinear, which at such a ratio still reads every source pixel
// (each output pixel weighs the two nearest per axis) and costs a sixth of
// OpenCV's area average at a ratio that is not a whole number (measured at
// 640x480 to 427x320: 0.30 against 1.98 ms).
void shrink(const cv::Mat& image, cv::Size size, cv::Mat& out) {
  const bool under_half = size.width * 2 <= image.cols && size.height * 2 <= image.rows;
  cv::resize(image, out, size, 0, 0, under_half ? cv::INTER_AREA : cv::INTER_LINEAR);
}

// The luma at the flow's size: at half size the next level of a Gaussian
// pyramid (a 5x5 binomial blur, then every other pixel: cheaper than an
// area average and no less smooth), otherwise the area average.
void shrink_grey(const cv::Mat& grey, cv::Size size, cv::Mat& out) {
  if (size == cv::Size((grey.cols + 1) / 2, (grey.rows + 1) / 2)) {
    cv::pyrDown(grey, out, size);
  } else {
    cv::resize(grey, out, size, 0, 0, cv::INTER_AREA);
  }
}

// Gradient angles in [0, 2 pi) turned a quarter and folded into [0, pi), in
// place: along the edge. SIMD where OpenCV has it (the scalar loop's
// branches cost twenty times as much), the same arithmetic either way.
void fold_to_orientation(float* angles, int count) {
  int i = 0;
#if CV_SIMD
  const cv::v_float32 pi = cv::vx_setall_f32(kPi), quarter = cv::vx_setall_f32(0.5f * kPi);
  for (; i <= count - cv::v_float32::nlanes; i += cv::v_float32::nlanes) {
    cv::v_float32 angle = cv::vx_load(angles + i) + quarter;
    angle = cv::v_select(angle >= pi, angle - pi, angle);
    angle = cv::v_select(angle >= pi, angle - pi, angle);
    cv::v_store(angles + i, angle);
  }
  cv::vx_cleanup();
#endif
  for (; i < count; ++i) {
    float angle = angles[i] + 0.5f * kPi;
    angle -= angle >= kPi ? kPi : 0.0f;
    angle -= angle >= kPi ? kPi : 0.0f;
    angles[i] = angle;
  }
}

// Flow vectors in place brought from one grid's pixels to another's:
// `scale` grid pixels per pixel along x and along y.
void scale_flow(cv::Mat& flow, glm::dvec2 scale) {
  if (scale.x == scale.y) {
    flow *= scale.x;
  } else {
    cv::multiply(flow, cv::Scalar(scale.x, scale.y), flow);
  }
}

// A flow field at analysis size brought to the flow's size, in its pixels (`down` of them per analysis pixel).
void shrink_flow(const std::vector<glm::vec2>& flow, int width, int height, cv::Size size, glm::dvec2 down, cv::Mat& out) {
  const cv::Mat full(height, width, CV_32FC2, const_cast<glm::vec2*>(flow.data()));
  cv::resize(full, out, size, 0, 0, cv::INTER_AREA);
  scale_flow(out, down);
}

// The flow's consistency mask on `forward`'s grid: forward at p, then the
// backward flow where it lands (bilinear, clamped to the frame), comes back
// near p, and it lands inside the frame.
void consistency(const cv::Mat& forward, const cv::Mat& backward, cv::Mat& valid) {
  const int w = forward.cols, h = forward.rows;
  valid.create(h, w, CV_8UC1);
  const float right = static_cast<float>(w - 1), bottom = static_cast<float>(h - 1);
  for (int y = 0; y < h; ++y) {
    const auto* f = forward.ptr<cv::Vec2f>(y);
    std::uint8_t* ok = valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const float qx = static_cast<float>(x) + f[x][0], qy = static_cast<float>(y) + f[x][1];
      const bool inside = qx >= 0.0f && qy >= 0.0f && qx <= right && qy <= bottom;
      const float cx = std::clamp(qx, 0.0f, right), cy = std::clamp(qy, 0.0f, bottom);
      const int x0 = std::min(static_cast<int>(cx), std::max(0, w - 2)), y0 = std::min(static_cast<int>(cy), std::max(0, h - 2));
      const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
      const float fx = cx - static_cast<float>(x0), fy = cy - static_cast<float>(y0);
      const cv::Vec2f* top = backward.ptr<cv::Vec2f>(y0);
      const cv::Vec2f* low = backward.ptr<cv::Vec2f>(y1);
      const cv::Vec2f b = (top[x0] * (1.0f - fx) + top[x1] * fx) * (1.0f - fy) + (low[x0] * (1.0f - fx) + low[x1] * fx) * fy;
      const float sx = f[x][0] + b[0], sy = f[x][1] + b[1];
      const float ff = f[x][0] * f[x][0] + f[x][1] * f[x][1], bb = b[0] * b[0] + b[1] * b[1];
      ok[x] = inside && sx * sx + sy * sy <= 0.01f * (ff + bb) + 0.5f ? 1 : 0;
    }
  }
}

// Pixels the cut signature reads at most: every `step`th column of every
// `step`th row beyond it (a cell's mean over some thousands of pixels is as
// good as over all of them, and costs a 640x480 frame about 0.1 ms).
constexpr double kCutSamples = 80000.0;
// Cell luma spread below this (levels of 0..255) is taken as this: a flat
// frame's structure is its noise, not a pattern to compare.
constexpr float kFlatSpread = 3.0f;

// Frame n's signature: the mean colour of each cell, the luma of the cells
// pooled 2 x 2 brought to zero mean and unit spread (a flash, a fade or an
// exposure change leave it as it is), and the histogram of the cells'
// colours after the frame's mean luma is brought to mid grey (the same),
// softly binned (a colour near a bin's edge counts in both).
void make_cut_signature(const capture::PixelBuffer& px, std::array<std::uint32_t, kCutCells * kCutCells * 4>& sums,
                        FrameAnalysis::CutSignature& out) {
  using Signature = FrameAnalysis::CutSignature;
  constexpr int G = Signature::kGrid, B = Signature::kBins, C = kCutCells;
  const int w = px.width, h = px.height;
  out.valid = w > 0 && h > 0 && px.rgb.size() >= static_cast<std::size_t>(w) * h * 3;
  if (!out.valid) return;  // nothing to compare (the frame after compares to nothing either)
  sums.fill(0);
  const int step = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(w) * h / kCutSamples)));
  for (int y = 0; y < h; y += step) {
    const std::uint8_t* row = px.rgb.data() + static_cast<std::size_t>(y) * w * 3;
    std::uint32_t* cell = sums.data() + static_cast<std::size_t>(y * C / h) * C * 4;
    // Column x is in cell floor(x C / w): cell cx begins at ceil(cx w / C).
    for (int cx = 0; cx < C; ++cx, cell += 4) {
      const int begin = (cx * w + C - 1) / C, end = ((cx + 1) * w + C - 1) / C;
      std::uint32_t r = 0, g = 0, b = 0, count = 0;
      for (int x = (begin + step - 1) / step * step; x < end; x += step, ++count) {
        const std::uint8_t* p = row + static_cast<std::size_t>(x) * 3;
        r += p[0];
        g += p[1];
        b += p[2];
      }
      cell[0] += r;
      cell[1] += g;
      cell[2] += b;
      cell[3] += count;
    }
  }
  // Cell colours (a frame narrower or shorter than the grid leaves cells no
  // pixel fell in: they take the pixel at their centre).
  std::array<glm::vec3, C * C> colour;
  float mean_luma = 0.0f;
  for (int cy = 0; cy < C; ++cy) {
    for (int cx = 0; cx < C; ++cx) {
      const std::uint32_t* cell = sums.data() + (cy * C + cx) * 4;
      glm::vec3& c = colour[cy * C + cx];
      if (cell[3] > 0) {
        c = glm::vec3(cell[0], cell[1], cell[2]) / static_cast<float>(cell[3]);
      } else {
        const int x = std::min(w - 1, (2 * cx + 1) * w / (2 * C)), y = std::min(h - 1, (2 * cy + 1) * h / (2 * C));
        const std::uint8_t* p = px.rgb.data() + (static_cast<std::size_t>(y) * w + x) * 3;
        c = glm::vec3(p[0], p[1], p[2]);
      }
      mean_luma += 0.299f * c.r + 0.587f * c.g + 0.114f * c.b;
    }
  }
  mean_luma /= C * C;
  // Structure.
  float mean = 0.0f, square = 0.0f;
  for (int gy = 0; gy < G; ++gy) {
    for (int gx = 0; gx < G; ++gx) {
      glm::vec3 c(0.0f);
      for (int k = 0; k < 4; ++k) c += colour[(2 * gy + k / 2) * C + 2 * gx + k % 2];
      const float luma = 0.25f * (0.299f * c.r + 0.587f * c.g + 0.114f * c.b);
      out.structure[gy * G + gx] = luma;
      mean += luma;
      square += luma * luma;
    }
  }
  mean /= G * G;
  const float spread = std::max(kFlatSpread, std::sqrt(std::max(0.0f, square / (G * G) - mean * mean)));
  for (float& v : out.structure) v = (v - mean) / spread;
  // Histogram.
  out.histogram.fill(0.0f);
  const float gain = std::clamp(128.0f / std::max(mean_luma, 1.0f), 0.25f, 4.0f);
  constexpr float kBinWidth = 256.0f / B;
  for (const glm::vec3& c : colour) {
    int low[3];
    float up[3];
    for (int i = 0; i < 3; ++i) {
      const float u = std::clamp(std::min(255.0f, c[i] * gain) / kBinWidth - 0.5f, 0.0f, B - 1.0f);
      low[i] = std::min(B - 2, static_cast<int>(u));
      up[i] = u - static_cast<float>(low[i]);
    }
    for (int k = 0; k < 8; ++k) {
      float weight = 1.0f;
      int bin = 0;
      for (int i = 0; i < 3; ++i) {
        const int upper = (k >> i) & 1;
        weight *= upper ? up[i] : 1.0f - up[i];
        bin = bin * B + low[i] + upper;
      }
      out.histogram[bin] += weight;
    }
  }
  for (float& v : out.histogram) v /= C * C;
  out.valid = true;
}

}  // namespace

CutParts cut_parts(const FrameAnalysis::CutSignature& before, const FrameAnalysis::CutSignature& now) {
  CutParts parts;
  float squares = 0.0f;
  for (std::size_t i = 0; i < now.structure.size(); ++i) {
    const float d = now.structure[i] - before.structure[i];
    squares += d * d;
  }
  // Unit spread each: unrelated patterns differ by 2 on average, opposite ones by 4.
  parts.structure = std::clamp(squares / static_cast<float>(now.structure.size()) / 2.0f, 0.0f, 1.0f);
  float common = 0.0f;
  for (std::size_t i = 0; i < now.histogram.size(); ++i) common += std::min(now.histogram[i], before.histogram[i]);
  parts.colour = std::clamp(1.0f - common, 0.0f, 1.0f);
  parts.difference = std::sqrt(parts.structure * parts.colour);
  return parts;
}

namespace {

// Cut scores per unit of rise of the difference over the shot's baseline.
constexpr float kCutScale = 2.0f;
// How fast the baseline (the difference the shot's motion makes) may rise a
// frame; it falls at once.
constexpr float kBaselineRise = 0.05f;

void score_cut(const FrameAnalysis* previous, const AnalysisSettings& settings, FrameAnalysis& out) {
  FrameAnalysis::CutSignature& now = out.cut_signature;
  out.cut_score = 0.0f;
  out.cut = false;
  now.difference = 0.0f;
  now.baseline = 0.0f;
  if (!previous || !previous->cut_signature.valid) return;
  const FrameAnalysis::CutSignature& before = previous->cut_signature;
  now.difference = cut_parts(before, now).difference;
  now.baseline = std::min(now.difference, before.baseline + kBaselineRise);
  out.cut_score = std::clamp((now.difference - before.baseline) * kCutScale, 0.0f, 1.0f);
  out.cut = settings.cut_threshold < 1.0 && out.cut_score > settings.cut_threshold;
}

}  // namespace

// What a style reads of the colour and the luma, at analysis resolution
// (8-bit; each part converts what it needs). At the input's size the colour
// is the frame itself, not a copy.
void FrameAnalyser::Scratch::colour_and_luma(Pass& p, const cv::Mat& rgb, bool full_size) {
  Scratch& s = *this;
  const AnalysisNeeds& wanted = p.wanted;
  const int w = p.w, h = p.h;
  const bool wants_colour = wanted.importance || wanted.colour_sums || wanted.lowpass;
  if (wants_colour) {
    if (full_size) {
      p.colour = rgb;
    } else {
      shrink(rgb, cv::Size(w, h), s.colour_small);
      p.colour = s.colour_small;
    }
    const cv::Scalar mean = cv::mean(p.colour);
    p.out.mean_colour = glm::vec3(mean[0], mean[1], mean[2]);
  }
  if (reads_grey(wanted)) {
    p.grey = view(p.out.grey, w, h, CV_8UC1);
    if (wants_colour || full_size) {
      cv::cvtColor(wants_colour ? p.colour : rgb, p.grey, cv::COLOR_RGB2GRAY);
    } else {
      // Luma first, then one channel to average down (within 1 of the luma of the averaged colour).
      cv::cvtColor(rgb, s.grey_full, cv::COLOR_RGB2GRAY);
      shrink(s.grey_full, cv::Size(w, h), p.grey);
    }
  }
}

// The luma at the flow's size, shared by the flow and the curvature; the
// previous frame's is kept, not made again.
void FrameAnalyser::Scratch::luma_at_flow_size(Pass& p) {
  if (!p.now_small.empty()) return;
  if (p.at_size) {
    p.now_small = p.grey;
  } else {
    shrink_grey(p.grey, p.small, grey_small[p.now_level]);
    p.now_small = grey_small[p.now_level];
    kept.grey_small = true;
    level_parity = 1 - p.now_level;
  }
}

void FrameAnalyser::Scratch::flow(Pass& p) {
  Scratch& s = *this;
  const AnalysisNeeds& wanted = p.wanted;
  const int w = p.w, h = p.h;
  cv::Mat forward = wanted.flow_forward ? view(p.out.flow_forward, w, h, CV_32FC2) : cv::Mat();
  cv::Mat backward = wanted.flow_backward ? view(p.out.flow_backward, w, h, CV_32FC2) : cv::Mat();
  cv::Mat valid = wanted.flow_valid ? view(p.out.flow_valid, w, h, CV_8UC1) : cv::Mat();
  const bool has_previous = p.sized && reads_grey(p.previous->computed) && !p.previous->grey.empty();
  luma_at_flow_size(p);
  if (!has_previous) {
    // The first frame of a stream: no motion yet.
    for (cv::Mat* field : {&forward, &backward, &valid})
      if (!field->empty()) field->setTo(cv::Scalar::all(0));
    if (!p.at_size) {
      for (cv::Mat* seed : {&s.forward_small, &s.backward_small}) {
        seed->create(p.small, CV_32FC2);
        seed->setTo(cv::Scalar::all(0));
      }
      s.kept.forward_small = wanted.flow_forward;
      s.kept.backward_small = wanted.flow_backward;
    }
  } else {
    const int preset = std::clamp(p.settings.flow_preset, 0, 2);
    if (!s.dis[preset]) s.dis[preset] = cv::DISOpticalFlow::create(kDisPresets[preset]);
    cv::DISOpticalFlow& dis = *s.dis[preset];
    dis.setUseSpatialPropagation(true);
    // The flow is computed at most analysis.flow_height rows, at a whole
    // fraction of the analysis size (1/2, 1/3 ...), and scaled up: flow
    // fields are smooth, and DIS's cost grows faster than its area.
    // Each direction is seeded with the p.previous pair's (DIS takes a
    // same-p.sized CV_32FC2 input as its start): at the flow's size the
    // analyser keeps it from the p.previous frame; otherwise it is the
    // p.previous frame's field (brought down to size).
    cv::Mat before_small;
    if (p.at_size) {
      before_small = cv::Mat(h, w, CV_8UC1, const_cast<std::uint8_t*>(p.previous->grey.data()));
    } else if (p.kept.grey_small) {
      before_small = s.grey_small[1 - p.now_level];
    } else {
      const cv::Mat before(h, w, CV_8UC1, const_cast<std::uint8_t*>(p.previous->grey.data()));
      shrink_grey(before, p.small, s.grey_small[1 - p.now_level]);
      before_small = s.grey_small[1 - p.now_level];
    }
    // Flow-grid pixels per analysis pixel: one factor for both axes (the
    // grid keeps the analysis aspect, up to rounding) unless it was stretched for DIS.
    const double down_x = static_cast<double>(p.small.width) / w;
    const glm::dvec2 down(down_x, p.stretched ? static_cast<double>(p.small.height) / h : down_x), up = 1.0 / down;
    auto direction = [&](bool wanted_here, bool computed_before, bool kept_small, const std::vector<glm::vec2>& previous_field,
                         cv::Mat& field, cv::Mat& work, const cv::Mat& from, const cv::Mat& to) {
      if (!wanted_here) return;
      cv::Mat& flow = p.at_size ? field : work;
      if (p.at_size || !kept_small) {
        if (!computed_before) {
          flow.create(p.small, CV_32FC2);
          flow.setTo(cv::Scalar::all(0));
        } else if (p.at_size) {
          cv::Mat(h, w, CV_32FC2, const_cast<glm::vec2*>(previous_field.data())).copyTo(flow);
        } else {
          shrink_flow(previous_field, w, h, p.small, down, flow);
        }
      }
      dis.calc(from, to, flow);
    };
    direction(wanted.flow_forward, p.previous->computed.flow_forward, p.kept.forward_small, p.previous->flow_forward, forward,
              s.forward_small, before_small, p.now_small);
    direction(wanted.flow_backward, p.previous->computed.flow_backward, p.kept.backward_small, p.previous->flow_backward,
              backward, s.backward_small, p.now_small, before_small);
    if (wanted.flow_valid) consistency(p.at_size ? forward : s.forward_small, p.at_size ? backward : s.backward_small,
                                       p.at_size ? valid : s.valid_small);
    if (!p.at_size) {
      s.kept.forward_small = wanted.flow_forward;
      s.kept.backward_small = wanted.flow_backward;
      if (wanted.flow_forward) {
        cv::resize(s.forward_small, forward, forward.size(), 0, 0, cv::INTER_LINEAR);
        scale_flow(forward, up);
      }
      if (wanted.flow_backward) {
        cv::resize(s.backward_small, backward, backward.size(), 0, 0, cv::INTER_LINEAR);
        scale_flow(backward, up);
      }
      if (wanted.flow_valid) cv::resize(s.valid_small, valid, valid.size(), 0, 0, cv::INTER_NEAREST);
    }
  }
}

// Orientation and gradient magnitude.
void FrameAnalyser::Scratch::gradient(Pass& p) {
  Scratch& s = *this;
  const AnalysisNeeds& wanted = p.wanted;
  const int w = p.w, h = p.h;
  if (wanted.gradient) {
    cv::Mat magnitude = view(p.out.magnitude, w, h, CV_32FC1);
    cv::Mat orientation = view(p.out.orientation, w, h, CV_32FC1);
    cv::magnitude(s.gx, s.gy, magnitude);
    // Orientation: along the edge, the gradient's angle turned a quarter, folded into [0, pi).
    cv::phase(s.gx, s.gy, orientation);  // [0, 2 pi), vectorised (about 0.3 degrees)
    fold_to_orientation(orientation.ptr<float>(), w * h);
  }
}

void FrameAnalyser::Scratch::curvature(Pass& p) {
  Scratch& s = *this;
  const int w = p.w, h = p.h;
  // Curvature: the doubled-angle structure vector (gx^2 - gy^2, 2 gx gy),
  // smoothed over 5x5, gives a stable direction; its change one pixel along
  // the edge either way, halved, is the change of orientation per pixel.
  // Above analysis.flow_height rows it is computed on the flow's level of
  // the luma (the smoothing shrinks with it) and scaled up, values per
  // analysis pixel.
  const cv::Mat* gx = &s.gx;
  const cv::Mat* gy = &s.gy;
  if (p.divisor != 1) {
    luma_at_flow_size(p);
    cv::Sobel(p.now_small, s.gx_small, CV_32F, 1, 0, 3);
    cv::Sobel(p.now_small, s.gy_small, CV_32F, 0, 1, 3);
    gx = &s.gx_small;
    gy = &s.gy_small;
  }
  cv::multiply(*gx, *gx, s.xx);
  cv::multiply(*gy, *gy, s.yy);
  cv::multiply(*gx, *gy, s.xy, 2.0);
  cv::subtract(s.xx, s.yy, s.xx);
  const int k = p.divisor == 1 ? 5 : std::max(3, (5 / p.divisor) | 1);
  cv::blur(s.xx, s.bx, cv::Size(k, k));
  cv::blur(s.xy, s.by, cv::Size(k, k));
  const int cw = s.bx.cols, ch = s.bx.rows;
  cv::phase(s.bx, s.by, s.doubled_angle);  // twice the smoothed gradient angle, [0, 2 pi)
  cv::Mat curvature = view(p.out.curvature, w, h, CV_32FC1);
  cv::Mat curvature_at = p.divisor == 1 ? curvature : (s.curvature_small.create(ch, cw, CV_32FC1), s.curvature_small);
  // The edge tangent, quantised to one of four neighbour directions (its
  // sign does not matter: both sides are read), from the doubled angle a:
  // tangent = a / 2 + pi / 2, modulo pi.
  static constexpr int kStep[4][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}};
  static constexpr float kStepLength[4] = {1.0f, static_cast<float>(M_SQRT2), 1.0f, static_cast<float>(M_SQRT2)};
  constexpr float kSector = 4.0f / kPi;  // quarter-pi sectors per radian
  const float per_pixel = static_cast<float>(cw) / static_cast<float>(w);
  for (int y = 0; y < ch; ++y) {
    const float* bx = s.bx.ptr<float>(y);
    const float* by = s.by.ptr<float>(y);
    const float* a = s.doubled_angle.ptr<float>(y);
    float* kv = curvature_at.ptr<float>(y);
    for (int x = 0; x < cw; ++x) {
      if (bx[x] * bx[x] + by[x] * by[x] <= 1e-12f) {  // flat: no direction
        kv[x] = 0.0f;
        continue;
      }
      const int sector = static_cast<int>((0.5f * a[x] + 0.5f * kPi) * kSector + 0.5f) & 3;
      const int dx = kStep[sector][0], dy = kStep[sector][1];
      const int xa = std::clamp(x + dx, 0, cw - 1), ya = std::min(y + dy, ch - 1);
      const int xb = std::clamp(x - dx, 0, cw - 1), yb = std::max(y - dy, 0);
      float change = s.doubled_angle.ptr<float>(ya)[xa] - s.doubled_angle.ptr<float>(yb)[xb];
      change -= change > kPi ? 2.0f * kPi : 0.0f;
      change += change < -kPi ? 2.0f * kPi : 0.0f;
      // Doubled angles: halve; over two steps of the step's length.
      kv[x] = std::abs(change) * 0.25f / kStepLength[sector] * per_pixel;
    }
  }
  if (p.divisor != 1) cv::resize(s.curvature_small, curvature, curvature.size(), 0, 0, cv::INTER_LINEAR);
}

void FrameAnalyser::Scratch::importance(Pass& p, std::vector<std::uint32_t>& sums) {
  Scratch& s = *this;
  const int w = p.w, h = p.h;
  const int r = std::max(1, p.settings.variance_radius);
  const cv::Size window(2 * r + 1, 2 * r + 1);
  // var = E[c^2] - E[c]^2 over the window per channel, averaged over R,
  // G, B; both box filters read the 8-bit p.colour (integer row sums).
  cv::boxFilter(p.colour, s.mean, CV_32F, window, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::sqrBoxFilter(p.colour, s.mean_square, CV_32F, window, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  // The variance and, in the same pass, the summed-area values (variance,
  // R, G, B; the cube adds their layer: Stage::sat).
  cv::Mat variance = view(p.out.variance, w, h, CV_32FC1);
  sums.resize(static_cast<std::size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y) {
    const auto* m = s.mean.ptr<cv::Vec3f>(y);
    const auto* q = s.mean_square.ptr<cv::Vec3f>(y);
    const auto* c = p.colour.ptr<cv::Vec3b>(y);
    float* v = variance.ptr<float>(y);
    std::uint32_t* o = sums.data() + static_cast<std::size_t>(y) * w * 4;
    for (int x = 0; x < w; ++x) {
      v[x] = std::max(0.0f, ((q[x][0] + q[x][1] + q[x][2]) -
                             (m[x][0] * m[x][0] + m[x][1] * m[x][1] + m[x][2] * m[x][2])) / 3.0f);
      o[4 * x + 0] = static_cast<std::uint32_t>(std::min(v[x], 4.0e9f) + 0.5f);  // rounded, v >= 0
      o[4 * x + 1] = c[x][0];
      o[4 * x + 2] = c[x][1];
      o[4 * x + 3] = c[x][2];
    }
  }
}

void FrameAnalyser::Scratch::lowpass(Pass& p) {
  Scratch& s = *this;
  const int w = p.w, h = p.h;
  cv::Mat lowpass = view(p.out.lowpass, w, h, CV_32FC3);
  const int r = p.settings.lowpass_radius;
  if (r >= 4 && w >= 16 && h >= 16) {
    // Low-pass by definition: blurred at half size (half the radius) and scaled up, a quarter of the work.
    cv::resize(p.colour, s.colour_half, cv::Size(w / 2, h / 2), 0, 0, cv::INTER_AREA);
    s.colour_half.convertTo(s.colour_half_float, CV_32FC3);
    const int half = r / 2;
    cv::GaussianBlur(s.colour_half_float, s.lowpass_half, cv::Size(2 * half + 1, 2 * half + 1), half / 2.0, 0,
                     cv::BORDER_REFLECT);
    cv::resize(s.lowpass_half, s.lowpass_now, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  } else if (r > 0) {
    p.colour.convertTo(s.colour_float, CV_32FC3);
    cv::GaussianBlur(s.colour_float, s.lowpass_now, cv::Size(2 * r + 1, 2 * r + 1), r / 2.0, 0, cv::BORDER_REFLECT);
  } else {
    p.colour.convertTo(s.lowpass_now, CV_32FC3);
  }
  const double keep = std::clamp(p.settings.lowpass_temporal, 0.0, 0.95);
  if (keep > 0 && p.sized && p.previous->computed.lowpass) {
    const cv::Mat before(h, w, CV_32FC3, const_cast<glm::vec3*>(p.previous->lowpass.data()));
    cv::addWeighted(before, keep, s.lowpass_now, 1.0 - keep, 0.0, lowpass);
  } else {
    s.lowpass_now.copyTo(lowpass);
  }
}

void FrameAnalyser::size_fields(const AnalysisNeeds& needs, int width, int height, FrameAnalysis& out) {
  const std::size_t pixels = static_cast<std::size_t>(std::max(1, width)) * std::max(1, height);
  const bool both_flows = needs.flow_valid;  // the mask compares the two
  if (reads_grey(needs) || both_flows) out.grey.resize(pixels);
  if (needs.flow_forward || both_flows) out.flow_forward.resize(pixels);
  if (needs.flow_backward || both_flows) out.flow_backward.resize(pixels);
  if (needs.flow_valid) out.flow_valid.resize(pixels);
  if (needs.gradient) {
    out.orientation.resize(pixels);
    out.magnitude.resize(pixels);
  }
  if (needs.curvature) out.curvature.resize(pixels);
  if (needs.importance || needs.colour_sums) out.variance.resize(pixels);
  if (needs.lowpass) out.lowpass.resize(pixels);
}

void FrameAnalyser::repeat(const FrameAnalysis& previous, FrameAnalysis& out) {
  out.width = previous.width;
  out.height = previous.height;
  out.scale = previous.scale;
  out.computed = previous.computed;
  out.mean_colour = previous.mean_colour;
  out.cut_signature = previous.cut_signature;  // the same pixels: no difference, the shot's baseline kept
  out.cut_signature.difference = 0.0f;
  out.cut_score = 0.0f;
  out.cut = false;
  const std::size_t pixels = static_cast<std::size_t>(previous.width) * previous.height;
  auto same = [](const auto& from, auto& to) { to.assign(from.begin(), from.end()); };
  if (previous.computed.flow_forward) out.flow_forward.assign(pixels, glm::vec2(0.0f));
  if (previous.computed.flow_backward) out.flow_backward.assign(pixels, glm::vec2(0.0f));
  if (previous.computed.flow_valid) out.flow_valid.assign(pixels, std::uint8_t{1});
  if (reads_grey(previous.computed) || previous.computed.flow_valid) same(previous.grey, out.grey);
  if (previous.computed.gradient) {
    same(previous.orientation, out.orientation);
    same(previous.magnitude, out.magnitude);
  }
  if (previous.computed.curvature) same(previous.curvature, out.curvature);
  if (previous.computed.importance || previous.computed.colour_sums) same(previous.variance, out.variance);
  if (previous.computed.lowpass) same(previous.lowpass, out.lowpass);
}

FrameAnalyser::FrameAnalyser() : scratch_(std::make_unique<Scratch>()) {}
FrameAnalyser::~FrameAnalyser() = default;

void FrameAnalyser::analyse(const capture::Frame& frame, const AnalysisNeeds& needs, const AnalysisSettings& settings,
                            const FrameAnalysis* previous, FrameAnalysis& out, std::vector<std::uint32_t>& sums,
                            StageTimes* times) {
  Scratch& s = *scratch_;
  const capture::PixelBuffer& px = *frame.pixels;
  const double scale = std::min(1.0, static_cast<double>(settings.height) / std::max(1, px.height));
  out.width = std::max(1, static_cast<int>(px.width * scale + 0.5));
  out.height = std::max(1, static_cast<int>(px.height * scale + 0.5));
  out.scale = static_cast<float>(out.width) / static_cast<float>(std::max(1, px.width));
  AnalysisNeeds wanted = needs;
  if (wanted.flow_valid) wanted.flow_forward = wanted.flow_backward = true;  // the mask compares the two
  out.computed = wanted;
  out.mean_colour = glm::vec3(0.0f);
  make_cut_signature(px, s.cut_sums, out.cut_signature);
  score_cut(previous, settings, out);
  const int w = out.width, h = out.height;
  const int divisor = flow_divisor(h, settings);
  const cv::Size wanted_small = flow_size(w, h, divisor);
  const cv::Size small = flow_grid(wanted_small);
  const bool at_size = small == cv::Size(w, h);
  const bool stretched = small != wanted_small;
  // What this analyser kept of `previous` (its flow-size luma and flows),
  // if `previous` is what it wrote last; then `out` is what it wrote last.
  const bool continues = previous && previous == s.last_out && s.last_small == small;
  Scratch::Kept kept = continues ? s.kept : Scratch::Kept{};
  s.last_out = &out;
  s.last_small = small;
  s.kept = {};
  if (!wanted.any()) return;  // a style that reads no analysis costs none
  const cv::Mat rgb(px.height, px.width, CV_8UC3, const_cast<std::uint8_t*>(px.rgb.data()));
  const bool sized = previous && previous->width == w && previous->height == h;
  const bool full_size = w == px.width && h == px.height;

  const int now_level = s.level_parity;
  Scratch::Pass pass{wanted, settings, previous, out, w, h, divisor, small, at_size, stretched, sized, kept, now_level, times, {}, {}, {}};
  s.colour_and_luma(pass, rgb, full_size);
  if (wanted.flow_forward || wanted.flow_backward) {
    PartTimer timer(times, Stage::flow);
    s.flow(pass);
  }
  if (wanted.gradient || wanted.curvature) {
    PartTimer timer(times, Stage::gradient);
    if (wanted.gradient || divisor == 1) {  // the curvature reads them at this size too
      cv::Sobel(pass.grey, s.gx, CV_32F, 1, 0, 3);
      cv::Sobel(pass.grey, s.gy, CV_32F, 0, 1, 3);
    }
    if (wanted.gradient) s.gradient(pass);
    if (wanted.curvature) s.curvature(pass);
  }
  if (wanted.importance || wanted.colour_sums) {
    PartTimer timer(times, Stage::importance);
    s.importance(pass, sums);
  }
  if (wanted.lowpass) {
    PartTimer timer(times, Stage::lowpass);
    s.lowpass(pass);
  }
}

}  // namespace cubism::live
