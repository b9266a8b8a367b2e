// FrameAnalyser: the fields of one frame, each part only when asked for.
#include "live/frame_analyser.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <glm/geometric.hpp>
#include <opencv2/core.hpp>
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

struct FrameAnalyser::Scratch {
  cv::Ptr<cv::DISOpticalFlow> dis[3];
  cv::Mat colour_small, colour_float, colour_square, mean, mean_square;
  cv::Mat gx, gy, xx, yy, xy, bx, by, doubled_angle, xx_small, xy_small, curvature_small;
  cv::Mat landing, backward_at_landing;
  cv::Mat before_small, now_small, forward_small, backward_small, valid_small;
  cv::Mat lowpass_now, colour_half, colour_half_float, lowpass_half;
};

AnalysisSettings AnalysisParamIds::read(const ParamSnapshot& params) const {
  AnalysisSettings s;
  if (height >= 0) s.height = params.integer(height);
  if (flow_height >= 0) s.flow_height = params.integer(flow_height);
  if (flow_preset >= 0) s.flow_preset = params.integer(flow_preset);
  if (variance_radius >= 0) s.variance_radius = params.integer(variance_radius);
  if (lowpass_radius >= 0) s.lowpass_radius = params.integer(lowpass_radius);
  if (lowpass_temporal >= 0) s.lowpass_temporal = params[lowpass_temporal];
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
  ids.overlay = id("analysis.overlay");
  ids.overlay_opacity = id("analysis.overlay_opacity");
  return ids;
}

