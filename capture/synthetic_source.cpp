// SyntheticSource and the frame-index pattern: deterministic procedural frames.
// Textures are built once at open(); next() only copies and draws into pooled buffers.
#include "capture/synthetic_source.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <numbers>
#include <string_view>
#include <mutex>
#include <thread>
#include <vector>

#include "capture/echo.hpp"

namespace cubism::capture {

namespace {

// ---- procedural noise: integer hashing, so the same inputs give the same pixels everywhere.

std::uint32_t mix32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

double lattice(std::int64_t ix, std::int64_t iy, std::uint32_t seed) {
  const std::uint32_t h = mix32(static_cast<std::uint32_t>(ix) * 0x9e3779b1u ^
                                mix32(static_cast<std::uint32_t>(iy) + seed * 0x85ebca77u));
  return h / 4294967296.0;
}

double fade(double t) { return t * t * (3.0 - 2.0 * t); }

// Value noise in [0, 1) with lattice spacing `cell` pixels. With wrap > 0 the
// lattice repeats every `wrap` cells, which makes a tile of wrap * cell pixels seamless.
double value_noise(double x, double y, double cell, std::int64_t wrap_x, std::int64_t wrap_y, std::uint32_t seed) {
  const double fx = x / cell;
  const double fy = y / cell;
  const std::int64_t ix = static_cast<std::int64_t>(std::floor(fx));
  const std::int64_t iy = static_cast<std::int64_t>(std::floor(fy));
  const double tx = fade(fx - static_cast<double>(ix));
  const double ty = fade(fy - static_cast<double>(iy));
  auto wrap = [](std::int64_t i, std::int64_t n) { return n > 0 ? ((i % n) + n) % n : i; };
  const std::int64_t x0 = wrap(ix, wrap_x), x1 = wrap(ix + 1, wrap_x);
  const std::int64_t y0 = wrap(iy, wrap_y), y1 = wrap(iy + 1, wrap_y);
  const double a = lattice(x0, y0, seed), b = lattice(x1, y0, seed);
  const double c = lattice(x0, y1, seed), d = lattice(x1, y1, seed);
  return (a + (b - a) * tx) * (1.0 - ty) + (c + (d - c) * tx) * ty;
}

// The same value noise on a seamless tile, tabulated: `cell` divides both tile sides.
// Building the pan tile at 1080p evaluates ten octaves on millions of pixels.
class TileOctave {
 public:
  TileOctave(int tile_w, int tile_h, int cell, std::uint32_t seed)
      : cell_(cell), nx_(tile_w / cell), ny_(tile_h / cell), lattice_(static_cast<std::size_t>(nx_) * ny_), fade_(cell) {
    for (int j = 0; j < ny_; ++j)
      for (int i = 0; i < nx_; ++i) lattice_[static_cast<std::size_t>(j) * nx_ + i] = lattice(i, j, seed);
    for (int k = 0; k < cell; ++k) fade_[k] = fade(static_cast<double>(k) / cell);
  }

  double at(int x, int y) const {
    const int ix = x / cell_, iy = y / cell_;
    const int ix1 = ix + 1 == nx_ ? 0 : ix + 1;
    const int iy1 = iy + 1 == ny_ ? 0 : iy + 1;
    const double tx = fade_[x % cell_], ty = fade_[y % cell_];
    const double* row0 = lattice_.data() + static_cast<std::size_t>(iy) * nx_;
    const double* row1 = lattice_.data() + static_cast<std::size_t>(iy1) * nx_;
    const double top = row0[ix] + (row0[ix1] - row0[ix]) * tx;
    const double bottom = row1[ix] + (row1[ix1] - row1[ix]) * tx;
    return top + (bottom - top) * ty;
  }

