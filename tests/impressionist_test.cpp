// The impressionist style: parameter curves (quadratic B-splines on uniform
// knots with one shared least-squares fit) and stroke-solids.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <glm/geometric.hpp>

#include "app/session.hpp"
#include "live/engine.hpp"
#include "render/frame_ring.hpp"
#include "render/gl_context.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/shader_library.hpp"
#include "live/frame_analyser.hpp"
#include "live/spline_fit.hpp"
#include "live/styles/impressionist.hpp"
#include "style_run.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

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

// The impressionist style on a run's engine (render's stepping), its parameters at their defaults.
struct Painter : test::StyleRun<live::ImpressionistStyle> {
  explicit Painter(const std::string& uri, const std::vector<std::string>& sets = {}) : StyleRun(uri, sets, 10, 10) {}
  void slice(double t, live::SliceBatch& batch) const {
    batch.clear();
    style.slice(t, snapshot, {engine->cube().oldest(), engine->cube().newest(), 320, 240, 320, 240}, batch);
  }
};

// synth:pan moves its content 2 px right and 1 px down a frame.
TEST(Strokes, MoveWithATranslatingClipAndLiveAsLongAsItAllows) {
  Painter painter("synth:pan?size=320x240&frames=60");
  painter.engine->step_until(40);
  const std::vector<live::Stroke> strokes = painter.style.strokes();
  ASSERT_GT(strokes.size(), 100u);
  double error = 0;
  int steps = 0;
  std::int64_t longest = 0;
  for (const live::Stroke& s : strokes) {
    longest = std::max<std::int64_t>(longest, static_cast<std::int64_t>(s.samples.size()));
    for (std::size_t i = 1; i < s.samples.size(); ++i) {
      const glm::vec2 d = s.samples[i].position - s.samples[i - 1].position;
      error += std::hypot(d.x - 2.0f, d.y - 1.0f);
      ++steps;
    }
  }
  ASSERT_GT(steps, 1000);
  EXPECT_LT(error / steps, 0.5) << "mean error of a stroke's step, px a frame";
  // Frames 0..40 were analysed: strokes seeded at 0 that stay in the picture live through all 41.
  EXPECT_EQ(longest, 41);
  const auto whole = std::count_if(strokes.begin(), strokes.end(), [](const live::Stroke& s) { return s.samples.size() == 41; });
  EXPECT_GT(whole, 500) << "most strokes of the first frame follow the pan to the end";
}

TEST(Strokes, TaperFromZeroAndNeverDrawnOutsideTheirLife) {
  Painter painter("synth:ball?size=320x240&frames=40");
  painter.engine->step_until(30);
  const std::vector<live::Stroke> strokes = painter.style.strokes();
  live::SliceBatch batch;
  for (double t : {8.0, 12.5, 15.0, 19.75}) {
    painter.slice(t, batch);
    std::size_t living = 0;
    for (const live::Stroke& s : strokes) {
      const bool inside = static_cast<double>(s.first) < t && (!s.ended || static_cast<double>(s.last()) > t) &&
                          static_cast<double>(s.last()) >= t;
      living += inside;
    }
    EXPECT_EQ(batch.sprites.size(), living) << "t " << t << ": exactly the strokes alive (strictly) at t are drawn";
  }
}

// A still picture, left half one colour and right half another, under a
// texture that moves right: strokes crossing the middle break there.
TEST(Strokes, BreakInTwoAtAColourStep) {
  live::ParamSet params;
  live::ImpressionistStyle style(3);
  style.declare(params);
  live::declare_analysis_params(params);
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::VideoCube cube(10, 10);
  live::FrameAnalyser analyser;
  std::vector<std::uint32_t> sums;
  cv::Mat texture(240, 400, CV_8UC3);
  cv::randu(texture, cv::Scalar::all(0), cv::Scalar::all(40));
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 2.0);
  for (std::int64_t n = 0; n < 30; ++n) {
    cv::Mat frame = texture(cv::Rect(60 - static_cast<int>(2 * n), 0, 320, 240)).clone();  // moves 2 px right a frame
    frame(cv::Rect(0, 0, 160, 240)) += cv::Scalar(200, 40, 40);
    frame(cv::Rect(160, 0, 160, 240)) += cv::Scalar(40, 40, 200);
    auto pixels = std::make_shared<capture::PixelBuffer>();
    pixels->resize(320, 240);
    frame.copyTo(cv::Mat(240, 320, CV_8UC3, pixels->rgb.data()));
    capture::Frame f;
    f.index = n;
    f.width = 320;
    f.height = 240;
    f.pixels = pixels;
    live::CubeSlot& slot = cube.prepare(n, std::move(f));
    analyser.analyse(slot.frame, style.needs(snapshot).analysis, live::AnalysisSettings{}, n > 0 ? &cube.slot(n - 1).analysis : nullptr,
                     slot.analysis, sums);
    cube.publish(n);
    style.ingest(cube, n, snapshot);
  }
  int breaks = 0;
  for (const live::Stroke& s : style.strokes()) {
    for (std::size_t i = 1; i < s.samples.size(); ++i)
      ASSERT_LE(glm::length(s.samples[i].colour - s.samples[i - 1].colour), 50.0f) << "no stroke spans the step";
    if (s.ended && s.samples.back().position.x > 150 && s.samples.back().position.x < 160) ++breaks;
  }
  EXPECT_GT(breaks, 20) << "strokes end at the step (x = 160) as they reach it";
}

