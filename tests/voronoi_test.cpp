// Cubist diamonds: seeding by importance (strata, densities), the slice
// against a brute-force 3D Voronoi, temporal coherence, reseeding that
// never touches what was shown, seeds following the flow, cells coloured by
// the video at the slice time, shot cuts, golden images.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include <glm/geometric.hpp>

#include "app/session.hpp"
#include "live/engine.hpp"
#include "live/colour_remap.hpp"
#include "live/frame_analyser.hpp"
#include "live/styles/voronoi.hpp"
#include "render/frame_ring.hpp"
#include "render/gl_context.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/shader_library.hpp"
#include "style_run.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

constexpr int kLookahead = 10;

// The style on a run's engine (render's stepping).
struct Diamonds : test::StyleRun<live::VoronoiStyle> {
  explicit Diamonds(const std::string& uri, const std::vector<std::string>& sets = {})
      : StyleRun(uri, sets, kLookahead, 20) {}
  void slice(double t, live::SliceBatch& batch, int width, int height) const {
    batch.clear();
    style.slice(t, snapshot, {engine->cube().oldest(), engine->cube().newest(), width, height, width, height}, batch);
  }
};

// Which seed is nearest in 3D to each pixel centre, by brute force over
// `seeds` (those within `slab` of t), with the style's metric: output
// widths on both axes, time scaled by k. -1 where there is none.
std::vector<std::int64_t> nearest_seed_ids(const std::vector<live::VoronoiSeed>& seeds, double t, int slab, float k,
                                           int width, int height) {
  std::vector<std::int64_t> ids(static_cast<std::size_t>(width) * height, -1);
  const float aspect = static_cast<float>(width) / height;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const glm::vec2 p((x + 0.5f) / width, (y + 0.5f) / height / aspect);
      float best = std::numeric_limits<float>::max();
      for (const live::VoronoiSeed& s : seeds) {
        if (std::abs(s.time - t) >= slab) continue;
        const glm::vec2 d = glm::vec2(s.position.x, s.position.y / aspect) - p;
        const float z = live::VoronoiStyle::time_distance(s.time - t, k, slab);
        const float d2 = d.x * d.x + d.y * d.y + z * z;
        if (d2 < best) {
          best = d2;
          ids[static_cast<std::size_t>(y) * width + x] = static_cast<std::int64_t>(s.id);
        }
      }
    }
  return ids;
}

TEST(VoronoiSeeds, UniformBlendPutsOneSeedInEachStratumOfEqualVolume) {
  for (int count : {16, 12}) {
    Diamonds d("synth:halves?size=320x240&frames=30",
               {"voronoi.importance_blend=0", "voronoi.seeds=" + std::to_string(count)});
    d.engine->step_until(20);
    for (std::int64_t f = 5; f <= 15; ++f) {
      const live::FrameAnalysis& a = d.cube().analysis(f);
      std::vector<live::CubeBox> strata;
      live::VoronoiStyle::stratify(d.cube(), {0, a.width, 0, a.height, f, f}, count, 0.0, strata);
      ASSERT_EQ(strata.size(), static_cast<std::size_t>(count));
      double smallest = 1e18, largest = 0, longest_side = 0;
      for (const live::CubeBox& b : strata) {
        smallest = std::min(smallest, b.volume());
        largest = std::max(largest, b.volume());
        longest_side = std::max<double>(longest_side, std::max(b.x1 - b.x0, b.y1 - b.y0));
      }
      EXPECT_LE(largest - smallest, longest_side) << count << " strata: equal volumes within a pixel row";
      const std::vector<live::VoronoiSeed> seeds = d.style.seeds(f, f);
      ASSERT_EQ(seeds.size(), static_cast<std::size_t>(count));
      for (const live::CubeBox& b : strata) {
        int inside = 0;
        for (const live::VoronoiSeed& s : seeds) {
          const double x = s.position.x * a.width, y = s.position.y * a.height;
          inside += x >= b.x0 && x < b.x1 && y >= b.y0 && y < b.y1;
        }
        EXPECT_EQ(inside, 1) << "frame " << f << ", stratum at " << b.x0 << "," << b.y0;
      }
      for (const live::VoronoiSeed& s : seeds) {
        EXPECT_GE(s.time, static_cast<double>(f));
        EXPECT_LT(s.time, static_cast<double>(f + 1));
      }
    }
  }
}

