// The output mapping (render/mapping.hpp, render/mapping_pass.hpp): the
// model's homography against a brute-force solve, the GPU pass read back
// at known points (a picture whose pixels name their own coordinates, and
// `render --mapping` of synth:index), soft edges measured across an
// overlap, masks, and broken files refused with one line.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include "app/output_mapping.hpp"
#include "app/pipeline.hpp"
#include "app/session.hpp"
#include "count_allocations.hpp"
#include "render/mapping_watch.hpp"
#include "render/gl_context.hpp"
#include "render/mapping.hpp"
#include "render/mapping_pass.hpp"
#include "render/render_target.hpp"
#include "render/shader_library.hpp"
#include "test_support.hpp"

namespace cubism::render {
namespace {

// ---- the model ----

// The homography through four point pairs by brute force: the 8x8 linear
// system of the direct linear transform (h33 = 1), Gaussian elimination
// with partial pivoting. Independent of square_to_quad's closed form.
Homography solve_homography(const std::array<MapPoint, 4>& from, const std::array<MapPoint, 4>& to) {
  double a[8][9] = {};
  for (int i = 0; i < 4; ++i) {
    const double x = from[i].x, y = from[i].y, X = to[i].x, Y = to[i].y;
    const double r0[9] = {x, y, 1, 0, 0, 0, -X * x, -X * y, X};
    const double r1[9] = {0, 0, 0, x, y, 1, -Y * x, -Y * y, Y};
    for (int k = 0; k < 9; ++k) {
      a[2 * i][k] = r0[k];
      a[2 * i + 1][k] = r1[k];
    }
  }
  for (int c = 0; c < 8; ++c) {
    int pivot = c;
    for (int r = c + 1; r < 8; ++r)
      if (std::abs(a[r][c]) > std::abs(a[pivot][c])) pivot = r;
    for (int k = 0; k < 9; ++k) std::swap(a[c][k], a[pivot][k]);
    for (int r = 0; r < 8; ++r) {
      if (r == c) continue;
      const double f = a[r][c] / a[c][c];
      for (int k = c; k < 9; ++k) a[r][k] -= f * a[c][k];
    }
  }
  Homography h;
  for (int i = 0; i < 8; ++i) h.m[static_cast<std::size_t>(i)] = a[i][8] / a[i][i];
  h.m[8] = 1.0;
  return h;
}

const std::array<MapPoint, 4> kSquare{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
const std::array<MapPoint, 4> kKeystone{{{0.12, 0.08}, {0.93, 0.17}, {0.81, 0.94}, {0.06, 0.79}}};

TEST(MappingModel, CornerPinMatchesABruteForceHomography) {
  const Homography fast = square_to_quad(kKeystone);
  const Homography slow = solve_homography(kSquare, kKeystone);
  for (std::size_t i = 0; i < 4; ++i) {
    const MapPoint p = fast.apply(kSquare[i]);
    EXPECT_NEAR(p.x, kKeystone[i].x, 1e-12);
    EXPECT_NEAR(p.y, kKeystone[i].y, 1e-12);
  }
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const MapPoint uv{unit(random), unit(random)};
    const MapPoint a = fast.apply(uv), b = slow.apply(uv);
    EXPECT_NEAR(a.x, b.x, 1e-9);
    EXPECT_NEAR(a.y, b.y, 1e-9);
    EXPECT_GT(fast.apply_homogeneous(uv)[2], 0.0);  // the pass's clip w
  }
  EXPECT_EQ(check_corner_pin(kKeystone), "");
  EXPECT_NE(check_corner_pin({{{0, 0}, {1, 0}, {0, 1}, {1, 1}}}), "");  // twisted
  EXPECT_NE(check_corner_pin({{{0, 0}, {0, 1}, {1, 1}, {1, 0}}}), "");  // turned over
  EXPECT_NE(check_corner_pin({{{0, 0}, {1, 0}, {0.4, 0.3}, {0, 1}}}), "");  // folded in
}

TEST(MappingModel, MeshIsBilinearThroughItsPoints) {
  MeshWarp mesh;
  mesh.columns = 3;
  mesh.rows = 2;
  mesh.points = {{0, 0}, {0.6, 0.1}, {1, 0}, {0, 1}, {0.4, 0.9}, {1, 1}};
  EXPECT_FALSE(mesh.identity());
  const MapPoint top = mesh.at({0.5, 0.0}), middle = mesh.at({0.25, 0.5});
  EXPECT_NEAR(top.x, 0.6, 1e-12);
  EXPECT_NEAR(top.y, 0.1, 1e-12);
  // Halfway between (0,0), (0.6,0.1), (0,1), (0.4,0.9): the mean of the four.
  EXPECT_NEAR(middle.x, (0 + 0.6 + 0 + 0.4) / 4, 1e-12);
  EXPECT_NEAR(middle.y, (0 + 0.1 + 1 + 0.9) / 4, 1e-12);
  EXPECT_TRUE(MeshWarp{}.identity());
}

// The brute force for [mesh] interpolation = "bezier": Catmull-Rom's
// spline in its matrix form (not the Bezier control points the model
// uses), the tensor product summed over the 4 x 4 points around the cell,
// the grid extended linearly beyond its edge.
MapPoint catmull_rom_brute_force(const MeshWarp& mesh, MapPoint uv) {
  auto grid = [&](int i, int j) {
    // Linear extension, one step past each edge: P(-1) = 2 P(0) - P(1).
    auto column = [&](int c, int r) {
      if (c < 0) return MapPoint{2 * mesh.point(0, r).x - mesh.point(1, r).x, 2 * mesh.point(0, r).y - mesh.point(1, r).y};
      if (c >= mesh.columns) {
        const MapPoint a = mesh.point(mesh.columns - 1, r), b = mesh.point(mesh.columns - 2, r);
        return MapPoint{2 * a.x - b.x, 2 * a.y - b.y};
      }
      return mesh.point(c, r);
    };
    if (j < 0) {
      const MapPoint a = column(i, 0), b = column(i, 1);
      return MapPoint{2 * a.x - b.x, 2 * a.y - b.y};
    }
    if (j >= mesh.rows) {
      const MapPoint a = column(i, mesh.rows - 1), b = column(i, mesh.rows - 2);
      return MapPoint{2 * a.x - b.x, 2 * a.y - b.y};
    }
    return column(i, j);
  };
  auto weights = [](double t, double w[4]) {
    w[0] = 0.5 * (-t + 2 * t * t - t * t * t);
    w[1] = 0.5 * (2 - 5 * t * t + 3 * t * t * t);
    w[2] = 0.5 * (t + 4 * t * t - 3 * t * t * t);
    w[3] = 0.5 * (-t * t + t * t * t);
  };
  const double s = uv.x * (mesh.columns - 1), t = uv.y * (mesh.rows - 1);
  const int i = std::min(static_cast<int>(s), mesh.columns - 2), j = std::min(static_cast<int>(t), mesh.rows - 2);
  double wx[4], wy[4];
  weights(s - i, wx);
  weights(t - j, wy);
  MapPoint sum;
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a < 4; ++a) {
      const MapPoint p = grid(i - 1 + a, j - 1 + b);
      sum.x += wx[a] * wy[b] * p.x;
      sum.y += wx[a] * wy[b] * p.y;
    }
  return sum;
}

MeshWarp bowed_mesh(MeshWarp::Interpolation how) {
  MeshWarp mesh;
  mesh.columns = 4;
  mesh.rows = 3;
  mesh.interpolation = how;
  mesh.points = {{0.02, 0.0}, {0.3, 0.06}, {0.7, 0.04}, {0.97, 0.01}, {0.0, 0.52}, {0.36, 0.45},
                 {0.64, 0.58}, {1.0, 0.5}, {0.05, 1.0}, {0.33, 0.93}, {0.69, 0.97}, {0.95, 1.0}};
  return mesh;
}

TEST(MappingModel, BezierMeshPassesThroughItsPointsAndIsCatmullRomBetween) {
  const MeshWarp mesh = bowed_mesh(MeshWarp::Interpolation::bezier);
  for (int j = 0; j < mesh.rows; ++j)
    for (int i = 0; i < mesh.columns; ++i) {
      const MapPoint at = mesh.at({static_cast<double>(i) / (mesh.columns - 1), static_cast<double>(j) / (mesh.rows - 1)});
      EXPECT_NEAR(at.x, mesh.point(i, j).x, 1e-12) << i << "," << j;
      EXPECT_NEAR(at.y, mesh.point(i, j).y, 1e-12) << i << "," << j;
    }
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double off_bilinear = 0.0;
  const MeshWarp bilinear = bowed_mesh(MeshWarp::Interpolation::bilinear);
  for (int k = 0; k < 500; ++k) {
    const MapPoint uv{unit(random), unit(random)};
    const MapPoint fast = mesh.at(uv), slow = catmull_rom_brute_force(mesh, uv);
    EXPECT_NEAR(fast.x, slow.x, 1e-12);
    EXPECT_NEAR(fast.y, slow.y, 1e-12);
    off_bilinear = std::max(off_bilinear, std::abs(fast.y - bilinear.at(uv).y));
  }
  EXPECT_GT(off_bilinear, 0.005);  // a curve, not the bilinear cells
  // An even grid is still the identity, bezier or not.
  MeshWarp even;
  even.columns = 3;
  even.rows = 3;
  even.interpolation = MeshWarp::Interpolation::bezier;
  even.points = {{0, 0}, {0.5, 0}, {1, 0}, {0, 0.5}, {0.5, 0.5}, {1, 0.5}, {0, 1}, {0.5, 1}, {1, 1}};
  for (int k = 0; k < 100; ++k) {
    const MapPoint uv{unit(random), unit(random)};
    EXPECT_NEAR(even.at(uv).x, uv.x, 1e-12);
    EXPECT_NEAR(even.at(uv).y, uv.y, 1e-12);
  }
}

TEST(MappingModel, OverlappingEdgesAddToOneLight) {
  const EdgeBlend right{BlendSide::right, 0.25, 2.2, 2.0}, left{BlendSide::left, 0.25, 2.2, 2.0};
  // Projector A shows its picture's right edge over B's left: A's u = 1 - w + e is B's u = e.
  for (double e = 0.0; e <= 0.25; e += 0.01) {
    const double a = right.factor({0.75 + e, 0.5}), b = left.factor({e, 0.5});
    EXPECT_NEAR(std::pow(a, 2.2) + std::pow(b, 2.2), 1.0, 1e-9) << e;
  }
  EXPECT_EQ(right.factor({0.5, 0.5}), 1.0);
  EXPECT_EQ(right.factor({1.0, 0.5}), 0.0);
}

// ---- the file ----

TEST(MappingFile, ReadsEveryTable) {
  Mapping m;
  ASSERT_EQ(parse_mapping(R"(
[corner_pin]
corners = [[0.1, 0.0], [1, 0], [0.9, 1.0], [0, 1]]
[mesh]
columns = 2
rows = 3
points = [[0, 0], [1, 0], [0, 0.5], [1, 0.4], [0, 1], [1, 1]]
[[blend]]
side = "left"
width = 0.2
gamma = 1.8
[[blend]]
side = "bottom"
width = 0.1
power = 1
[[mask]]
points = [[0.1, 0.1], [0.3, 0.1], [0.2, 0.3]]
feather = 0.01
hide = "outside"
)",
                          "m.toml", m),
            "");
  EXPECT_DOUBLE_EQ(m.corners[0].x, 0.1);
  EXPECT_DOUBLE_EQ(m.corners[2].x, 0.9);
  EXPECT_EQ(m.mesh.rows, 3);
  EXPECT_DOUBLE_EQ(m.mesh.point(1, 1).y, 0.4);
  ASSERT_EQ(m.blends.size(), 2u);
  EXPECT_EQ(m.blends[0].side, BlendSide::left);
  EXPECT_DOUBLE_EQ(m.blends[0].gamma, 1.8);
  EXPECT_DOUBLE_EQ(m.blends[1].power, 1.0);
  ASSERT_EQ(m.masks.size(), 1u);
  EXPECT_FALSE(m.masks[0].hide_inside);
  EXPECT_DOUBLE_EQ(m.masks[0].feather, 0.01);
}