 private:
  int cell_, nx_, ny_;
  std::vector<double> lattice_;
  std::vector<double> fade_;
};

std::uint8_t to_byte(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

double smoothstep(double e0, double e1, double x) { return fade(std::clamp((x - e0) / (e1 - e0), 0.0, 1.0)); }

// Position on a segment of `length` for an elastic bounce: a triangle wave of `travel`.
double bounce(double travel, double length) {
  if (length <= 0.0) return 0.0;
  const double q = std::fmod(travel, 2.0 * length);
  return q < length ? q : 2.0 * length - q;
}

// ---- index pattern layout (see synthetic_source.hpp).

constexpr int kColumns = 8;
constexpr int kRows = 4;
constexpr int kCells = kColumns * kRows;
constexpr int kBits = 24;
constexpr int kParityCell = 24;
constexpr std::int64_t kIndexModulus = std::int64_t{1} << kBits;
// Marker cells 25..31: 1 white, 0 black, -1 mid grey.
constexpr std::array<int, 7> kMarkers = {1, 0, 1, 0, 1, 0, -1};

struct CellRect {
  int x0, y0, x1, y1;
};

CellRect cell_rect(int cell, int width, int height) {
  const int c = cell % kColumns;
  const int r = cell / kColumns;
  return {c * width / kColumns, r * height / kRows, (c + 1) * width / kColumns, (r + 1) * height / kRows};
}

std::uint32_t gray_code(std::int64_t index) {
  const auto v = static_cast<std::uint32_t>(((index % kIndexModulus) + kIndexModulus) % kIndexModulus);
  return v ^ (v >> 1);
}

std::int64_t from_gray(std::uint32_t g) {
  std::uint32_t v = g;
  for (std::uint32_t shift = 1; shift < 32; shift <<= 1) v ^= v >> shift;
  return v;
}

// The Gray bit that flips between index i-1 and i (i taken mod 2^24).
int bit_flipped_entering(std::int64_t i) {
  const auto v = static_cast<std::uint32_t>(((i % kIndexModulus) + kIndexModulus) % kIndexModulus);
  return v == 0 ? kBits - 1 : std::countr_zero(v);
}

// ---- URI query parsing.

bool parse_int(std::string_view text, std::int64_t& out) {
  if (text.empty()) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size();
}

bool parse_double(std::string_view text, double& out) {
  if (text.empty()) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size() && std::isfinite(out);
}

}  // namespace

std::optional<SyntheticSpec> parse_synthetic_uri(const std::string& uri, std::string& error) {
  constexpr std::string_view prefix = "synth:";
  const std::string_view text(uri);
  if (!text.starts_with(prefix)) {
    error = "not a synthetic input " + quoted(uri) + " (expected synth:NAME)";
    return std::nullopt;
  }
  const std::string_view rest = text.substr(prefix.size());
  const std::size_t question = rest.find('?');
  const std::string_view name = rest.substr(0, question);

  SyntheticSpec spec;
  spec.uri = uri;
  if (name == "ball") {
    spec.scene = SyntheticScene::ball;
  } else if (name == "pan") {
    spec.scene = SyntheticScene::pan;
  } else if (name == "index") {
    spec.scene = SyntheticScene::index;
  } else if (name == "halves") {
    spec.scene = SyntheticScene::halves;
  } else {
    error = "unknown synthetic scene " + quoted(name) + " (known: ball, pan, index, halves)";
    return std::nullopt;
  }
  if (question == std::string_view::npos) return spec;

  std::string_view query = rest.substr(question + 1);
  auto bad = [&](const std::string& why) {
    error = "bad synthetic input " + quoted(uri) + ": " + why;  // each `why` quotes what it names
    return std::nullopt;
  };
  if (query.empty()) return bad("empty query after '?'");
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) return bad("expected key=value, got " + quoted(item));
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (key == "size") {
      const std::size_t x = value.find('x');
      std::int64_t w = 0, h = 0;
      if (x == std::string_view::npos || !parse_int(value.substr(0, x), w) || !parse_int(value.substr(x + 1), h))
        return bad("size must be WxH, e.g. size=640x480");
      if (w < 32 || h < 16 || w > 8192 || h > 8192) return bad("size must be between 32x16 and 8192x8192");
      spec.width = static_cast<int>(w);
      spec.height = static_cast<int>(h);
    } else if (key == "fps") {
      double fps = 0;
      if (!parse_double(value, fps) || fps <= 0.0 || fps > 1000.0) return bad("fps must be a number in (0, 1000]");
      spec.fps = fps;
    } else if (key == "frames") {
      std::int64_t frames = 0;
      if (!parse_int(value, frames) || frames < 1) return bad("frames must be a whole number >= 1");
      spec.frames = frames;
    } else if (key == "stall_after") {
      std::int64_t frames = 0;
      if (!parse_int(value, frames) || frames < 0) return bad("stall_after must be a whole number >= 0");
      spec.stall_after = frames;
    } else if (key == "stall_seconds") {
      double seconds = 0;
      if (!parse_double(value, seconds) || seconds < 0.0) return bad("stall_seconds must be a number >= 0");
      spec.stall_seconds = seconds;
    } else if (key == "exclusive") {
      if (value != "0" && value != "1") return bad("exclusive must be 0 or 1");
      spec.exclusive = value == "1";
    } else if (key == "fail_after") {
      std::int64_t frames = 0;
      if (!parse_int(value, frames) || frames < 0) return bad("fail_after must be a whole number >= 0");
      spec.fail_after = frames;
    } else {
      return bad("unknown option " + quoted(key) + " (known: size, fps, frames, stall_after, stall_seconds, fail_after, exclusive)");
    }
  }
  return spec;
}