TEST(VoronoiSeeds, DensitiesFollowTheImportanceOfABusyAndAFlatHalf) {
  for (double blend : {0.3, 0.5}) {  // up to 0.5: in proportion (above: HighBlendsFavourDetailMoreThanItsImportance)
    Diamonds d("synth:halves?size=320x240&frames=60",
               {"voronoi.importance_blend=" + std::to_string(blend), "voronoi.seeds=24"});
    d.engine->step_until(40);
    double left = 0, right = 0, expected_left = 0, expected_right = 0;
    for (std::int64_t f = d.cube().oldest(); f <= 40; ++f) {
      const live::FrameAnalysis& a = d.cube().analysis(f);
      const live::CubeBox whole{0, a.width, 0, a.height, f, f};
      expected_left += d.cube().importance({0, a.width / 2, 0, a.height, f, f}, whole, blend);
      expected_right += d.cube().importance({a.width / 2, a.width, 0, a.height, f, f}, whole, blend);
      for (const live::VoronoiSeed& s : d.style.seeds(f, f)) (s.position.x < 0.5f ? left : right) += 1;
    }
    const double measured = left / right, expected = expected_left / expected_right;
    EXPECT_NEAR(measured / expected, 1.0, 0.15) << "blend " << blend << ": " << left << " seeds left, " << right
                                                << " right; importance ratio " << expected;
    EXPECT_GT(expected, 1.5) << "the busy half matters more";
  }
  // The seed's colour is the local mean: grey on the flat half.
  Diamonds d("synth:halves?size=320x240&frames=20", {"voronoi.seeds=24"});
  d.engine->step_until(10);
  for (const live::VoronoiSeed& s : d.style.seeds(0, 10)) {
    if (s.position.x > 0.6f) {
      EXPECT_NEAR(s.colour.g, 128.0f, 1.0f);
    }
  }
}

// The GPU slice against a brute-force 3D Voronoi on a small frame: each
// sprite drawn in a colour that names it, each pixel read back.
TEST(VoronoiRender, EachPixelShowsItsNearestSeedIn3D) {
  std::string error;
  auto context = render::make_headless_context(error);
  ASSERT_TRUE(context) << error;
  Diamonds d((test::recordings_folder() / "street-640x480.mp4").string(), {"voronoi.seeds=40"});
  d.engine->step_until(30);
  render::ShaderLibrary shaders;
  render::PatternLibrary patterns;
  render::Renderer renderer(shaders);
  render::FrameRing ring;
  ring.sync(d.cube());
  const int width = 160, height = 120;
  render::RenderTarget target(width, height);
  for (double t : {12.0, 15.5, 18.25}) {
    live::SliceBatch batch;
    d.slice(t, batch, width, height);
    ASSERT_GT(batch.sprites.size(), 100u);
    ASSERT_LT(batch.sprites.size(), 65535u);
    for (std::size_t i = 0; i < batch.sprites.size(); ++i) {
      const std::size_t name = i + 1;  // 0 is the background: a hole
      batch.sprites[i].colour = {static_cast<float>(name & 255) / 255.0f, static_cast<float>(name >> 8) / 255.0f, 0.0f, 1.0f};
    }
    renderer.draw(batch, ring, patterns, target);
    target.invalidate();
    const capture::PixelBuffer& shown = target.read_back();
    // Brute force over the same sprites (centre, time offset): the nearest.
    const float aspect = static_cast<float>(width) / height;
    std::size_t agree = 0, holes = 0;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const glm::vec2 p((x + 0.5f) / width, (y + 0.5f) / height / aspect);
        float best = std::numeric_limits<float>::max();
        std::size_t nearest = 0;
        for (std::size_t i = 0; i < batch.sprites.size(); ++i) {
          const live::Sprite& s = batch.sprites[i];
          const glm::vec2 delta = glm::vec2(s.centre.x, s.centre.y / aspect) - p;
          const float d2 = delta.x * delta.x + delta.y * delta.y + s.distance_z * s.distance_z;
          if (d2 < best) best = d2, nearest = i + 1;
        }
        const std::uint8_t* c = shown.pixel(x, y);
        const std::size_t name = c[0] + (static_cast<std::size_t>(c[1]) << 8);
        agree += name == nearest;
        holes += name == 0;
      }
    const double share = static_cast<double>(agree) / (width * height);
    EXPECT_GE(share, 0.995) << "t " << t << ": pixels showing their nearest seed";
    EXPECT_EQ(holes, 0u) << "t " << t << ": auto_radius leaves no holes";
  }
  // A radius too small leaves holes, and the debug view paints them.
  d.set("voronoi.auto_radius=false");
  d.set("voronoi.radius=0.01");
  d.set("voronoi.show_holes=true");
  live::SliceBatch batch;
  d.slice(15.0, batch, width, height);
  renderer.draw(batch, ring, patterns, target);
  target.invalidate();
  const capture::PixelBuffer& shown = target.read_back();
  std::size_t magenta = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::uint8_t* c = shown.pixel(x, y);
      magenta += c[0] == 255 && c[1] == 0 && c[2] == 255;
    }
  EXPECT_GT(magenta, static_cast<std::size_t>(width * height / 2));
}