TEST(MappingFile, ABrokenFileIsRefusedWithOneLineAndTheLastGoodMappingStays) {
  Mapping good;
  ASSERT_EQ(parse_mapping("[corner_pin]\ncorners = [[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]]\n", "good.toml", good),
            "");
  const struct {
    const char* text;
    const char* expected;  // the line's start: FILE:LINE:COLUMN and the key
  } broken[] = {
      {"[corner_pin]\ncorners = [[0, 0], [1, 0]\n", "m.toml:2:"},                          // TOML itself
      {"[corner_pin]\ncorners = [[0, 0], [1, 0], [1, 1]]\n", "m.toml:2:11: corner_pin.corners: 3 points"},
      {"[corner_pin]\ncorners = [[0, 0], [1, 0], [0, 1], [1, 1]]\n", "m.toml:2:11: corner_pin.corners: the corners"},
      {"[corner_pin]\ncorners = [[0, 0], [1, \"a\"], [1, 1], [0, 1]]\n", "m.toml:2:24: corner_pin.corners: expected a number"},
      {"[corner_pin]\ncorner = [[0, 0], [1, 0], [1, 1], [0, 1]]\n", "m.toml:2:1: corner_pin: unknown key \"corner\""},
      {"[mesh]\ncolumns = 3\nrows = 2\npoints = [[0, 0], [1, 0]]\n", "m.toml:4:10: mesh.points (columns x rows): 2 points, expected 6"},
      {"[mesh]\ncolumns = 1\npoints = []\n", "m.toml:2:11: mesh.columns: 1 is outside 2 .. 64"},
      {"[[blend]]\nside = \"middle\"\nwidth = 0.1\n", "m.toml:2:8: blend.side: expected"},
      {"[[blend]]\nside = \"left\"\nwidth = 0.7\n", "m.toml:3:9: blend.width: 0.7 is outside"},
      {"[[mask]]\npoints = [[0, 0], [1, 0]]\n", "m.toml:2:10: mask.points: 2 points, expected 3 to 64"},
      {"[[mask]]\npoints = [[0, 0], [1, 0], [1, 1]]\nhide = \"above\"\n", "m.toml:3:8: mask.hide: expected"},
      {"[warp]\n", "m.toml:1:2: the mapping: unknown key \"warp\""},
  };
  for (const auto& b : broken) {
    Mapping m = good;
    const std::string error = parse_mapping(b.text, "m.toml", m);
    EXPECT_EQ(error.rfind(b.expected, 0), 0u) << b.text << "\n -> " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    EXPECT_DOUBLE_EQ(m.corners[0].x, 0.1) << b.text;  // untouched
  }
  Mapping m = good;
  EXPECT_EQ(read_mapping("/nonexistent/m.toml", m), "/nonexistent/m.toml: cannot read the mapping (no such file, or no permission)");
}