SyntheticSource::Ball SyntheticSource::ball_at(std::int64_t index, int width, int height) {
  Ball ball;
  ball.radius = height / 8.0;
  const double t = static_cast<double>(index);
  const double vx = width / 80.0;
  const double vy = height / 80.0;
  ball.x = ball.radius + bounce(width * 0.3 - ball.radius + vx * t, width - 2.0 * ball.radius);
  ball.y = ball.radius + bounce(height * 0.4 - ball.radius + vy * t, height - 2.0 * ball.radius);
  return ball;
}

SyntheticSource::SyntheticSource(SyntheticSpec spec, SourceOptions options)
    : spec_(std::move(spec)), options_(options), pool_(4) {}

namespace {
// The exclusive scenes open now, by URI, as the kernel keeps a camera's.
std::mutex g_exclusive_mutex;
std::vector<std::string> g_exclusive_open;
}  // namespace

std::string SyntheticSource::open() {
  if (spec_.exclusive && !open_) {
    std::lock_guard lock(g_exclusive_mutex);
    if (std::find(g_exclusive_open.begin(), g_exclusive_open.end(), spec_.uri) != g_exclusive_open.end())
      return "synthetic input " + quoted(spec_.uri) + " is busy (exclusive: open elsewhere, as a camera would be)";
    g_exclusive_open.push_back(spec_.uri);
  }
  build_background();
  pacer_.reset(spec_.fps);
  next_index_ = 0;
  stalled_ = stall_over_ = false;
  open_ = true;
  return {};
}

void SyntheticSource::close() {
  if (open_ && spec_.exclusive) {
    std::lock_guard lock(g_exclusive_mutex);
    if (auto it = std::find(g_exclusive_open.begin(), g_exclusive_open.end(), spec_.uri); it != g_exclusive_open.end())
      g_exclusive_open.erase(it);
  }
  open_ = false;
}

SourceInfo SyntheticSource::describe() const {
  SourceInfo info;
  info.uri = spec_.uri;
  info.width = spec_.width;
  info.height = spec_.height;
  info.fps = spec_.fps;
  info.frame_count = spec_.frames;
  return info;
}

NextResult SyntheticSource::next(std::chrono::milliseconds timeout) {
  NextResult result;
  if (!open_) {
    result.status = NextStatus::error;
    result.message = "synthetic input \"" + spec_.uri + "\" is not open";
    return result;
  }
  if (spec_.frames > 0 && next_index_ >= spec_.frames && !options_.loop) {
    result.status = NextStatus::end;
    return result;
  }
  if (spec_.fail_after >= 0 && next_index_ >= spec_.fail_after) {
    result.status = NextStatus::error;
    result.message = "synthetic input \"" + spec_.uri + "\" failed after " + std::to_string(spec_.fail_after) +
                     " frames (fail_after)";
    return result;
  }
  if (spec_.stall_after >= 0 && next_index_ >= spec_.stall_after && !stall_over_) {
    // Gone quiet: wait out the timeout, deliver nothing; after stall_seconds (if any), back.
    const Pacer::clock::time_point now = Pacer::clock::now();
    if (!stalled_) {
      stalled_ = true;
      stalled_since_ = now;
    }
    if (spec_.stall_seconds > 0.0 && now - stalled_since_ >= std::chrono::duration<double>(spec_.stall_seconds)) {
      stall_over_ = true;
    } else {
      std::this_thread::sleep_for(timeout);
      result.status = NextStatus::timeout;
      return result;
    }
  }
  if (options_.paced && !pacer_.wait(next_index_, timeout)) {
    result.status = NextStatus::timeout;
    return result;
  }
  std::shared_ptr<PixelBuffer> buffer = pool_.acquire(spec_.width, spec_.height);
  const std::int64_t scene_index = spec_.frames > 0 ? next_index_ % spec_.frames : next_index_;
  render(scene_index, *buffer);

  result.status = NextStatus::frame;
  result.frame.index = next_index_++;
  result.frame.capture_time_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
  result.frame.width = spec_.width;
  result.frame.height = spec_.height;
  result.frame.pixels = std::move(buffer);
  return result;
}