// Noise curves wander within their amplitude and smoothly (the same knots as the curve).
TEST(Strokes, NoiseCurvesWanderWithinTheirAmplitudeAndSmoothly) {
  Painter plain("synth:ball?size=320x240&frames=30");
  Painter noisy("synth:ball?size=320x240&frames=30", {"impressionist.orientation.noise=30", "impressionist.colour.noise=20"});
  plain.engine->step_until(25);
  noisy.engine->step_until(25);
  live::SliceBatch a, b, c, d;
  plain.slice(14.3, a);  // between frames: births and ends happen on them, so the same strokes show
  noisy.slice(14.3, b);
  noisy.slice(14.4, c);
  plain.slice(14.4, d);
  ASSERT_EQ(a.sprites.size(), b.sprites.size()) << "noise moves strokes' looks, not the strokes";
  ASSERT_EQ(b.sprites.size(), c.sprites.size());
  ASSERT_EQ(c.sprites.size(), d.sprites.size());
  double turned = 0, worst_turn = 0, worst_step = 0, worst_colour = 0;
  for (std::size_t i = 0; i < a.sprites.size(); ++i) {
    double turn = std::remainder(static_cast<double>(b.sprites[i].angle - a.sprites[i].angle), M_PI);
    turned += std::abs(turn);
    worst_turn = std::max(worst_turn, std::abs(turn));
    // The noise alone (noisy minus plain) a tenth of a frame later.
    const double later = std::remainder(static_cast<double>(c.sprites[i].angle - d.sprites[i].angle), M_PI);
    worst_step = std::max(worst_step, std::abs(std::remainder(later - turn, M_PI)));
    for (int k = 0; k < 3; ++k)
      worst_colour = std::max(worst_colour, std::abs(static_cast<double>(b.sprites[i].colour[k] - a.sprites[i].colour[k])));
  }
  EXPECT_GT(turned / a.sprites.size(), 2.0 * M_PI / 180.0) << "the strokes turned";
  EXPECT_LE(worst_turn, 30.0 * M_PI / 180.0 + 1e-4) << "within the amplitude";
  EXPECT_LT(worst_step, 6.0 * M_PI / 180.0) << "a tenth of a frame later the noise has barely moved";
  EXPECT_LE(worst_colour, 20.0 / 255.0 + 1e-4);
}

// A still background keeps its strokes alive for good; what they remember stays bounded.
TEST(Strokes, LongLivedStrokesForgetWhatNoOutputTimeCanReach) {
  Painter painter("synth:ball?size=160x120&frames=400");
  painter.engine->step_until(399);
  std::size_t longest = 0, alive = 0;
  for (const live::Stroke& s : painter.style.strokes()) {
    longest = std::max(longest, s.samples.size());
    alive += !s.ended && s.first + static_cast<std::int64_t>(s.samples.size()) - 1 == 399;
  }
  EXPECT_GT(alive, 50u);
  EXPECT_LE(longest, 10u + 10u + 32u + 64u + 1u) << "the window (past + look-ahead), the curve margin and a batch";
}

TEST(Strokes, AFixedSeedPaintsTheSameFrames) {
  auto paint = [] {
    Painter painter("synth:ball?size=320x240&frames=30");
    painter.engine->step_until(25);
    live::SliceBatch batch;
    painter.slice(14.5, batch);
    return batch.sprites;
  };
  const auto a = paint(), b = paint();
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].centre, b[i].centre) << i;
    ASSERT_EQ(a[i].angle, b[i].angle) << i;
    ASSERT_EQ(a[i].colour, b[i].colour) << i;
  }
}