// ---- the pass, on the GPU ----

class MappingPassTest : public ::testing::Test {
 protected:
  static constexpr int kWidth = 320, kHeight = 240;

  void SetUp() override {
    std::string error;
    context = make_headless_context(error);
    ASSERT_TRUE(context) << error;
    shaders = std::make_unique<ShaderLibrary>();
    source = std::make_unique<RenderTarget>(kWidth, kHeight);
    pass = std::make_unique<MappingPass>(*shaders, kWidth, kHeight);
  }

  // The source picture: pixel (x, y) (y down) holds x in red, y in green.
  void fill_coordinates() {
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(kWidth * kHeight * 4));
    for (int gl_row = 0; gl_row < kHeight; ++gl_row)
      for (int x = 0; x < kWidth; ++x) {
        const int y = kHeight - 1 - gl_row;
        std::uint8_t* p = &rgba[static_cast<std::size_t>((gl_row * kWidth + x) * 4)];
        p[0] = static_cast<std::uint8_t>(x & 255);
        p[1] = static_cast<std::uint8_t>(y & 255);
        p[2] = static_cast<std::uint8_t>(((x >> 8) << 4) | (y >> 8) | 0x80);  // 0x80: something is drawn here
        p[3] = 255;
      }
    upload(rgba);
  }
  void fill_grey(std::uint8_t value) {
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(kWidth * kHeight * 4), value);
    upload(rgba);
  }
  void upload(const std::vector<std::uint8_t>& rgba) {
    glBindTexture(GL_TEXTURE_2D, source->colour_texture());
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, kWidth, kHeight, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    glBindTexture(GL_TEXTURE_2D, 0);
  }
  const capture::PixelBuffer& draw(const Mapping& mapping) {
    pass->set_mapping(mapping);
    pass->set_nearest(true);
    return pass->apply(*source).read_back();
  }
  // The source pixel the output pixel shows, from the coordinate picture.
  static std::pair<int, int> source_pixel_at(const capture::PixelBuffer& out, int x, int y) {
    const std::uint8_t* p = out.pixel(x, y);
    return {p[0] | ((p[2] >> 4) & 7) << 8, p[1] | (p[2] & 15) << 8};
  }
  // For source pixels over the picture, where the model puts their centre
  // (`expected`), the output pixel there shows that source pixel, within one.
  template <typename Expected>
  void expect_source_pixels_land(const capture::PixelBuffer& out, Expected expected) {
    int checked = 0;
    for (int sy = 6; sy < kHeight - 6; sy += 11)
      for (int sx = 6; sx < kWidth - 6; sx += 13) {
        const MapPoint uv{(sx + 0.5) / kWidth, (sy + 0.5) / kHeight};
        const MapPoint at = expected(uv);
        const int ox = static_cast<int>(std::floor(at.x * kWidth)), oy = static_cast<int>(std::floor(at.y * kHeight));
        if (ox < 0 || oy < 0 || ox >= kWidth || oy >= kHeight) continue;
        ASSERT_NE(out.pixel(ox, oy)[2] & 0x80, 0) << "nothing drawn at " << ox << "," << oy;
        const auto [fx, fy] = source_pixel_at(out, ox, oy);
        EXPECT_LE(std::abs(fx - sx), 1) << "source " << sx << "," << sy << " expected at " << ox << "," << oy;
        EXPECT_LE(std::abs(fy - sy), 1) << "source " << sx << "," << sy << " expected at " << ox << "," << oy;
        ++checked;
      }
    EXPECT_GT(checked, 200);
  }

  std::unique_ptr<GlContext> context;
  std::unique_ptr<ShaderLibrary> shaders;
  std::unique_ptr<RenderTarget> source;
  std::unique_ptr<MappingPass> pass;
};