TEST(VoronoiCoherence, MostPixelsKeepTheirCellFromOneFrameToTheNext) {
  Diamonds d("synth:halves?size=320x240&frames=40");
  d.engine->step_until(35);
  const int slab = d.snapshot.integer(*d.params.find("voronoi.slab"));
  const float k = d.snapshot.real(*d.params.find("voronoi.time_scale"));
  double kept = 0, total = 0;
  for (double t = 10; t < 24; t += 1) {
    const std::vector<live::VoronoiSeed> seeds = d.style.seeds(static_cast<std::int64_t>(t) - slab - 1,
                                                               static_cast<std::int64_t>(t) + slab + 1);
    const auto now = nearest_seed_ids(seeds, t, slab, k, 160, 120);
    const auto next = nearest_seed_ids(seeds, t + 1, slab, k, 160, 120);
    for (std::size_t i = 0; i < now.size(); ++i) kept += now[i] == next[i];
    total += static_cast<double>(now.size());
  }
  EXPECT_GE(kept / total, 0.9) << "share of pixels in the same cell one frame later";
}

TEST(VoronoiSeeds, AChangeReseedsOnlyFramesNoOutputTimeHasDrawn) {
  Diamonds d("synth:halves?size=320x240&frames=60", {"voronoi.slab=6"});
  d.engine->step_until(30);
  const std::vector<live::VoronoiSeed> before = d.style.seeds(0, 30);
  d.set("voronoi.seeds=30");
  d.engine->step_until(31);
  // Ingesting frame N = 31 with L = 10 and slab 6: the last output time
  // that can have been shown is N - L - 1 = 20, whose slab reaches frame 26.
  const std::int64_t first_reseeded = 31 - kLookahead + 6;
  for (std::int64_t f = 10; f <= 31; ++f) {
    const std::vector<live::VoronoiSeed> now = d.style.seeds(f, f);
    std::vector<live::VoronoiSeed> then;
    for (const live::VoronoiSeed& s : before)
      if (static_cast<std::int64_t>(s.time) == f) then.push_back(s);
    if (f < first_reseeded) {
      ASSERT_EQ(now.size(), 24u) << "frame " << f;  // the default count
      for (std::size_t i = 0; i < now.size(); ++i) {
        EXPECT_EQ(now[i].id, then[i].id);
        EXPECT_EQ(now[i].position, then[i].position) << "frame " << f;
      }
    } else {
      EXPECT_EQ(now.size(), 30u) << "frame " << f << " reseeded";
    }
  }
}

TEST(VoronoiSeeds, AControlChangeLeavesEveryFrameShownBeforeItAsItWas) {
  test::TempFolder folder("voronoi-reseed");
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  std::ofstream(log) << R"({"t": 10.0, "source": "param", "name": "voronoi.seeds", "value": 40})" << "\n";
  auto frames = [&](const std::string& controls) {
    app::SessionOptions o = test::street_options("voronoi", {}, 30);
    o.width = 160;
    o.height = 120;
    o.controls_file = controls;
    std::vector<std::vector<std::uint8_t>> out;
    for (const capture::PixelBuffer& frame : test::rendered_frames(o)) out.push_back(frame.rgb);
    return out;
  };

  const auto plain = frames(""), changed = frames(log.string());
  ASSERT_EQ(plain.size(), 30u);
  ASSERT_EQ(changed.size(), 30u);
  for (std::size_t k = 0; k <= 10; ++k) EXPECT_EQ(plain[k], changed[k]) << "output frame " << k;
  std::size_t differ = 0;
  for (std::size_t k = 11; k < 30; ++k) differ += plain[k] != changed[k];
  EXPECT_GT(differ, 10u) << "the new seeds show later";
}

