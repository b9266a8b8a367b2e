// PatternLibrary: the procedural brush, border, paper and bubble images, and
// the impressionist's atlases (jellybeans, leaves, butterflies, bristle and flat brushes).
#include "render/pattern_library.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "live/slice_batch.hpp"

namespace cubism::render {

namespace {

float hash01(int x, int y, int salt) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 374761393u + static_cast<std::uint32_t>(y) * 668265263u +
                    static_cast<std::uint32_t>(salt) * 2246822519u;
  h = (h ^ (h >> 13)) * 1274126177u;
  h ^= h >> 16;
  return static_cast<float>(h & 0xFFFFFFu) / static_cast<float>(0xFFFFFF);
}

// Smooth value noise on a lattice of `cell` pixels, wrapping at kSize.
float value_noise(float x, float y, int cell, int salt) {
  const int period = PatternLibrary::kSize / cell;
  const float gx = x / static_cast<float>(cell), gy = y / static_cast<float>(cell);
  const int x0 = static_cast<int>(std::floor(gx)), y0 = static_cast<int>(std::floor(gy));
  float fx = gx - static_cast<float>(x0), fy = gy - static_cast<float>(y0);
  fx = fx * fx * (3 - 2 * fx);
  fy = fy * fy * (3 - 2 * fy);
  auto at = [&](int xi, int yi) { return hash01(((xi % period) + period) % period, ((yi % period) + period) % period, salt); };
  const float a = at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx;
  const float b = at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx;
  return a * (1 - fy) + b * fy;
}

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// grey and alpha of a layer at pixel (x, y); u, v in [0, 1].
void shade(int layer, int x, int y, float& grey, float& alpha) {
  const float n = static_cast<float>(PatternLibrary::kSize);
  const float u = (static_cast<float>(x) + 0.5f) / n, v = (static_cast<float>(y) + 0.5f) / n;
  const float cx = u - 0.5f, cy = v - 0.5f;
  const float r = std::sqrt(cx * cx + cy * cy) * 2.0f;  // 0 centre, 1 at the inscribed circle
  switch (static_cast<live::Pattern>(layer)) {
    case live::Pattern::soft_brush:
      grey = 1.0f;
      alpha = 1.0f - smoothstep(0.55f, 1.0f, r);
      break;
    case live::Pattern::paint_stroke: {
      // A stroke along x: ragged ends, bristle streaks along its length.
      const float along = std::abs(cx) * 2.0f, across = std::abs(cy) * 2.0f;
      const float ragged = 0.82f + 0.15f * value_noise(0, static_cast<float>(y), 16, 7);
      const float edge = 0.62f + 0.12f * value_noise(static_cast<float>(x), 0, 32, 9);
      const float body = (1.0f - smoothstep(ragged - 0.12f, ragged, along)) * (1.0f - smoothstep(edge - 0.1f, edge, across));
      const float bristles = 0.7f + 0.3f * value_noise(static_cast<float>(x) * 0.25f, static_cast<float>(y) * 4.0f, 8, 11);
      grey = bristles;
      alpha = body * (0.75f + 0.25f * bristles);
      break;
    }
    case live::Pattern::photo_border: {
      // A print's edge under multiply: a thin dark rim, a soft inner shadow, clear inside.
      const float edge = std::min(std::min(u, 1 - u), std::min(v, 1 - v));
      const float rim = smoothstep(0.004f, 0.014f, edge);
      const float shadow = 0.78f + 0.22f * smoothstep(0.014f, 0.06f, edge);
      grey = 0.18f + 0.82f * rim * shadow;
      alpha = 1.0f;
      break;
    }
    case live::Pattern::paper: {
      const float grain = 0.5f * value_noise(static_cast<float>(x), static_cast<float>(y), 4, 3) +
                          0.3f * value_noise(static_cast<float>(x), static_cast<float>(y), 16, 5) +
                          0.2f * hash01(x, y, 13);
      const float fibre = value_noise(static_cast<float>(x) * 0.2f, static_cast<float>(y) * 3.0f, 8, 17);
      grey = 0.80f + 0.16f * grain + 0.04f * fibre;
      alpha = 1.0f;
      break;
    }
    case live::Pattern::bubble: {
      // A soap bubble under multiply: clear centre, darker rim, a bright spot up left.
      const float rim = smoothstep(0.55f, 1.0f, r);
      const float hx = cx + 0.18f, hy = cy + 0.18f;
      const float highlight = std::exp(-(hx * hx + hy * hy) * 120.0f);
      grey = std::min(1.0f, 0.98f - 0.45f * rim + 0.3f * highlight);
      alpha = 1.0f - smoothstep(0.97f, 1.0f, r);
      break;
    }
    case live::Pattern::jellybean: {
      // A bent capsule with a glossy highlight near its top.
      const float ax = cx * 2.0f, ay = cy * 2.0f + 0.22f * (ax * ax - 0.4f);
      const float shape = std::pow(std::abs(ax), 4.0f) + (ay * ay) / 0.7f;
      alpha = 1.0f - smoothstep(0.82f, 1.0f, shape);
      const float hx = ax + 0.35f, hy = ay + 0.35f;
      grey = std::min(1.0f, 0.78f + 0.5f * std::exp(-(hx * hx * 6.0f + hy * hy * 40.0f)) - 0.12f * ay);
      break;
    }
    case live::Pattern::leaf: {
      // A pointed lens with a darker central vein and side veins.
      const float ax = cx * 2.0f, ay = cy * 2.0f;
      const float half_width = 0.95f * (1.0f - ax * ax);
      alpha = 1.0f - smoothstep(half_width - 0.08f, half_width, std::abs(ay));
      const float vein = std::exp(-ay * ay * 900.0f);
      const float side = std::exp(-std::pow(std::sin((ax * 6.0f - std::abs(ay) * 4.0f) * 3.14159f), 2.0f) * 30.0f);
      grey = 0.88f - 0.35f * vein - 0.15f * side * (std::abs(ay) < half_width * 0.9f ? 1.0f : 0.0f);
      break;
    }
    case live::Pattern::butterfly: {
      // Body along x; fore and hind wings either side, with eye spots.
      const float ax = cx * 2.0f, ay = std::abs(cy * 2.0f);
      auto lobe = [](float x, float y, float ox, float oy, float rx, float ry) {
        const float dx = (x - ox) / rx, dy = (y - oy) / ry;
        return dx * dx + dy * dy;
      };
      const float fore = lobe(ax, ay, 0.25f, 0.5f, 0.55f, 0.5f), hind = lobe(ax, ay, -0.35f, 0.45f, 0.4f, 0.45f);
      const float body = lobe(ax, ay, 0.0f, 0.0f, 0.8f, 0.08f);
      const float wings = std::min(fore, hind);
      alpha = std::max(1.0f - smoothstep(0.85f, 1.0f, wings), 1.0f - smoothstep(0.7f, 1.0f, body));
      const float spot = std::exp(-lobe(ax, ay, 0.32f, 0.55f, 0.16f, 0.16f) * 2.5f);
      grey = body < 1.0f ? 0.25f : 0.92f - 0.6f * spot - 0.25f * smoothstep(0.55f, 0.95f, wings);
      break;
    }
    case live::Pattern::bristle: {
      // A dry brush: streaks along x that break up towards the tail.
      const float along = std::abs(cx) * 2.0f, across = std::abs(cy) * 2.0f;
      const float streak = value_noise(static_cast<float>(x) * 0.15f, static_cast<float>(y) * 2.5f, 8, 21);
      const float dryness = smoothstep(-0.2f, 1.0f, cx * 2.0f);  // drier towards +x
      const float body = (1.0f - smoothstep(0.85f, 1.0f, along)) * (1.0f - smoothstep(0.7f, 0.9f, across));
      alpha = body * smoothstep(0.25f + 0.45f * dryness, 0.35f + 0.45f * dryness, streak);
      grey = 0.75f + 0.25f * streak;
      break;
    }
    case live::Pattern::flat_brush: {
      // A flat brush: square ends, even paint, faint streaks along x.
      const float along = std::abs(cx) * 2.0f, across = std::abs(cy) * 2.0f;
      alpha = (1.0f - smoothstep(0.9f, 0.98f, along)) * (1.0f - smoothstep(0.82f, 0.95f, across));
      grey = 0.9f + 0.1f * value_noise(static_cast<float>(x) * 0.2f, static_cast<float>(y) * 3.0f, 8, 23);
      break;
    }
    case live::Pattern::user_brush:
      shade(static_cast<int>(live::Pattern::paint_stroke), x, y, grey, alpha);
      break;
    default:
      grey = 1.0f;
      alpha = 1.0f;
  }
}

}  // namespace