TEST_F(MappingPassTest, CornerPinLandsEveryPointWithinAPixel) {
  fill_coordinates();
  Mapping m;
  m.corners = kKeystone;
  const capture::PixelBuffer& out = draw(m);
  expect_source_pixels_land(out, [&](MapPoint uv) { return m.to_output(uv); });
  const Homography brute = solve_homography(kSquare, kKeystone);
  expect_source_pixels_land(out, [&](MapPoint uv) { return brute.apply(uv); });
  // The homography is per fragment (W as the clip w), not the grid's: two
  // triangles over the whole picture land every point as exactly.
  MappingPass coarse(*shaders, kWidth, kHeight, 1);
  coarse.set_mapping(m);
  coarse.set_nearest(true);
  expect_source_pixels_land(coarse.apply(*source).read_back(), [&](MapPoint uv) { return brute.apply(uv); });
  // Outside the quad: black.
  EXPECT_EQ(out.pixel(2, 2)[0] + out.pixel(2, 2)[1] + out.pixel(2, 2)[2], 0);
  EXPECT_EQ(out.pixel(kWidth - 3, kHeight - 3)[2], 0);
}

TEST_F(MappingPassTest, MeshWarpLandsEveryPointWithinAPixel) {
  fill_coordinates();
  Mapping m;
  m.mesh.columns = 3;
  m.mesh.rows = 3;
  m.mesh.points = {{0.05, 0.0}, {0.5, 0.1}, {0.95, 0.0}, {0.0, 0.5}, {0.62, 0.41}, {1.0, 0.55},
                   {0.1, 1.0},  {0.5, 0.9}, {0.9, 1.0}};
  expect_source_pixels_land(draw(m), [&](MapPoint uv) { return m.to_output(uv); });
  m.corners = kKeystone;  // the mesh inside a corner pin
  expect_source_pixels_land(draw(m), [&](MapPoint uv) { return m.to_output(uv); });
}