TEST(VoronoiFlow, SeedsFollowThePanWhenAskedTo) {
  Diamonds d("synth:pan?size=320x240&frames=40", {"voronoi.follow_flow=1"});
  d.engine->step_until(30);
  double error = 0;
  int steps = 0;
  for (const live::VoronoiSeed& s : d.style.seeds(12, 16)) {
    const double f = std::floor(s.time);
    for (int j = -4; j < 4; ++j) {
      const glm::vec2 a = d.style.position_at(s, f + j, 1.0f), b = d.style.position_at(s, f + j + 1, 1.0f);
      const glm::vec2 step_px = (b - a) * glm::vec2(320.0f, 240.0f);
      error += std::hypot(step_px.x - 2.0f, step_px.y - 1.0f);
      ++steps;
    }
    EXPECT_EQ(d.style.position_at(s, s.time, 0.0f), s.position) << "follow 0: the seed stays put";
  }
  ASSERT_GT(steps, 100);
  EXPECT_LT(error / steps, 0.5) << "mean error of a seed's step along the pan, px a frame";
}

// The seed a sprite was drawn for: the one at its centre and time offset
// (nullptr for none: a sprite that is no seed's).
const live::VoronoiSeed* seed_of(const live::Sprite& sprite, const std::vector<live::VoronoiSeed>& seeds, double t,
                                 int slab, float k) {
  for (const live::VoronoiSeed& s : seeds)
    if (std::abs(s.time - t) < slab && std::abs(s.position.x - sprite.centre.x) < 1e-5f &&
        std::abs(s.position.y - sprite.centre.y) < 1e-5f &&
        std::abs(live::VoronoiStyle::time_distance(s.time - t, k, slab) - sprite.distance_z) < 1e-6f)
      return &s;
  return nullptr;
}

// The `slice` colour of a seed at frame g, by brute force from the frames'
// pixels (analysis at full size): the mean over its box around it, frames
// g +- 2 within [first, last] (its shot).
glm::vec3 box_mean(const live::VideoCube& cube, const live::VoronoiSeed& s, std::int64_t g, std::int64_t first,
                   std::int64_t last) {
  const capture::Frame frame = cube.frame(g);
  const int w = frame.width, h = frame.height;
  EXPECT_EQ(cube.analysis(g).width, w) << "analysis at full size";
  const float px = s.position.x * w, py = s.position.y * h;
  const int x0 = std::clamp(static_cast<int>(std::floor(px - s.box.x)), 0, w - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(py - s.box.y)), 0, h - 1);
  const int x1 = std::clamp(static_cast<int>(std::ceil(px + s.box.x)), x0 + 1, w);
  const int y1 = std::clamp(static_cast<int>(std::ceil(py + s.box.y)), y0 + 1, h);
  glm::dvec3 sum(0);
  double count = 0;
  for (std::int64_t n = std::max(first, g - 2); n <= std::min(last, g + 2); ++n) {
    const capture::Frame f = cube.frame(n);
    EXPECT_TRUE(f.valid()) << "frame " << n;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const std::uint8_t* c = f.pixels->pixel(x, y);
        sum += glm::dvec3(c[0], c[1], c[2]);
        ++count;
      }
  }
  return glm::vec3(sum / count);
}