// Each brush atlas is a shape that covers part of its square, with inner
// detail (highlights, veins, spots, streaks), and no two are alike.
TEST(Atlases, AreShapesWithDetailAndDifferFromEachOther) {
  std::vector<std::vector<std::uint8_t>> layers;
  for (live::Pattern p : {live::Pattern::paint_stroke, live::Pattern::soft_brush, live::Pattern::jellybean,
                          live::Pattern::leaf, live::Pattern::butterfly, live::Pattern::bristle, live::Pattern::flat_brush}) {
    const std::vector<std::uint8_t> rgba = render::PatternLibrary::generate(static_cast<int>(p));
    double alpha = 0, grey = 0, grey_square = 0;
    std::size_t opaque = 0;
    for (std::size_t i = 0; i < rgba.size(); i += 4) {
      alpha += rgba[i + 3] / 255.0;
      if (rgba[i + 3] > 128) {
        grey += rgba[i];
        grey_square += static_cast<double>(rgba[i]) * rgba[i];
        ++opaque;
      }
    }
    const double coverage = alpha / (rgba.size() / 4.0);
    EXPECT_GT(coverage, 0.2) << static_cast<int>(p);
    EXPECT_LT(coverage, 0.9) << static_cast<int>(p);
    if (p != live::Pattern::soft_brush) {
      const double mean = grey / opaque, spread = std::sqrt(grey_square / opaque - mean * mean);
      EXPECT_GT(spread, 3.0) << static_cast<int>(p) << ": no inner detail";
    }
    for (const auto& other : layers) EXPECT_NE(other, rgba) << static_cast<int>(p);
    layers.push_back(rgba);
  }
  // A look at them, tinted, side by side on white (the docs keep one).
  if (const char* out = std::getenv("CUBISM_ATLAS_PNG")) {
    const int size = render::PatternLibrary::kSize;
    capture::PixelBuffer strip;
    strip.resize(size * static_cast<int>(layers.size()), size);
    const float tint[3] = {0.85f, 0.45f, 0.2f};
    for (std::size_t k = 0; k < layers.size(); ++k)
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const std::uint8_t* src = &layers[k][(static_cast<std::size_t>(y) * size + x) * 4];
          std::uint8_t* dst = &strip.rgb[(static_cast<std::size_t>(y) * strip.width + k * size + x) * 3];
          const float a = src[3] / 255.0f;
          for (int c = 0; c < 3; ++c) dst[c] = static_cast<std::uint8_t>(255.0f * (1 - a) + src[0] * tint[c] * a);
        }
    test::write_png(out, strip);
  }
}

// Paint brushes take impressionist.width; objects keep their own shape
// (a butterfly squashed to 3:1 is a smear), butterflies flapping within it.
TEST(Atlases, ObjectsKeepTheirProportionsAndButterfliesFlap) {
  const auto ratios = [](const std::string& atlas) {
    Painter painter("synth:pan?size=320x240&frames=30", {"impressionist.atlas=" + atlas});
    painter.engine->step_until(25);
    live::SliceBatch batch;
    std::vector<float> out;
    for (double t : {12.0, 13.0, 14.0, 15.0}) {
      painter.slice(t, batch);
      for (const live::Sprite& s : batch.sprites)
        if (s.size.x > 1e-4f) out.push_back(s.size.y / s.size.x);  // 320x240: y in heights, 4/3 of x's units
    }
    return out;
  };
  const float to_pixels = 240.0f / 320.0f;
  for (const auto& [atlas, shape] : {std::pair{"jellybean", 0.8f}, std::pair{"leaf", 0.65f}}) {
    const std::vector<float> r = ratios(atlas);
    ASSERT_GT(r.size(), 100u) << atlas;
    for (float v : r) ASSERT_NEAR(v * to_pixels, shape, 1e-3f) << atlas;
  }
  const std::vector<float> paint = ratios("paint");
  ASSERT_GT(paint.size(), 100u);
  for (float v : paint) ASSERT_NEAR(v * to_pixels, 0.02f / 0.06f, 1e-3f);
  const std::vector<float> butterflies = ratios("butterfly");
  ASSERT_GT(butterflies.size(), 100u);
  const auto [low, high] = std::minmax_element(butterflies.begin(), butterflies.end());
  EXPECT_LE(*high * to_pixels, 1.0f + 1e-3f);
  EXPECT_GT(*high * to_pixels, 0.9f) << "wings open";
  EXPECT_LT(*low * to_pixels, 0.5f) << "wings closing";
}