// The bezier mesh on the GPU: each grid point's source pixel lands where
// the point says, and between them every sampled source pixel lands where
// the brute-force Catmull-Rom puts it, within a pixel.
TEST_F(MappingPassTest, BezierMeshLandsOnItsPointsAndBetweenAsTheBruteForce) {
  fill_coordinates();
  Mapping m;
  m.mesh = bowed_mesh(MeshWarp::Interpolation::bezier);
  const capture::PixelBuffer& out = draw(m);
  for (int j = 0; j < m.mesh.rows; ++j)
    for (int i = 0; i < m.mesh.columns; ++i) {
      // The source pixel at the grid point (its centre, inside the picture).
      const int sx = std::clamp(i * kWidth / (m.mesh.columns - 1), 1, kWidth - 2);
      const int sy = std::clamp(j * kHeight / (m.mesh.rows - 1), 1, kHeight - 2);
      const MapPoint at = m.to_output({(sx + 0.5) / kWidth, (sy + 0.5) / kHeight});
      const int ox = std::clamp(static_cast<int>(std::floor(at.x * kWidth)), 0, kWidth - 1);
      const int oy = std::clamp(static_cast<int>(std::floor(at.y * kHeight)), 0, kHeight - 1);
      if ((out.pixel(ox, oy)[2] & 0x80) == 0) continue;  // a point the mesh puts off the output's edge
      const auto [fx, fy] = source_pixel_at(out, ox, oy);
      EXPECT_LE(std::abs(fx - sx), 1) << "grid point " << i << "," << j;
      EXPECT_LE(std::abs(fy - sy), 1) << "grid point " << i << "," << j;
    }
  expect_source_pixels_land(out, [&](MapPoint uv) { return catmull_rom_brute_force(m.mesh, uv); });
}

TEST_F(MappingPassTest, SoftEdgesMeasuredAcrossTheOverlapAddToOneLight) {
  fill_grey(255);
  Mapping a, b;
  a.blends = {{BlendSide::right, 0.25, 2.2, 2.0}};
  b.blends = {{BlendSide::left, 0.25, 2.2, 2.0}};
  const capture::PixelBuffer right = draw(a);  // a copy: the next draw reuses the pass's picture
  const capture::PixelBuffer left = draw(b);
  const int overlap = kWidth / 4;  // 80 pixels
  const int y = kHeight / 2;
  double worst = 0.0;
  for (int i = 0; i < overlap; ++i) {
    // A's column kWidth - overlap + i meets B's column i on the wall.
    const double va = right.pixel(kWidth - overlap + i, y)[0] / 255.0, vb = left.pixel(i, y)[0] / 255.0;
    const double model_a = a.blend_factor({(kWidth - overlap + i + 0.5) / kWidth, 0.5});
    EXPECT_NEAR(va, model_a, 1.5 / 255.0) << i;
    worst = std::max(worst, std::abs(std::pow(va, 2.2) + std::pow(vb, 2.2) - 1.0));
  }
  EXPECT_LT(worst, 0.03);  // 8-bit values: the light adds to one within a few percent
  // Before the overlap: untouched; at the very edge: nearly dark.
  EXPECT_EQ(right.pixel(kWidth - overlap - 2, y)[0], 255);
  EXPECT_LT(right.pixel(kWidth - 1, y)[0], 40);
  EXPECT_EQ(right.pixel(10, y)[1], 255);
}

TEST_F(MappingPassTest, MasksHideTheirPolygonFeatheredAsTheModelSays) {
  fill_grey(200);
  Mapping m;
  m.masks = {{{{0.3, 0.3}, {0.7, 0.3}, {0.5, 0.8}}, 0.0, true}};
  const capture::PixelBuffer hard = draw(m);
  EXPECT_EQ(hard.pixel(160, 110)[0], 0);    // inside
  EXPECT_EQ(hard.pixel(20, 20)[0], 200);    // outside
  EXPECT_EQ(hard.pixel(160, 215)[0], 200);  // below the tip
  m.masks[0].feather = 0.05;  // 12 pixels
  const capture::PixelBuffer soft = draw(m);
  int compared = 0;
  for (int y = 60; y < 200; y += 3)
    for (int x = 80; x < 240; x += 3) {
      const double expected = 200.0 * m.mask_factor({x + 0.5, y + 0.5}, kWidth, kHeight);
      EXPECT_NEAR(soft.pixel(x, y)[0], expected, 1.5) << x << "," << y;
      ++compared;
    }
  EXPECT_GT(compared, 1000);
  // Hiding the outside: only the polygon shows.
  m.masks = {{{{0.3, 0.3}, {0.7, 0.3}, {0.5, 0.8}}, 0.0, false}};
  const capture::PixelBuffer kept = draw(m);
  EXPECT_EQ(kept.pixel(160, 110)[0], 200);
  EXPECT_EQ(kept.pixel(20, 20)[0], 0);
}

}  // namespace
}  // namespace cubism::render

