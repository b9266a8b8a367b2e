// The renderer's own paths, headless GL: the blitted video background
// against the drawn one, and batch order across the sprite programs.
#include <gtest/gtest.h>

#include <cmath>

#include "live/video_cube.hpp"
#include "render/frame_ring.hpp"
#include "render/gl_context.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/shader_library.hpp"
#include "test_support.hpp"

namespace cubism::render {
namespace {

// A frame no flip or mirror leaves unchanged: red grows to the right,
// green downward, blue with the frame index.
capture::Frame gradient_frame(std::int64_t index, int width, int height) {
  auto pixels = std::make_shared<capture::PixelBuffer>();
  pixels->resize(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      std::uint8_t* p = pixels->pixel(x, y);
      p[0] = static_cast<std::uint8_t>(x * 255 / (width - 1));
      p[1] = static_cast<std::uint8_t>(y * 255 / (height - 1));
      p[2] = static_cast<std::uint8_t>(40 + 100 * index);
    }
  capture::Frame frame;
  frame.index = index;
  frame.width = width;
  frame.height = height;
  frame.pixels = pixels;
  return frame;
}

class RendererTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    context = make_headless_context(error);
    ASSERT_TRUE(context) << error;
    shaders = std::make_unique<ShaderLibrary>();
    patterns = std::make_unique<PatternLibrary>();
    renderer = std::make_unique<Renderer>(*shaders);
    for (std::int64_t n = 0; n < 2; ++n) {
      cube.prepare(n, gradient_frame(n, 96, 64));
      cube.publish(n);
    }
    ring.sync(cube);
  }
  capture::PixelBuffer draw(const live::SliceBatch& batch, RenderTarget& target) {
    renderer->draw(batch, ring, *patterns, target);
    return target.read_back();
  }
  static live::SliceBatch background_at(double t) {
    live::SliceBatch batch;
    batch.background_video = true;
    batch.background_time = t;
    return batch;
  }

  std::unique_ptr<GlContext> context;
  std::unique_ptr<ShaderLibrary> shaders;
  std::unique_ptr<PatternLibrary> patterns;
  std::unique_ptr<Renderer> renderer;
  live::VideoCube cube{4, 0};  // holds both frames
  FrameRing ring;
};

TEST_F(RendererTest, AWholeFrameBackgroundIsTheFrameItselfTopRowFirst) {
  RenderTarget target(96, 64);
  const capture::PixelBuffer shown = draw(background_at(1.0), target);  // a whole frame: the blit
  const capture::Frame frame = gradient_frame(1, 96, 64);
  EXPECT_EQ(test::psnr(shown, *frame.pixels), std::numeric_limits<double>::infinity());
}

TEST_F(RendererTest, TheBlittedBackgroundMatchesTheDrawnOneAtAnySize) {
  for (auto [w, h] : {std::pair{96, 64}, std::pair{160, 120}, std::pair{48, 32}}) {
    RenderTarget target(w, h);
    const capture::PixelBuffer blitted = draw(background_at(0.0), target);
    // A hair past frame 0 is drawn by the video shader, mixing in 1e-3 of frame 1.
    const capture::PixelBuffer drawn = draw(background_at(0.001), target);
    EXPECT_GT(test::psnr(blitted, drawn), 40.0) << w << "x" << h;
    // Top-left stays top-left: dark red and green there, bright at the far corner.
    EXPECT_LT(blitted.pixel(0, 0)[0], 16);
    EXPECT_LT(blitted.pixel(0, 0)[1], 16);
    EXPECT_GT(blitted.pixel(w - 1, h - 1)[0], 239);
    EXPECT_GT(blitted.pixel(w - 1, h - 1)[1], 239);
  }
}

TEST_F(RendererTest, SpritesOfDifferentProgramsKeepTheBatchOrder) {
  RenderTarget target(64, 64);
  live::SliceBatch batch;
  auto add = [&](live::Material material, glm::vec4 colour, live::Pattern overlay) {
    live::Sprite& s = batch.sprites.emplace_back();
    s.material = material;
    s.colour = colour;
    s.overlay = overlay;
    s.overlay_strength = 0.0f;  // no visible effect: only the program changes
    s.centre = {0.5f, 0.5f};
    s.size = {0.5f, 0.5f};
    s.texture.centre = {0.5f, 0.5f};
    s.texture.size = {0.5f, 0.5f};
  };
  // Flat red, then video, then flat blue with an overlay: the last drawn shows.
  add(live::Material::flat, {1, 0, 0, 1}, live::Pattern::none);
  add(live::Material::video, {1, 1, 1, 1}, live::Pattern::none);
  add(live::Material::flat, {0, 0, 1, 1}, live::Pattern::paper);
  capture::PixelBuffer shown = draw(batch, target);
  EXPECT_EQ(shown.pixel(32, 32)[0], 0);
  EXPECT_EQ(shown.pixel(32, 32)[2], 255);
  // Without the last, the video sprite covers the red one.
  batch.sprites.pop_back();
  shown = draw(batch, target);
  const std::uint8_t* p = shown.pixel(32, 32);
  EXPECT_EQ(p[2], 40);  // frame 0's blue
  EXPECT_NEAR(p[1], 128, 8);  // the middle of the green ramp
}

}  // namespace
}  // namespace cubism::render