// A brush the user loads (--atlas) replaces the file atlas's default.
TEST(Atlases, AUserBrushIsLoadedAndDrawn) {
  test::TempFolder folder("atlas");
  capture::PixelBuffer brush;
  brush.resize(64, 32);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x) {
      std::uint8_t* p = &brush.rgb[(static_cast<std::size_t>(y) * 64 + x) * 3];
      p[0] = p[1] = p[2] = (x / 8 + y / 8) % 2 ? 0 : 255;  // grey: dark paints, white is clear
    }
  test::write_png(folder.path() / "checker.png", brush);
  auto paint = [&](std::string atlas_file) {
    app::SessionOptions o;
    o.input = "synth:ball?size=320x240&frames=16";
    o.style = "impressionist";
    o.sets = {"impressionist.atlas=file"};
    o.atlas_file = std::move(atlas_file);
    o.presets_folder = "/nonexistent";
    return test::rendered_frame(o, 8);  // mid-clip: at the end of a stream every stroke tapers out to the video
  };
  EXPECT_NE(paint((folder.path() / "checker.png").string()).rgb, paint("").rgb);
}

capture::PixelBuffer blurred(const capture::PixelBuffer& image) {
  capture::PixelBuffer out = image;
  const cv::Mat in(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat result(out.height, out.width, CV_8UC3, out.rgb.data());
  cv::GaussianBlur(in, result, cv::Size(0, 0), 1.5);
  return out;
}

// The look, from a committed recording. Tolerance: the image blurred by
// 1.5 px within 32 dB PSNR of the reference, and under 30 dB (raw) from the
// source frame itself (the strokes are there). The painting may differ
// stroke by stroke on another CPU (the flow's SIMD differs, like a new seed
// or another DIS preset: 34-35 dB blurred), but not in its look: the source
// video is 29.7 dB away blurred. On one machine a fixed seed repeats exactly.
TEST(ImpressionistGolden, StreetLooksAsItDid) {
  auto paint = [] {
    app::SessionResult result;
    // Frame 20, well inside the run: at its end every stroke tapers out to the video.
    const capture::PixelBuffer image = test::rendered_frame(test::street_options("impressionist", {}, 31), 20, &result);
    EXPECT_GT(result.stats.drawn_median, 500) << "strokes drawn a frame";
    return image;
  };

  const capture::PixelBuffer image = paint();
  EXPECT_EQ(paint().rgb, image.rgb) << "a fixed seed paints the same frame twice";
  const std::filesystem::path reference = test::golden_folder() / "impressionist_street.png";
  if (test::updating_golden()) test::write_png(reference, image);  // then checked like any other run
  const double db = test::psnr(blurred(image), blurred(test::read_png(reference)));
  EXPECT_GE(db, 32.0) << "differs from " << reference << " (blurred PSNR " << db << " dB)";
  // Not the video itself: render the mosaic's identity (no strokes) for the source frame.
  app::SessionOptions source;
  source.input = (test::recordings_folder() / "street-640x480.mp4").string();
  source.width = 320;
  source.height = 240;
  source.frames = 31;
  source.presets_folder = "/nonexistent";
  source.sets = {"mosaic.grid_x=1", "mosaic.grid_y=1", "mosaic.scale=1", "mosaic.scale.var=0", "mosaic.offset_x.var=0",
                 "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0", "mosaic.time_offset.var=0",
                 "mosaic.texture=none"};
  capture::PixelBuffer video;
  app::run_render(source, [&](app::FrameReport& r) {
    if (r.k == 20) video = r.target->read_back();
  });
  const double from_video = test::psnr(image, video);
  EXPECT_LT(from_video, 30.0) << "the painting is " << from_video << " dB from the video: are the strokes drawn?";
}

// Live slices while the next frame is ingested: at t it may have ingested
// floor(t) + L + 1 where render has floor(t) + L. A slice at t told L shows
// only what the frames through floor(t) + L brought (an end found by the
// next frame reaches back a taper and a frame), so both give the same
// strokes at every t, between frames too.
TEST(Strokes, ASliceToldTheLookAheadIsTheSameWhateverWasIngestedAfterIt) {
  constexpr int kLookahead = 10;
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  Painter render_like(street, {"impressionist.taper=10"});
  Painter live_like(street, {"impressionist.taper=10"});
  std::size_t compared = 0, strokes = 0;
  for (double t = 12.0; t < 40.0; t += 0.37) {
    const auto floor_t = static_cast<std::int64_t>(std::floor(t));
    render_like.engine->step_until(floor_t + kLookahead);
    live_like.engine->step_until(floor_t + kLookahead + 1);
    ASSERT_EQ(live_like.engine->cube().newest(), floor_t + kLookahead + 1);
    live::SliceContext context{render_like.engine->cube().oldest(), render_like.engine->cube().newest(), 640, 480, 640, 480};
    context.lookahead = kLookahead;
    live::SliceBatch a, b;
    render_like.style.slice(t, render_like.snapshot, context, a);
    live_like.style.slice(t, live_like.snapshot, context, b);
    ASSERT_EQ(a.sprites.size(), b.sprites.size()) << "t " << t;
    for (std::size_t i = 0; i < a.sprites.size(); ++i) {
      ASSERT_EQ(a.sprites[i].centre, b.sprites[i].centre) << "t " << t << " sprite " << i;
      ASSERT_EQ(a.sprites[i].size, b.sprites[i].size) << "t " << t << " sprite " << i;
    }
    ++compared;
    strokes += a.sprites.size();
  }
  EXPECT_GT(compared, 70u);
  EXPECT_GT(strokes, 70u * 100u) << "strokes were drawn";
}

// The frames of a committed recording, scaled to width x height.
std::vector<std::shared_ptr<capture::PixelBuffer>> recording_frames(const std::string& name, int count, int width, int height) {
  std::vector<std::shared_ptr<capture::PixelBuffer>> frames;
  auto source = test::open_source((test::recordings_folder() / name).string(), false);
  EXPECT_EQ(source->open(), "");
  while (static_cast<int>(frames.size()) < count) {
    capture::NextResult next = source->next(std::chrono::milliseconds(2000));
    if (next.status != capture::NextStatus::frame) break;
    const capture::PixelBuffer& in = *next.frame.pixels;
    auto out = std::make_shared<capture::PixelBuffer>();
    out->resize(width, height);
    cv::resize(cv::Mat(in.height, in.width, CV_8UC3, const_cast<std::uint8_t*>(in.rgb.data())),
               cv::Mat(height, width, CV_8UC3, out->rgb.data()), cv::Size(width, height), 0, 0, cv::INTER_AREA);
    frames.push_back(std::move(out));
  }
  source->close();
  EXPECT_EQ(static_cast<int>(frames.size()), count) << name;
  return frames;
}

// A hard cut, driven as render drives the style (frame t + L ingested
// before t is shown), the cut marked in the analysis as the detection
// marks it. From the first frame and from the cut on, every frame is
// painted (under 36 dB from its source: no bare video while strokes grow
// in), and no stroke of the first shot is drawn after the cut.
TEST(Strokes, ACutEndsTheOldShotsStrokesAndTheNewShotsAreThereFullyGrown) {
  std::string error;
  auto context = render::make_headless_context(error);
  ASSERT_TRUE(context) << error;
  constexpr int kWidth = 320, kHeight = 240, kLookahead = 10, kCut = 20, kFrames = 40;
  const auto street = recording_frames("street-640x480.mp4", kCut, kWidth, kHeight);
  const auto mandelbrot = recording_frames("mandelbrot-640x480.mp4", kFrames - kCut, kWidth, kHeight);
  ASSERT_FALSE(HasFailure());
  live::ParamSet params;
  live::ImpressionistStyle style(3);
  style.declare(params);
  live::declare_analysis_params(params);
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::VideoCube cube(kLookahead, kLookahead);
  live::FrameAnalyser analyser;
  std::vector<std::uint32_t> sums;
  std::vector<std::shared_ptr<capture::PixelBuffer>> sources;
  auto ingest = [&](std::int64_t n) {
    capture::Frame f;
    f.index = n;
    f.width = kWidth;
    f.height = kHeight;
    f.pixels = n < kCut ? street[static_cast<std::size_t>(n)] : mandelbrot[static_cast<std::size_t>(n - kCut)];
    live::CubeSlot& slot = cube.prepare(n, std::move(f));
    analyser.analyse(slot.frame, style.needs(snapshot).analysis, live::AnalysisSettings{},
                     n > 0 ? &cube.slot(n - 1).analysis : nullptr, slot.analysis, sums);
    slot.analysis.cut = n == kCut;
    cube.publish(n);
    style.ingest(cube, n, snapshot);
  };
  render::ShaderLibrary shaders;
  render::PatternLibrary patterns;
  render::Renderer renderer(shaders);
  render::FrameRing ring;
  render::RenderTarget target(kWidth, kHeight);
  std::int64_t ingested = -1;
  live::SliceBatch batch;
  for (std::int64_t t = 0; t + kLookahead < kFrames; ++t) {
    while (ingested < t + kLookahead) ingest(++ingested);
    ring.sync(cube);
    live::SliceContext slice_context{cube.oldest(), cube.newest(), kWidth, kHeight, kWidth, kHeight};
    slice_context.lookahead = kLookahead;
    batch.clear();
    style.slice(static_cast<double>(t), snapshot, slice_context, batch);
    renderer.draw(batch, ring, patterns, target);
    target.invalidate();
    const capture::PixelBuffer& shown = target.read_back();
    const capture::PixelBuffer& source = t < kCut ? *street[static_cast<std::size_t>(t)] : *mandelbrot[static_cast<std::size_t>(t - kCut)];
    const double db = test::psnr(shown, source);
    EXPECT_LT(db, 36.0) << "frame " << t << " is nearly its source: strokes missing";
    // After the cut only the second shot's strokes may be drawn.
    std::size_t first_shot = 0, second_shot = 0;
    for (const live::Stroke& s : style.strokes())
      if (s.first <= t && t <= s.last()) (s.first < kCut ? first_shot : second_shot) += 1;
    if (t >= kCut) {
      EXPECT_EQ(first_shot, 0u) << "frame " << t << ": a stroke of the first shot lives on after the cut";
      EXPECT_LE(batch.sprites.size(), second_shot) << "frame " << t;
    }
    if (t == 0 || t == kCut) {
      // Fully grown at a shot's first frame: every stroke there starts the
      // shot (drawn at full size, no taper in), enough to cover the frame.
      ASSERT_GT(batch.sprites.size(), 500u) << "frame " << t;
      std::size_t growing = 0;
      for (const live::Stroke& s : style.strokes()) growing += s.first <= t && t <= s.last() && !s.starts_shot;
      EXPECT_EQ(growing, 0u) << "frame " << t << ": strokes growing in at a shot's start";
    }
  }
  for (const live::Stroke& s : style.strokes())
    if (s.first < kCut) {
      EXPECT_LT(s.last(), kCut) << "stroke " << s.id << " crosses the cut";
      EXPECT_TRUE(!s.ended || s.ends_shot || s.last() < kCut - 1) << "stroke " << s.id;
    }
}

// Layered painting on footage that is detail everywhere (the Mandelbrot
// zoom): the finer layers paint only where a broad stroke would cover varied
// luma, and `detail_share` bounds each finer layer to that share of its
// seeding cells, the most varied first: fewer fine strokes, the broad layer
// untouched.
TEST(Strokes, DetailShareBoundsTheFinerLayers) {
  const std::string mandelbrot = (test::recordings_folder() / "mandelbrot-640x480.mp4").string();
  auto alive_by_layer = [&](const std::string& share) {
    Painter painter(mandelbrot, {"impressionist.detail_share=" + share});
    painter.engine->step_until(20);
    std::array<int, live::ImpressionistStyle::kMaxLayers> alive{};
    for (const live::Stroke& s : painter.style.strokes()) {
      const std::int64_t last = s.first + static_cast<std::int64_t>(s.samples.size()) - 1;
      if (s.first <= 15 && last >= 15) ++alive[static_cast<std::size_t>(s.layer)];
    }
    return alive;
  };
  const auto all = alive_by_layer("1"), some = alive_by_layer("0.2");
  EXPECT_GT(all[1], 0);
  EXPECT_GT(all[2], all[1]);  // each finer layer has smaller cells, and detail is everywhere here
  EXPECT_EQ(some[0], all[0]);
  EXPECT_LT(some[1], all[1]);
  EXPECT_LT(some[2], 0.6 * all[2]);
  EXPECT_GT(some[2], 0);
}

}  // namespace
}  // namespace cubism