// ---- render --mapping, end to end ----

namespace cubism::app {
namespace {

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / ("cubism-mapping-test-" + name);
  std::ofstream(path) << text;
  return path;
}

SessionOptions index_options() {
  SessionOptions o;
  o.input = "synth:index?size=320x240";
  o.frames = 3;
  o.presets_folder = "/nonexistent";
  return o;
}

// Output frame k's pixels (the picture the outputs got).
capture::PixelBuffer frame_of(const SessionOptions& options, std::int64_t k, SessionResult& run) {
  capture::PixelBuffer image;
  run = run_render(options, [&](FrameReport& r) {
    if (r.k == k) image = r.target->read_back();
  });
  return image;
}

TEST(RenderMapping, SynthIndexThroughACornerPinLandsAtTheModelsPoints) {
  SessionResult run;
  const capture::PixelBuffer flat = frame_of(index_options(), 2, run);
  ASSERT_EQ(run.exit_code, 0) << run.error;
  SessionOptions mapped = index_options();
  mapped.mapping_file =
      write_file("pin.toml", "[corner_pin]\ncorners = [[0.12, 0.08], [0.93, 0.17], [0.81, 0.94], [0.06, 0.79]]\n").string();
  const capture::PixelBuffer warped = frame_of(mapped, 2, run);
  ASSERT_EQ(run.exit_code, 0) << run.error;
  ASSERT_EQ(warped.width, flat.width);
  render::Mapping m;
  ASSERT_EQ(render::read_mapping(mapped.mapping_file, m), "");
  // The index pattern's 8 x 4 cells, each flat: its centre lands where the model says.
  int white = 0;
  for (int row = 0; row < 4; ++row)
    for (int column = 0; column < 8; ++column) {
      const render::MapPoint uv{(column + 0.5) / 8, (row + 0.5) / 4};
      const render::MapPoint at = m.to_output(uv);
      const std::uint8_t* want = flat.pixel(static_cast<int>(uv.x * flat.width), static_cast<int>(uv.y * flat.height));
      const std::uint8_t* got = warped.pixel(static_cast<int>(at.x * warped.width), static_cast<int>(at.y * warped.height));
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], 2) << "cell " << row * 8 + column;
      white += want[0] > 128;
    }
  EXPECT_GT(white, 3);  // the markers at least: the comparison saw both colours
  EXPECT_LT(white, 29);
  EXPECT_EQ(warped.pixel(1, 1)[0] + warped.pixel(warped.width - 2, warped.height - 2)[0], 0);  // outside: black
}

TEST(RenderMapping, ABrokenMappingFileIsBadInputInOneLine) {
  SessionOptions o = index_options();
  o.mapping_file = write_file("broken.toml", "[[blend]]\nside = \"left\"\nwidth = 2\n").string();
  const SessionResult run = run_render(o, {});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(run.error, "--mapping " + o.mapping_file + ":3:9: blend.width: 2 is outside 0.001 .. 0.5");
}

}  // namespace
}  // namespace cubism::app

// ---- live --mapping: read again when the file changes ----