// DIS both ways between `before` and `now` (forward and backward hold their
// seeds on entry), then the forward-backward consistency of the forward flow:
// forward at p, then backward where it lands, comes back near p (fetched at
// p + f(p) by one remap), and it lands inside the frame.
void FrameAnalyser::flow_pair(cv::DISOpticalFlow& dis, const cv::Mat& before, const cv::Mat& now, cv::Mat& forward,
                              cv::Mat& backward, cv::Mat& valid) {
  Scratch& s = *scratch_;
  dis.calc(before, now, forward);
  dis.calc(now, before, backward);
  const int w = before.cols, h = before.rows;
  valid.create(h, w, CV_8UC1);
  s.landing.create(h, w, CV_32FC2);
  for (int y = 0; y < h; ++y) {
    const auto* f = forward.ptr<cv::Vec2f>(y);
    auto* q = s.landing.ptr<cv::Vec2f>(y);
    for (int x = 0; x < w; ++x) q[x] = cv::Vec2f(static_cast<float>(x) + f[x][0], static_cast<float>(y) + f[x][1]);
  }
  cv::remap(backward, s.backward_at_landing, s.landing, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const float right = static_cast<float>(w - 1), bottom = static_cast<float>(h - 1);
  for (int y = 0; y < h; ++y) {
    const auto* f = forward.ptr<cv::Vec2f>(y);
    const auto* q = s.landing.ptr<cv::Vec2f>(y);
    const auto* b = s.backward_at_landing.ptr<cv::Vec2f>(y);
    std::uint8_t* ok = valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const bool inside = q[x][0] >= 0.0f && q[x][1] >= 0.0f && q[x][0] <= right && q[x][1] <= bottom;
      const float sx = f[x][0] + b[x][0], sy = f[x][1] + b[x][1];
      const float ff = f[x][0] * f[x][0] + f[x][1] * f[x][1], bb = b[x][0] * b[x][0] + b[x][1] * b[x][1];
      ok[x] = inside && sx * sx + sy * sy <= 0.01f * (ff + bb) + 0.5f ? 1 : 0;
    }
  }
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
  out.computed = needs;
  if (!needs.any()) return;  // a style that reads no analysis costs none
  const int w = out.width, h = out.height;
  const cv::Mat rgb(px.height, px.width, CV_8UC3, const_cast<std::uint8_t*>(px.rgb.data()));
  const bool sized = previous && previous->width == w && previous->height == h;

  // Luma and colour at analysis resolution (8-bit; each part converts what it needs).
  cv::Mat grey = view(out.grey, w, h, CV_8UC1);
  if (w != px.width || h != px.height) {
    cv::resize(rgb, s.colour_small, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  } else {
    rgb.copyTo(s.colour_small);
  }
  cv::cvtColor(s.colour_small, grey, cv::COLOR_RGB2GRAY);
  const cv::Scalar mean = cv::mean(s.colour_small);
  out.mean_colour = glm::vec3(mean[0], mean[1], mean[2]);

  if (needs.flow) {
    PartTimer timer(times, Stage::flow);
    cv::Mat forward = view(out.flow_forward, w, h, CV_32FC2);
    cv::Mat backward = view(out.flow_backward, w, h, CV_32FC2);
    cv::Mat valid = view(out.flow_valid, w, h, CV_8UC1);
    const bool has_previous = sized && previous->computed.flow && !previous->grey.empty();
    if (!has_previous) {
      forward.setTo(cv::Scalar::all(0));
      backward.setTo(cv::Scalar::all(0));
      valid.setTo(cv::Scalar::all(0));
    } else {
      const int preset = std::clamp(settings.flow_preset, 0, 2);
      if (!s.dis[preset]) s.dis[preset] = cv::DISOpticalFlow::create(kDisPresets[preset]);
      cv::DISOpticalFlow& dis = *s.dis[preset];
      dis.setUseSpatialPropagation(true);
      const cv::Mat before(h, w, CV_8UC1, const_cast<std::uint8_t*>(previous->grey.data()));
      const cv::Mat previous_forward(h, w, CV_32FC2, const_cast<glm::vec2*>(previous->flow_forward.data()));
      const cv::Mat previous_backward(h, w, CV_32FC2, const_cast<glm::vec2*>(previous->flow_backward.data()));
      // The flow is computed at most analysis.flow_height rows, at a whole
      // fraction of the analysis size (1/2, 1/3 ...), and scaled up: flow
      // fields are smooth, and DIS's cost grows faster than its area.
      const int divisor = std::max(1, (h + settings.flow_height - 1) / std::max(1, settings.flow_height));
      const double flow_scale = 1.0 / divisor;
      if (divisor == 1) {
        // Seeded with the previous pair's flow (DIS takes a same-sized CV_32FC2 input as its start).
        previous_forward.copyTo(forward);
        previous_backward.copyTo(backward);
        flow_pair(dis, before, grey, forward, backward, valid);
      } else {
        const cv::Size small(std::max(8, static_cast<int>(w * flow_scale + 0.5)), std::max(8, static_cast<int>(h * flow_scale + 0.5)));
        const double down = static_cast<double>(small.width) / w, up = 1.0 / down;
        cv::resize(before, s.before_small, small, 0, 0, cv::INTER_AREA);
        cv::resize(grey, s.now_small, small, 0, 0, cv::INTER_AREA);
        cv::resize(previous_forward, s.forward_small, small, 0, 0, cv::INTER_AREA);
        cv::resize(previous_backward, s.backward_small, small, 0, 0, cv::INTER_AREA);
        s.forward_small *= down;
        s.backward_small *= down;
        flow_pair(dis, s.before_small, s.now_small, s.forward_small, s.backward_small, s.valid_small);
        cv::resize(s.forward_small, forward, forward.size(), 0, 0, cv::INTER_LINEAR);
        cv::resize(s.backward_small, backward, backward.size(), 0, 0, cv::INTER_LINEAR);
        forward *= up;
        backward *= up;
        cv::resize(s.valid_small, valid, valid.size(), 0, 0, cv::INTER_NEAREST);
      }
    }
  }

  if (needs.gradient) {
    PartTimer timer(times, Stage::gradient);
    cv::Sobel(grey, s.gx, CV_32F, 1, 0, 3);
    cv::Sobel(grey, s.gy, CV_32F, 0, 1, 3);
    cv::Mat magnitude = view(out.magnitude, w, h, CV_32FC1);
    cv::Mat orientation = view(out.orientation, w, h, CV_32FC1);
    cv::magnitude(s.gx, s.gy, magnitude);
    // Orientation: along the edge, the gradient's angle turned a quarter, folded into [0, pi).
    cv::phase(s.gx, s.gy, orientation);  // [0, 2 pi), vectorised (about 0.3 degrees)
    constexpr float kPi = static_cast<float>(M_PI);
    for (int y = 0; y < h; ++y) {
      float* o = orientation.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        float angle = o[x] + 0.5f * kPi;
        angle -= angle >= kPi ? kPi : 0.0f;
        angle -= angle >= kPi ? kPi : 0.0f;
        o[x] = angle;
      }
    }
    // Curvature: the doubled-angle structure vector (gx^2 - gy^2, 2 gx gy),
    // smoothed over 5x5, gives a stable direction; its change one pixel along
    // the edge either way, halved, is the change of orientation per pixel.
    cv::multiply(s.gx, s.gx, s.xx);
    cv::multiply(s.gy, s.gy, s.yy);
    cv::multiply(s.gx, s.gy, s.xy, 2.0);
    cv::subtract(s.xx, s.yy, s.xx);
    // Curvature comes from a 5x5-smoothed field: above analysis.flow_height
    // rows it is computed at the flow's whole fraction of the size (the
    // smoothing shrinks with it) and scaled up, values per analysis pixel.
    const int divisor = std::max(1, (h + settings.flow_height - 1) / std::max(1, settings.flow_height));
    int cw = w, ch = h;
    if (divisor == 1) {
      cv::blur(s.xx, s.bx, cv::Size(5, 5));
      cv::blur(s.xy, s.by, cv::Size(5, 5));
    } else {
      cw = std::max(8, w / divisor);
      ch = std::max(8, h / divisor);
      cv::resize(s.xx, s.xx_small, cv::Size(cw, ch), 0, 0, cv::INTER_AREA);
      cv::resize(s.xy, s.xy_small, cv::Size(cw, ch), 0, 0, cv::INTER_AREA);
      const int k = std::max(3, (5 / divisor) | 1);
      cv::blur(s.xx_small, s.bx, cv::Size(k, k));
      cv::blur(s.xy_small, s.by, cv::Size(k, k));
    }
    cv::phase(s.bx, s.by, s.doubled_angle);  // twice the smoothed gradient angle, [0, 2 pi)
    cv::Mat curvature = view(out.curvature, w, h, CV_32FC1);
    cv::Mat curvature_at = divisor == 1 ? curvature : (s.curvature_small.create(ch, cw, CV_32FC1), s.curvature_small);
    // The edge tangent, quantised to one of four neighbour directions (its
    // sign does not matter: both sides are read), from the doubled angle a:
    // tangent = a / 2 + pi / 2, modulo pi.
    static constexpr int kStep[4][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}};
    static constexpr float kStepLength[4] = {1.0f, static_cast<float>(M_SQRT2), 1.0f, static_cast<float>(M_SQRT2)};
    constexpr float kSector = 4.0f / kPi;  // quarter-pi sectors per radian
    const float per_pixel = 1.0f / static_cast<float>(divisor);
    for (int y = 0; y < ch; ++y) {
      const float* bx = s.bx.ptr<float>(y);
      const float* by = s.by.ptr<float>(y);
      const float* a = s.doubled_angle.ptr<float>(y);
      float* k = curvature_at.ptr<float>(y);
      for (int x = 0; x < cw; ++x) {
        if (bx[x] * bx[x] + by[x] * by[x] <= 1e-12f) {  // flat: no direction
          k[x] = 0.0f;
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
        k[x] = std::abs(change) * 0.25f / kStepLength[sector] * per_pixel;
      }
    }
    if (divisor != 1) cv::resize(s.curvature_small, curvature, curvature.size(), 0, 0, cv::INTER_LINEAR);
  }

  if (needs.importance || needs.colour_sums) {
    PartTimer timer(times, Stage::importance);
    {
      const int r = std::max(1, settings.variance_radius);
      const cv::Size window(2 * r + 1, 2 * r + 1);
      // var = E[c^2] - E[c]^2 over the window per channel, averaged over R,
      // G, B; both box filters read the 8-bit colour (integer row sums).
      cv::boxFilter(s.colour_small, s.mean, CV_32F, window, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
      cv::sqrBoxFilter(s.colour_small, s.mean_square, CV_32F, window, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
      cv::Mat variance = view(out.variance, w, h, CV_32FC1);
      for (int y = 0; y < h; ++y) {
        const auto* m = s.mean.ptr<cv::Vec3f>(y);
        const auto* q = s.mean_square.ptr<cv::Vec3f>(y);
        float* v = variance.ptr<float>(y);
        for (int x = 0; x < w; ++x)
          v[x] = std::max(0.0f, ((q[x][0] + q[x][1] + q[x][2]) -
                                 (m[x][0] * m[x][0] + m[x][1] * m[x][1] + m[x][2] * m[x][2])) / 3.0f);
      }
    }
    // The summed-area values (its layer is added by the cube: Stage::sat).
    sums.resize(static_cast<std::size_t>(w) * h * 4);
    for (int y = 0; y < h; ++y) {
      const float* v = out.variance.data() + static_cast<std::size_t>(y) * w;
      const auto* c = s.colour_small.ptr<cv::Vec3b>(y);
      std::uint32_t* o = sums.data() + static_cast<std::size_t>(y) * w * 4;
      for (int x = 0; x < w; ++x) {
        o[4 * x + 0] = static_cast<std::uint32_t>(std::min(v[x], 4.0e9f) + 0.5f);  // rounded, v >= 0
        o[4 * x + 1] = c[x][0];
        o[4 * x + 2] = c[x][1];
        o[4 * x + 3] = c[x][2];
      }
    }
  }

  if (needs.lowpass) {
    PartTimer timer(times, Stage::lowpass);
    cv::Mat lowpass = view(out.lowpass, w, h, CV_32FC3);
    const int r = settings.lowpass_radius;
    if (r >= 4 && w >= 16 && h >= 16) {
      // Low-pass by definition: blurred at half size (half the radius) and scaled up, a quarter of the work.
      cv::resize(s.colour_small, s.colour_half, cv::Size(w / 2, h / 2), 0, 0, cv::INTER_AREA);
      s.colour_half.convertTo(s.colour_half_float, CV_32FC3);
      const int half = r / 2;
      cv::GaussianBlur(s.colour_half_float, s.lowpass_half, cv::Size(2 * half + 1, 2 * half + 1), half / 2.0, 0,
                       cv::BORDER_REFLECT);
      cv::resize(s.lowpass_half, s.lowpass_now, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
    } else if (r > 0) {
      s.colour_small.convertTo(s.colour_float, CV_32FC3);
      cv::GaussianBlur(s.colour_float, s.lowpass_now, cv::Size(2 * r + 1, 2 * r + 1), r / 2.0, 0, cv::BORDER_REFLECT);
    } else {
      s.colour_small.convertTo(s.lowpass_now, CV_32FC3);
    }
    const double keep = std::clamp(settings.lowpass_temporal, 0.0, 0.95);
    if (keep > 0 && sized && previous->computed.lowpass) {
      const cv::Mat before(h, w, CV_32FC3, const_cast<glm::vec3*>(previous->lowpass.data()));
      cv::addWeighted(before, keep, s.lowpass_now, 1.0 - keep, 0.0, lowpass);
    } else {
      s.lowpass_now.copyTo(lowpass);
    }
  }
}

}  // namespace cubism::live