void SyntheticSource::build_background() {
  const int w = spec_.width;
  const int h = spec_.height;
  if (spec_.scene == SyntheticScene::ball) {
    // Muted slate/khaki value noise at three scales, under a faint checker.
    background_.resize(w, h);
    const double s = h / 240.0;
    const int checker = std::max(4, h / 6);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const double low = value_noise(x, y, 72.0 * s, 0, 0, 11);
        const double mid = value_noise(x, y, 24.0 * s, 0, 0, 12);
        const double fine = value_noise(x, y, 6.0 * s, 0, 0, 13);
        const double hue = smoothstep(0.25, 0.75, 0.7 * low + 0.3 * mid);
        const double check = ((x / checker + y / checker) % 2) ? 1.0 : 0.0;
        const double light = 0.78 + 0.12 * check + 0.14 * (mid - 0.5) + 0.16 * (fine - 0.5);
        std::uint8_t* p = background_.pixel(x, y);
        p[0] = to_byte((92.0 + (158.0 - 92.0) * hue) * light);
        p[1] = to_byte((108.0 + (146.0 - 108.0) * hue) * light);
        p[2] = to_byte((124.0 + (108.0 - 124.0) * hue) * light);
      }
    }
  } else if (spec_.scene == SyntheticScene::pan) {
    // A seamless tile, sides multiples of 256 so every lattice period divides them,
    // and at least the frame, so no frame shows a repeat.
    auto tile_side = [](int v) { return (std::max(512, v) + 255) / 256 * 256; };
    const int tw = tile_side(w);
    const int th = tile_side(h);
    background_.resize(tw, th);
    std::vector<TileOctave> octaves;
    std::vector<double> amplitudes;
    double norm = 0.0;
    double amplitude = 0.5;
    std::uint32_t seed = 21;
    for (int cell = 128; cell >= 2; cell /= 2, amplitude *= 0.8, ++seed) {
      octaves.emplace_back(tw, th, cell, seed);
      amplitudes.push_back(amplitude);
      norm += amplitude;
    }
    const TileOctave stripe_zones(tw, th, 64, 31);
    const TileOctave hue_low(tw, th, 128, 41);
    const TileOctave hue_mid(tw, th, 32, 42);
    const double stripe_fx = std::round(tw / 7.0);
    const double stripe_fy = std::round(th / 11.0);
    const double two_pi = 2.0 * std::numbers::pi;
    for (int y = 0; y < th; ++y) {
      for (int x = 0; x < tw; ++x) {
        double detail = 0.0;
        for (std::size_t o = 0; o < octaves.size(); ++o) detail += amplitudes[o] * octaves[o].at(x, y);
        detail /= norm;
        const double stripes = 0.5 + 0.5 * std::sin(two_pi * (stripe_fx * x / tw + stripe_fy * y / th));
        const double stripe_mask = smoothstep(0.45, 0.65, stripe_zones.at(x, y));
        const double hue = hue_low.at(x, y) + 0.3 * hue_mid.at(x, y);
        // Summed octaves bunch around 0.5: stretch them back to the full range.
        const double stretched = std::clamp(0.5 + 2.6 * (detail - 0.5), 0.0, 1.0);
        const double light = std::clamp(0.1 + 0.85 * stretched + 0.4 * stripe_mask * (stripes - 0.5), 0.0, 1.0);
        std::uint8_t* p = background_.pixel(x, y);
        for (int c = 0; c < 3; ++c) {
          const double tint = 0.55 + 0.45 * std::cos(two_pi * (hue + c / 3.0));
          p[c] = to_byte(255.0 * light * (0.35 + 0.65 * tint));
        }
      }
    }
  } else if (spec_.scene == SyntheticScene::halves) {
    background_.resize(w, h);
    const double s = h / 240.0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        std::uint8_t* p = background_.pixel(x, y);
        if (x < w / 2) {
          for (int c = 0; c < 3; ++c) p[c] = to_byte(255.0 * value_noise(x, y, 3.0 * s, 0, 0, 51 + static_cast<std::uint32_t>(c)));
        } else {
          p[0] = p[1] = p[2] = 128;
        }
      }
  } else {
    background_ = PixelBuffer{};
  }
}