namespace cubism::app {
namespace {

// The picture's top-left pixel: black under a pin that leaves the corner out, the input's colour under none.
bool corner_lit(render::RenderTarget& picture) {
  picture.invalidate();
  const capture::PixelBuffer& p = picture.read_back();
  const std::uint8_t* c = p.pixel(2, 2);
  return c[0] + c[1] + c[2] > 30;
}

TEST(LiveMapping, AChangedFileIsReadAgainAndABrokenOneKeepsTheLastGoodMapping) {
  const std::filesystem::path file =
      write_file("live.toml", "[corner_pin]\ncorners = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [0.2, 0.8]]\n");
  SessionOptions o;
  o.input = "synth:halves?size=160x120&fps=25";  // grey and noise: the corner is lit unmapped
  o.style = "mosaic";
  o.window = false;
  o.fps = 25.0;
  o.lookahead = 2;
  o.past = 4;
  o.frames = 600;  // at most: the run stops once every step was seen
  o.presets_folder = "/nonexistent";
  o.osc_port = -1;
  o.midi = false;
  o.panel = false;
  o.mapping_file = file.string();
  // Steps: 0 the pin (corner dark); 1 the file broken (the pin stays: dark, for 40 frames); 2 the identity (lit).
  int step = 0;
  std::int64_t broken_at = -1;
  bool dark_first = false, dark_while_broken = true, lit_last = false;
  const SessionResult run = run_live(o, [&](FrameReport& r) {
    const bool lit = corner_lit(*r.target);
    if (step == 0 && r.k >= 5) {
      dark_first = !lit;
      std::ofstream(file) << "[corner_pin]\ncorners = [[0, 0], [1, 0]]\n";
      step = 1;
      broken_at = r.k;
    } else if (step == 1) {
      dark_while_broken = dark_while_broken && !lit;
      if (r.k >= broken_at + 40) {
        std::ofstream(file) << "[corner_pin]\ncorners = [[0, 0], [1, 0], [1, 1], [0, 1]]\n";
        step = 2;
      }
    } else if (step == 2 && lit) {
      lit_last = true;
      r.quit = true;
    }
  });
  EXPECT_EQ(run.exit_code, 0) << run.error;
  EXPECT_TRUE(dark_first);
  EXPECT_TRUE(dark_while_broken);
  EXPECT_TRUE(lit_last) << "the identity mapping was never read again";
}

}  // namespace
}  // namespace cubism::app

namespace cubism::render {
namespace {

TEST(MappingFile, TheDocumentedExampleReads) {
  Mapping m;
  EXPECT_EQ(read_mapping(std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "mapping.toml", m), "");
  EXPECT_EQ(m.mesh.columns, 3);
  EXPECT_EQ(m.blends.size(), 1u);
  EXPECT_EQ(m.masks.size(), 1u);
}

}  // namespace
}  // namespace cubism::render

namespace cubism::render {
namespace {

// Not a check: the pass's cost at 1920x1080 (run with --gtest_also_run_disabled_tests).
TEST(MappingPassCost, DISABLED_At1920x1080) {
  std::string error;
  const std::unique_ptr<GlContext> context = make_headless_context(error);
  ASSERT_TRUE(context) << error;
  ShaderLibrary shaders;
  RenderTarget picture(1920, 1080);
  picture.clear();
  MappingPass pass(shaders, 1920, 1080);
  Mapping m;
  ASSERT_EQ(read_mapping(std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "mapping.toml", m), "");
  for (const bool full : {false, true}) {
    pass.set_mapping(full ? m : Mapping{});
    pass.apply(picture);
    glFinish();
    const auto start = std::chrono::steady_clock::now();
    constexpr int kFrames = 30;
    for (int i = 0; i < kFrames; ++i) {
      pass.apply(picture);
      glFinish();
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / kFrames;
    std::printf("mapping pass at 1920x1080, %s: %.2f ms a frame (%s)\n",
                full ? "docs/mapping.toml (pin, 3x3 mesh, a blend, a mask)" : "the identity", ms,
                context->describe().c_str());
  }
}

}  // namespace
}  // namespace cubism::render

namespace cubism::render {
namespace {

TEST(MappingFile, ReadsTheMeshsInterpolation) {
  Mapping m;
  ASSERT_EQ(parse_mapping("[mesh]\ncolumns = 2\nrows = 2\ninterpolation = \"bezier\"\n"
                          "points = [[0, 0], [1, 0], [0, 1], [1, 1]]\n", "m.toml", m),
            "");
  EXPECT_EQ(m.mesh.interpolation, MeshWarp::Interpolation::bezier);
  EXPECT_EQ(parse_mapping("[mesh]\ninterpolation = \"cubic\"\npoints = [[0, 0], [1, 0], [0, 1], [1, 1]]\n", "m.toml", m),
            "m.toml:2:17: mesh.interpolation: expected \"bilinear\" or \"bezier\"");
}

// What the editor saves reads back as the same mapping: every table, a bezier mesh.
TEST(MappingFile, AWrittenMappingReadsBackTheSame) {
  Mapping m;
  ASSERT_EQ(read_mapping(std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "mapping.toml", m), "");
  m.mesh.interpolation = MeshWarp::Interpolation::bezier;
  m.mesh.points[4] = {0.1234567890123, 0.55};
  m.blends.push_back({BlendSide::top, 0.2, 1.8, 3.0});
  m.masks[0].hide_inside = false;
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "cubism-mapping-test-written.toml";
  ASSERT_EQ(write_mapping(file, m), "");
  Mapping back;
  ASSERT_EQ(read_mapping(file, back), "") << mapping_toml(m);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.corners[i].x, m.corners[i].x);
    EXPECT_EQ(back.corners[i].y, m.corners[i].y);
  }
  EXPECT_EQ(back.mesh.columns, m.mesh.columns);
  EXPECT_EQ(back.mesh.interpolation, MeshWarp::Interpolation::bezier);
  ASSERT_EQ(back.mesh.points.size(), m.mesh.points.size());
  for (std::size_t i = 0; i < m.mesh.points.size(); ++i) {
    EXPECT_EQ(back.mesh.points[i].x, m.mesh.points[i].x) << i;
    EXPECT_EQ(back.mesh.points[i].y, m.mesh.points[i].y) << i;
  }
  ASSERT_EQ(back.blends.size(), 2u);
  EXPECT_EQ(back.blends[1].side, BlendSide::top);
  EXPECT_EQ(back.blends[1].gamma, 1.8);
  ASSERT_EQ(back.masks.size(), 1u);
  EXPECT_FALSE(back.masks[0].hide_inside);
  EXPECT_EQ(back.masks[0].feather, m.masks[0].feather);
  EXPECT_EQ(back.masks[0].points.size(), m.masks[0].points.size());
  // The identity writes no tables.
  Mapping none;
  EXPECT_EQ(parse_mapping(mapping_toml(Mapping{}), "m.toml", none), "");
  EXPECT_TRUE(none.identity());
  EXPECT_EQ(write_mapping("/nonexistent/folder/m.toml", m),
            "/nonexistent/folder/m.toml: cannot write the mapping (no such folder, or no permission)");
}

// Waits (without a time limit of its own: the test's) until the watcher looked `more` times again.
void wait_for_looks(const std::function<std::uint64_t()>& looks, std::uint64_t more) {
  const std::uint64_t until = looks() + more;
  while (looks() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

// The watcher reads a changed file on its own thread: take() gives it once;
// a broken edit gives nothing (the last good mapping stays); an unchanged
// file is never read again.
TEST(MappingWatch, HandsOverAChangedFileOnceAndNothingBroken) {
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "cubism-mapping-test-watch.toml";
  std::ofstream(file) << "";
  const auto seen = std::filesystem::last_write_time(file);
  MappingWatch watch(file, "--mapping", seen, 4, std::chrono::milliseconds(5));
  wait_for_looks([&] { return watch.looks(); }, 3);
  EXPECT_EQ(watch.take(), nullptr);  // unchanged
  std::ofstream(file) << "[corner_pin]\ncorners = [[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]]\n";
  std::filesystem::last_write_time(file, seen + std::chrono::seconds(1));
  wait_for_looks([&] { return watch.looks(); }, 4);  // (read once the time held still a look)
  std::unique_ptr<PreparedMapping> read = watch.take();
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->mapping.corners[0].x, 0.1);
  EXPECT_EQ(read->grid.indices.size(), 4u * 4u * 6u);  // one mesh cell at tessellation 4
  EXPECT_EQ(watch.take(), nullptr);  // once
  watch.retire(std::move(read));
  std::ofstream(file) << "[corner_pin]\ncorners = [[0.1, 0.1]]\n";
  std::filesystem::last_write_time(file, seen + std::chrono::seconds(2));
  wait_for_looks([&] { return watch.looks(); }, 4);
  EXPECT_EQ(watch.take(), nullptr);  // broken: said, not handed over
}

}  // namespace
}  // namespace cubism::render