std::vector<std::uint8_t> PatternLibrary::generate(int layer) {
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(kSize) * kSize * 4);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      float grey = 1.0f, alpha = 1.0f;
      shade(layer, x, y, grey, alpha);
      std::uint8_t* p = &rgba[(static_cast<std::size_t>(y) * kSize + x) * 4];
      p[0] = p[1] = p[2] = static_cast<std::uint8_t>(std::clamp(grey, 0.0f, 1.0f) * 255.0f + 0.5f);
      p[3] = static_cast<std::uint8_t>(std::clamp(alpha, 0.0f, 1.0f) * 255.0f + 0.5f);
    }
  return rgba;
}

PatternLibrary::PatternLibrary() {
  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D_ARRAY, texture_);
  const int levels = 1 + static_cast<int>(std::log2(kSize));
  glTexStorage3D(GL_TEXTURE_2D_ARRAY, levels, GL_RGBA8, kSize, kSize, kLayers);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  for (int layer = 0; layer < kLayers; ++layer) {
    const std::vector<std::uint8_t> rgba = generate(layer);
    glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, layer, kSize, kSize, 1, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  }
  glGenerateMipmap(GL_TEXTURE_2D_ARRAY);
  // One mip level, bilinear: a sixth less fill than trilinear on a software rasteriser, and the
  // brushes are soft enough that the level seams do not show.
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