// Brute force: with voronoi.colour=slice each cell shows the low-pass
// colour of frames round(t) +- 2 around its seed, whatever frame the seed is of; with
// `seed` its seed's own colour. The same after more frames came (pure in t).
TEST(VoronoiColour, SliceShowsTheLowPassAtEachSeedAtTheSliceTime) {
  Diamonds d((test::recordings_folder() / "street-640x480.mp4").string(), {"voronoi.seeds=24", "analysis.height=480"});
  const int slab = d.snapshot.integer(*d.params.find("voronoi.slab"));
  const float k = d.snapshot.real(*d.params.find("voronoi.time_scale"));
  const int width = 320, height = 240;
  for (double t : {12.0, 15.5, 19.4, 23.6}) {
    const auto newest = static_cast<std::int64_t>(std::floor(t)) + kLookahead;  // what a slice at t may know
    d.engine->step_until(newest);
    ASSERT_EQ(d.cube().newest(), newest);
    live::SliceBatch batch;
    d.slice(t, batch, width, height);
    ASSERT_GT(batch.sprites.size(), 100u);
    const std::vector<live::VoronoiSeed> seeds = d.style.seeds(static_cast<std::int64_t>(t) - slab - 1, newest);
    const std::int64_t g = std::lround(t);
    double from_other_frames = 0, differ_from_seed = 0;
    for (const live::Sprite& sprite : batch.sprites) {
      const live::VoronoiSeed* s = seed_of(sprite, seeds, t, slab, k);
      ASSERT_NE(s, nullptr) << "t " << t << ": a sprite at " << sprite.centre.x << "," << sprite.centre.y;
      EXPECT_GE(s->box.x, 1.0f);
      const glm::vec3 expected = box_mean(d.cube(), *s, g, 0, newest);
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(sprite.colour[c] * 255.0f, expected[c], 2e-3f) << "t " << t << ", seed " << s->id << ", channel " << c;
      from_other_frames += std::floor(s->time) != std::lround(t);
      differ_from_seed += glm::length(expected - s->colour) > 8.0f;
    }
    EXPECT_GT(from_other_frames / batch.sprites.size(), 0.8) << "most seeds are of other frames than t's";
    EXPECT_GT(differ_from_seed / batch.sprites.size(), 0.1) << "the video moved under many of them";
    // Later frames change nothing at t.
    d.engine->step_until(newest + 3);
    live::SliceBatch later;
    d.slice(t, later, width, height);
    ASSERT_EQ(later.sprites.size(), batch.sprites.size());
    for (std::size_t i = 0; i < batch.sprites.size(); ++i) EXPECT_EQ(later.sprites[i].colour, batch.sprites[i].colour);
  }
  // `seed`: each cell in its seed's own colour.
  d.set("voronoi.colour=seed");
  live::SliceBatch batch;
  d.slice(23.6, batch, width, height);
  const std::vector<live::VoronoiSeed> seeds = d.style.seeds(0, d.cube().newest());
  for (const live::Sprite& sprite : batch.sprites) {
    const live::VoronoiSeed* s = seed_of(sprite, seeds, 23.6, slab, k);
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(glm::vec3(sprite.colour), live::saturate(s->colour, 1.0f) / 255.0f);
  }
}

// Above a blend of 0.5 the busy half gets more seeds than its share of the
// importance (detail favoured more strongly), and more the higher the blend.
TEST(VoronoiSeeds, HighBlendsFavourDetailMoreThanItsImportance) {
  double previous = 1.0;
  for (double blend : {0.75, 1.0}) {
    Diamonds d("synth:halves?size=320x240&frames=40",
               {"voronoi.importance_blend=" + std::to_string(blend), "voronoi.seeds=24"});
    d.engine->step_until(30);
    double left = 0, right = 0, expected_left = 0, expected_right = 0;
    for (std::int64_t f = d.cube().oldest(); f <= 30; ++f) {
      const live::FrameAnalysis& a = d.cube().analysis(f);
      const live::CubeBox whole{0, a.width, 0, a.height, f, f};
      expected_left += d.cube().importance({0, a.width / 2, 0, a.height, f, f}, whole, blend);
      expected_right += d.cube().importance({a.width / 2, a.width, 0, a.height, f, f}, whole, blend);
      for (const live::VoronoiSeed& s : d.style.seeds(f, f)) (s.position.x < 0.5f ? left : right) += 1;
    }
    // Right: the flat grey half, whose importance is only its volume's share.
    const double favour = (left / right) / (expected_left / expected_right);
    EXPECT_GT(favour, previous * 1.2) << "blend " << blend << ": " << left << " seeds left, " << right << " right";
    previous = favour;
  }
}