namespace cubism::app {
namespace {

// OutputMapping at a frame boundary: while the file stays as it is, taking
// what the watcher read allocates nothing; a changed file reaches the pass
// at the next call (its picture changes).
TEST(OutputMappingReload, AllocatesNothingWhileTheFileStaysAndTakesAChange) {
  std::string error;
  const std::unique_ptr<render::GlContext> context = render::make_headless_context(error);
  ASSERT_TRUE(context) << error;
  GpuTools tools("");
  const std::filesystem::path file = write_file("reload.toml", "[corner_pin]\ncorners = [[0.5, 0.5], [1, 0.5], [1, 1], [0.5, 1]]\n");
  OutputMapping mapping;
  ASSERT_FALSE(mapping.open(file.string()));
  mapping.attach(tools, 64, 48);
  render::RenderTarget picture(64, 48);
  glBindFramebuffer(GL_FRAMEBUFFER, picture.framebuffer());
  glClearColor(1, 1, 1, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  auto corner_lit = [&] {
    render::RenderTarget& out = mapping.apply(picture);
    out.invalidate();
    return out.read_back().pixel(2, 2)[0] > 128;
  };
  EXPECT_FALSE(corner_lit());  // the picture pinned into the bottom-right quarter
  render::wait_for_looks([&] { return mapping.looks(); }, 2);
#ifdef CUBISM_COUNTS_ALLOCATIONS
  counting_allocations = true;
  for (int i = 0; i < 100; ++i) mapping.reload_if_changed();
  counting_allocations = false;
  EXPECT_EQ(allocations, 0u);
#endif
  std::ofstream(file) << "[corner_pin]\ncorners = [[0, 0], [1, 0], [1, 1], [0, 1]]\n";
  std::filesystem::last_write_time(file, std::filesystem::last_write_time(file) + std::chrono::seconds(5));
  render::wait_for_looks([&] { return mapping.looks(); }, 4);
  mapping.reload_if_changed();
  EXPECT_TRUE(mapping.take_reloaded());
  EXPECT_FALSE(mapping.mapped());  // the identity: no pass
  EXPECT_TRUE(corner_lit());
}

}  // namespace
}  // namespace cubism::app
