// Cubist diamonds: seeding by importance (strata, densities), the slice
// against a brute-force 3D Voronoi, temporal coherence, reseeding that
// never touches what was shown, seeds following the flow, golden images.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "app/session.hpp"
#include "live/engine.hpp"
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
  for (double blend : {0.5, 0.8}) {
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
      ASSERT_EQ(now.size(), 16u) << "frame " << f;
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