void SyntheticSource::render(std::int64_t index, PixelBuffer& out) const {
  const int w = spec_.width;
  const int h = spec_.height;
  out.resize(w, h);
  switch (spec_.scene) {
    case SyntheticScene::index:
      draw_index_pattern(index, out);
      return;
    case SyntheticScene::halves:
      std::memcpy(out.rgb.data(), background_.rgb.data(), out.rgb.size());
      return;
    case SyntheticScene::pan: {
      const int tw = background_.width;
      const int th = background_.height;
      // Content moves by (+pan_dx, +pan_dy) per frame: pixel (x, y) shows tile (x - dx t, y - dy t).
      const std::int64_t ox = ((-static_cast<std::int64_t>(pan_dx) * index) % tw + tw) % tw;
      const std::int64_t oy = ((-static_cast<std::int64_t>(pan_dy) * index) % th + th) % th;
      for (int y = 0; y < h; ++y) {
        const std::uint8_t* row = background_.pixel(0, static_cast<int>((oy + y) % th));
        std::uint8_t* dst = out.pixel(0, y);
        int x = 0;
        int sx = static_cast<int>(ox);
        while (x < w) {
          const int run = std::min(w - x, tw - sx);
          std::memcpy(dst + static_cast<std::size_t>(x) * 3, row + static_cast<std::size_t>(sx) * 3,
                      static_cast<std::size_t>(run) * 3);
          x += run;
          sx = 0;
        }
      }
      return;
    }
    case SyntheticScene::ball: {
      std::memcpy(out.rgb.data(), background_.rgb.data(), out.rgb.size());
      const Ball ball = ball_at(index, w, h);
      const int x0 = std::max(0, static_cast<int>(std::floor(ball.x - ball.radius - 1)));
      const int x1 = std::min(w - 1, static_cast<int>(std::ceil(ball.x + ball.radius + 1)));
      const int y0 = std::max(0, static_cast<int>(std::floor(ball.y - ball.radius - 1)));
      const int y1 = std::min(h - 1, static_cast<int>(std::ceil(ball.y + ball.radius + 1)));
      // Light from the upper left; a matte sphere so the ball stays clearly red everywhere.
      const double lx = -0.4, ly = -0.5, lz = 0.768;
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const double dx = (x + 0.5 - ball.x) / ball.radius;
          const double dy = (y + 0.5 - ball.y) / ball.radius;
          const double d = std::sqrt(dx * dx + dy * dy);
          const double coverage = std::clamp((1.0 - d) * ball.radius + 0.5, 0.0, 1.0);
          if (coverage <= 0.0) continue;
          const double nz = std::sqrt(std::max(0.0, 1.0 - std::min(1.0, d * d)));
          const double shade = 0.55 + 0.45 * std::max(0.0, dx * lx + dy * ly + nz * lz);
          std::uint8_t* p = out.pixel(x, y);
          const double red[3] = {232.0 * shade, 34.0 * shade, 28.0 * shade};
          for (int c = 0; c < 3; ++c) p[c] = to_byte(p[c] + (red[c] - p[c]) * coverage);
        }
      }
      return;
    }
  }
}

void draw_index_pattern(std::int64_t index, PixelBuffer& out) {
  const std::uint32_t gray = gray_code(index);
  const bool odd = (index % 2) != 0;
  for (int cell = 0; cell < kCells; ++cell) {
    std::uint8_t level = 128;
    if (cell < kBits) {
      level = ((gray >> cell) & 1u) ? 255 : 0;
    } else if (cell == kParityCell) {
      level = odd ? 255 : 0;
    } else {
      const int marker = kMarkers[cell - kParityCell - 1];
      level = marker < 0 ? 128 : (marker ? 255 : 0);
    }
    const CellRect r = cell_rect(cell, out.width, out.height);
    for (int y = r.y0; y < r.y1; ++y) std::memset(out.pixel(r.x0, y), level, static_cast<std::size_t>(r.x1 - r.x0) * 3);
  }
}