std::string PatternLibrary::load_user_brush(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) return path + ": not an image OpenCV can read (a PNG with alpha is best)";
  if (image.depth() != CV_8U) return path + ": expected 8 bits a channel";
  cv::Mat bgra;
  switch (image.channels()) {
    case 1: {  // grey: dark paint on clear paper
      cv::Mat alpha = 255 - image;
      cv::Mat grey(image.size(), CV_8UC1, cv::Scalar(255));
      cv::merge(std::vector<cv::Mat>{grey, grey, grey, alpha}, bgra);
      break;
    }
    case 3: {
      cv::Mat grey, alpha;
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      alpha = 255 - grey;
      cv::Mat white(image.size(), CV_8UC1, cv::Scalar(255));
      cv::merge(std::vector<cv::Mat>{white, white, white, alpha}, bgra);
      break;
    }
    case 4: {
      std::vector<cv::Mat> planes;
      cv::split(image, planes);
      cv::Mat grey;
      cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
      cv::merge(std::vector<cv::Mat>{grey, grey, grey, planes[3]}, bgra);
      break;
    }
    default:
      return path + ": expected grey, RGB or RGBA";
  }
  cv::Mat sized;
  cv::resize(bgra, sized, cv::Size(kSize, kSize), 0, 0, cv::INTER_AREA);
  glBindTexture(GL_TEXTURE_2D_ARRAY, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, static_cast<int>(live::Pattern::user_brush), kSize, kSize, 1, GL_RGBA,
                  GL_UNSIGNED_BYTE, sized.data);  // grey in every colour channel: the order does not matter
  glGenerateMipmap(GL_TEXTURE_2D_ARRAY);
  return "";
}

PatternLibrary::~PatternLibrary() {
  if (texture_) glDeleteTextures(1, &texture_);
}

}  // namespace cubism::render