// A hard cut (a textured still, then a pan of another picture from frame
// 20 on, FrameAnalysis::cut set there) driven straight into the style: no
// slice from the cut on draws a seed of the old shot, none before it one of
// the new; the new shot's cells fill the picture from the cut frame (no
// holes), each coloured from its own shot, and no frame is the video.
TEST(VoronoiCuts, TheOldShotsCellsEndAtTheCutAndTheNewShotsFillTheFrame) {
  live::ParamSet params;
  live::VoronoiStyle style(7);
  style.declare(params);
  live::declare_analysis_params(params);
  ASSERT_EQ(params.set_text("voronoi.seeds=24"), "");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  const int slab = snapshot.integer(*params.find("voronoi.slab"));
  const float k = snapshot.real(*params.find("voronoi.time_scale"));
  constexpr std::int64_t kCut = 20, kFrames = 40;
  live::VideoCube cube(2 * slab + 2, kLookahead);
  live::FrameAnalyser analyser;
  std::vector<std::uint32_t> sums;
  auto before = test::open_source("synth:halves?size=320x240&frames=40", false);
  auto after = test::open_source("synth:pan?size=320x240&frames=40", false);
  const live::StyleNeeds needs = style.needs(snapshot);
  std::vector<capture::Frame> source;
  for (std::int64_t n = 0; n < kFrames; ++n) {
    capture::Frame frame = (n < kCut ? before : after)->next(std::chrono::milliseconds(1000)).frame;
    ASSERT_TRUE(frame.valid());
    frame.index = n;
    source.push_back(frame);
    live::CubeSlot& slot = cube.prepare(n, frame);
    analyser.analyse(slot.frame, needs.analysis, live::AnalysisSettings{}, n > 0 ? &cube.slot(n - 1).analysis : nullptr,
                     slot.analysis, sums);
    cube.add_sums(n, slot.analysis.width, slot.analysis.height, sums);
    slot.analysis.cut = n == kCut;
    cube.publish(n);
    style.ingest(cube, n, snapshot);
  }

  std::string error;
  auto context = render::make_headless_context(error);
  ASSERT_TRUE(context) << error;
  render::ShaderLibrary shaders;
  render::PatternLibrary patterns;
  render::Renderer renderer(shaders);
  render::FrameRing ring;
  ring.sync(cube);
  const int width = 320, height = 240;
  render::RenderTarget target(width, height);
  const std::vector<live::VoronoiSeed> seeds = style.seeds(0, kFrames - 1);
  for (double t = kCut - 4; t <= kCut + 8 && std::floor(t) + kLookahead < kFrames; t += 0.5) {
    live::SliceBatch batch;
    style.slice(t, snapshot, {cube.oldest(), cube.newest(), width, height, width, height}, batch);
    ASSERT_GT(batch.sprites.size(), 30u) << "t " << t;
    const bool new_shot = t >= kCut;
    // Colours come from t's shot: frame round(t), or floor(t) where round(t) is the other shot's.
    const std::int64_t colour_frame = new_shot || std::lround(t) < kCut ? std::lround(t) : static_cast<std::int64_t>(std::floor(t));
    for (const live::Sprite& sprite : batch.sprites) {
      const live::VoronoiSeed* s = seed_of(sprite, seeds, t, slab, k);
      ASSERT_NE(s, nullptr);
      EXPECT_EQ(s->time >= kCut, new_shot) << "t " << t << ": a seed of frame " << std::floor(s->time);
      const glm::vec3 expected = box_mean(cube, *s, colour_frame, new_shot ? kCut : 0, new_shot ? kFrames - 1 : kCut - 1);
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(sprite.colour[c] * 255.0f, expected[c], 2e-3f) << "t " << t;
    }
    batch.background = {1.0f, 0.0f, 1.0f, 1.0f};  // holes in magenta
    renderer.draw(batch, ring, patterns, target);
    target.invalidate();
    const capture::PixelBuffer& shown = target.read_back();
    std::size_t holes = 0;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const std::uint8_t* c = shown.pixel(x, y);
        holes += c[0] == 255 && c[1] == 0 && c[2] == 255;
      }
    EXPECT_EQ(holes, 0u) << "t " << t;
    if (t == std::floor(t) && t >= kCut) {
      EXPECT_LT(test::psnr(shown, *source[static_cast<std::size_t>(t)].pixels), 36.0) << "t " << t << ": no raw video";
    }
  }
}

// The look, from a committed recording: defaults, and edges with bubbles.
// Tolerance: PSNR >= 32 dB (another rasteriser may move a cell boundary by
// a pixel; a different seeding is far below: see the message); bit-exact
// repeat on one machine.
TEST(VoronoiGolden, StreetLooksAsItDid) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> looks = {
      {"voronoi_street.png", {}},
      {"voronoi_street_edges_bubbles.png", {"voronoi.edges=2", "voronoi.texture=bubbles", "voronoi.seeds=30"}}};
  for (const auto& [file, sets] : looks) {
    auto render = [&](std::uint64_t seed) {
      app::SessionOptions o = test::street_options("voronoi", sets, 21);
      o.seed = seed;
      return test::rendered_frame(o, 20);
    };
    const capture::PixelBuffer image = render(1);
    EXPECT_EQ(render(1).rgb, image.rgb) << file << ": a fixed seed draws the same frame twice";
    const std::filesystem::path reference = test::golden_folder() / file;
    if (test::updating_golden()) test::write_png(reference, image);
    const double db = test::psnr(image, test::read_png(reference));
    const double other_seed = test::psnr(render(2), image);
    EXPECT_GE(db, 32.0) << "differs from " << reference << " (PSNR " << db << " dB; another seed is " << other_seed << " dB)";
    EXPECT_LT(other_seed, 30.0) << "the tolerance must tell another seeding apart";
  }
}

}  // namespace
}  // namespace cubism