IndexReading read_index_pattern(const std::uint8_t* rgb, int width, int height, int stride_bytes, bool bottom_up) {
  IndexReading reading;
  if (rgb == nullptr || width < 32 || height < 16 || stride_bytes < width * 3) return reading;

  // Mean and standard deviation of grey (mean of channels) over each cell's inner part.
  std::array<double, kCells> mean{};
  std::array<double, kCells> spread{};
  for (int cell = 0; cell < kCells; ++cell) {
    const CellRect r = cell_rect(cell, width, height);
    const int mx = std::max(1, (r.x1 - r.x0) / 10);
    const int my = std::max(1, (r.y1 - r.y0) / 10);
    std::int64_t sum = 0;
    std::int64_t sum_sq = 0;
    std::int64_t count = 0;
    for (int y = r.y0 + my; y < r.y1 - my; ++y) {
      const int row = bottom_up ? height - 1 - y : y;
      const std::uint8_t* p = rgb + static_cast<std::size_t>(row) * stride_bytes + static_cast<std::size_t>(r.x0 + mx) * 3;
      for (int x = r.x0 + mx; x < r.x1 - mx; ++x, p += 3) {
        const int g = p[0] + p[1] + p[2];
        sum += g;
        sum_sq += g * g;
        ++count;
      }
    }
    if (count == 0) return reading;
    const double m = static_cast<double>(sum) / count;
    mean[cell] = m / 3.0;
    spread[cell] = std::sqrt(std::max(0.0, static_cast<double>(sum_sq) / count - m * m)) / 3.0;
  }

  // Calibrate black and white from the markers, so level shifts (limited-range video) do not matter.
  double white = 0.0, black = 0.0;
  int whites = 0, blacks = 0;
  for (std::size_t i = 0; i < kMarkers.size(); ++i) {
    const double m = mean[kParityCell + 1 + i];
    if (kMarkers[i] == 1) white += m, ++whites;
    if (kMarkers[i] == 0) black += m, ++blacks;
  }
  white /= whites;
  black /= blacks;
  const double contrast = white - black;
  if (contrast < 64.0) return reading;

  std::array<double, kCells> level{};
  for (int cell = 0; cell < kCells; ++cell) {
    if (spread[cell] > 0.15 * contrast) return reading;  // not a flat cell: not a pattern
    level[cell] = (mean[cell] - black) / contrast;
  }
  for (std::size_t i = 0; i < kMarkers.size(); ++i) {
    const double expected = kMarkers[i] < 0 ? 0.5 : kMarkers[i];
    if (std::abs(level[kParityCell + 1 + i] - expected) > 0.2) return reading;
  }

  std::uint32_t gray = 0;
  int undecided = 0;
  for (int bit = 0; bit < kBits; ++bit) {
    if (level[bit] >= 0.5) gray |= 1u << bit;
    if (level[bit] > 0.2 && level[bit] < 0.8) ++undecided;
  }
  if (undecided > 1) return reading;  // a blend of two consecutive frames changes only one Gray bit
  const std::int64_t rounded = from_gray(gray);

  // How far time is from `rounded`: the parity level p is the weight of the odd frame.
  const double p = std::clamp(level[kParityCell], 0.0, 1.0);
  const double from_parity = (rounded % 2 == 0) ? p : 1.0 - p;
  // Towards which neighbour: the flip bit of that step is the one off its nominal level.
  auto deviation = [&](int bit) {
    const double nominal = ((gray >> bit) & 1u) ? 1.0 : 0.0;
    return std::abs(level[bit] - nominal);
  };
  const double forward = deviation(bit_flipped_entering(rounded + 1));
  const double backward = rounded > 0 ? deviation(bit_flipped_entering(rounded)) : 0.0;
  const bool ahead = forward >= backward;
  const double from_bits = ahead ? forward : backward;
  if (std::abs(from_parity - from_bits) > 0.3 || std::min(forward, backward) > 0.2) return reading;
  const double distance = std::clamp(0.5 * (from_parity + from_bits), 0.0, 0.5);

  reading.rounded = rounded;
  reading.time = static_cast<double>(rounded) + (ahead ? distance : -distance);
  reading.ok = true;
  return reading;
}

}  // namespace cubism::capture
