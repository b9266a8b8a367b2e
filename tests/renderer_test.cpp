// The renderer's own paths, headless GL: the blitted video background
// against the drawn one, batch order across the sprite programs, and a
// style's own pass programs, which plug in without the renderer naming them.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <thread>

#include "live/param_set.hpp"
#include "live/style.hpp"
#include "live/styles/timeslice.hpp"
#include "live/styles/voronoi.hpp"
#include "live/video_cube.hpp"
#include "render/frame_ring.hpp"
#include "render/gl_context.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/shader_library.hpp"
#include "test_support.hpp"

namespace cubism::render {

// Every operator new of this binary, counted (a steady frame must make none).
std::atomic<long> allocations{0};

}  // namespace cubism::render

// GCC takes the replaced pair for a mismatch where it inlines them (-Wmismatched-new-delete): they match.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t bytes) {
  ++cubism::render::allocations;
  if (void* p = std::malloc(bytes > 0 ? bytes : 1)) return p;
  throw std::bad_alloc();
}
// The nothrow new too, so that every new this delete frees is one of these
// (LLVM inside Mesa allocates with nothrow new and frees with plain delete;
// without this one, AddressSanitizer's nothrow new is paired with free).
void* operator new(std::size_t bytes, const std::nothrow_t&) noexcept {
  ++cubism::render::allocations;
  return std::malloc(bytes > 0 ? bytes : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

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

// The warm-up (every program drawn once, before a show's first frame)
// changes nothing a later draw shows: the same batches after it give the
// same pixels as on a renderer that never warmed up; with an empty ring (a
// show's rings before their first frame) and a full one, without a GL error.
TEST_F(RendererTest, TheWarmUpChangesNothingALaterDrawShows) {
  live::SliceBatch sprites = background_at(0.5);
  for (const live::Material material : {live::Material::flat, live::Material::video, live::Material::atlas}) {
    live::Sprite& s = sprites.sprites.emplace_back();
    s.material = material;
    s.atlas = live::Pattern::soft_brush;
    s.colour = {0.2f, 0.6f, 1.0f, 0.7f};
    s.size = {0.4f, 0.3f};
    s.centre = {0.3f + 0.2f * static_cast<float>(sprites.sprites.size()), 0.5f};
    s.source_time = 0.5;
  }
  RenderTarget cold_target(96, 64), warm_target(96, 64);
  const capture::PixelBuffer cold_blit = draw(background_at(1.0), cold_target);
  const capture::PixelBuffer cold_sprites = draw(sprites, cold_target);

  Renderer warmed(*shaders);
  FrameRing empty;
  ASSERT_EQ(empty.reserve(96, 64, 4), "");
  while (glGetError() != GL_NO_ERROR) {
  }
  warmed.warm_up(empty, *patterns, warm_target);
  warmed.warm_up(ring, *patterns, warm_target);
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
  warmed.draw(background_at(1.0), ring, *patterns, warm_target);
  EXPECT_EQ(warm_target.read_back().rgb, cold_blit.rgb);
  warmed.draw(sprites, ring, *patterns, warm_target);
  EXPECT_EQ(warm_target.read_back().rgb, cold_sprites.rgb);
}

// A style the renderer has never heard of, as a seventh style would be: a
// pass program of its own (its own shader file) is all it adds. Its wash:
// the left half its colour, the right half the cube at its time; its ring
// (stage distance_field): its colour wherever a distance-field sprite was drawn.
class WashStyle final : public live::Style {
 public:
  static constexpr live::PassProgram kWash{"wash.frag", live::PassStage::background};
  static constexpr live::PassProgram kRing{"wash_ring.frag", live::PassStage::distance_field};

  std::string_view name() const override { return "wash"; }
  std::string_view description() const override { return "a test style"; }
  void declare(live::ParamSet&) override {}
  live::StyleNeeds needs(const live::ParamSnapshot&) const override { return {}; }
  void ingest(const live::VideoCube&, std::int64_t, const live::ParamSnapshot&) override {}
  void slice(double t, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch& batch) const override {
    live::FullFramePass& wash = batch.passes.emplace_back();
    wash.program = &kWash;
    wash.time = t;
    wash.values[0] = colour;
    if (!draws_cells) return;
    live::FullFramePass& ring_pass = batch.passes.emplace_back();
    ring_pass.program = &kRing;
    ring_pass.values[0] = {0.0f, 1.0f, 0.0f, 1.0f};
    live::Sprite& cell = batch.sprites.emplace_back();
    cell.material = live::Material::distance_field;
    cell.colour = {0.0f, 0.0f, 1.0f, 1.0f};
    cell.size = {0.25f, 0.25f};
  }

  glm::vec4 colour{1.0f, 0.0f, 0.0f, 1.0f};
  bool draws_cells = false;  // a distance-field sprite and the ring pass over it
};

constexpr std::string_view kWashShader = R"(#version 330 core
#include "materials.glsl"
uniform vec2 u_output_size;
uniform float u_time;
uniform vec4 u_pass[1];
out vec4 out_colour;
void main() {
  vec2 p = vec2(gl_FragCoord.x, u_output_size.y - gl_FragCoord.y) / u_output_size;
  out_colour = p.x < 0.5 ? u_pass[0] : vec4(sample_cube(p, u_time), 1.0);
}
)";
constexpr std::string_view kRingShader = R"(#version 330 core
uniform sampler2D u_depth;
uniform vec4 u_pass[1];
out vec4 out_colour;
void main() {
  if (texelFetch(u_depth, ivec2(gl_FragCoord.xy), 0).r >= 1.0) discard;
  out_colour = u_pass[0];
}
)";

class StylePass : public RendererTest {
 protected:
  void SetUp() override {
    RendererTest::SetUp();
    target = std::make_unique<RenderTarget>(64, 32);
  }
  void write(const std::string& name, std::string_view text) {
    const std::filesystem::path path = folder.path() / name;
    std::ofstream(path, std::ios::binary) << text;
    // Some file systems stamp at coarse resolution: make the change visible.
    static int bump = 0;
    std::filesystem::last_write_time(path, std::filesystem::last_write_time(path) + std::chrono::seconds(++bump));
  }
  capture::PixelBuffer draw_style(Renderer& with, double t) {
    batch.clear();
    style.slice(t, snapshot, context_of_run, batch);
    with.draw(batch, ring, *patterns, *target);
    return target->read_back();
  }

  test::TempFolder folder{"style-shaders"};
  WashStyle style;
  live::ParamSnapshot snapshot;
  live::SliceContext context_of_run;
  live::SliceBatch batch;
  std::unique_ptr<RenderTarget> target;  // after the context
};

TEST_F(StylePass, AStylesOwnPassProgramDrawsWithoutTheRendererNamingIt) {
  write("wash.frag", kWashShader);
  ShaderLibrary library(folder.path());
  Renderer own(library);
  const capture::PixelBuffer shown = draw_style(own, 1.0);
  EXPECT_TRUE(library.errors().empty()) << library.errors()[0];
  const std::uint8_t* left = shown.pixel(8, 16);
  EXPECT_EQ(left[0], 255);
  EXPECT_EQ(left[1], 0);
  EXPECT_EQ(left[2], 0);
  // The right half: the cube at u_time, frame 1 (its blue is 140).
  EXPECT_EQ(shown.pixel(56, 16)[2], 140);
  EXPECT_EQ(draw_style(own, 0.0).pixel(56, 16)[2], 40);
}

TEST_F(StylePass, AStylesPassProgramReloadsFromTheShaderFolder) {
  write("wash.frag", kWashShader);
  ShaderLibrary library(folder.path());
  Renderer own(library);
  EXPECT_EQ(draw_style(own, 1.0).pixel(8, 16)[0], 255);
  std::string yellow(kWashShader);
  yellow.insert(yellow.rfind('}'), "  out_colour = vec4(1.0, 1.0, 0.0, 1.0);\n");
  library.reload();  // the first call starts the folder's watcher
  write("wash.frag", yellow);
  // The watcher reads the folder off the GL thread: a look that began after
  // the edit has ended once it has counted two more (60 s: a stall, not a timing).
  const std::uint64_t looks = library.looks();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (library.looks() < looks + 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_TRUE(library.reload());
  const capture::PixelBuffer shown = draw_style(own, 1.0);
  EXPECT_EQ(shown.pixel(56, 16)[0], 255);
  EXPECT_EQ(shown.pixel(56, 16)[1], 255);
  EXPECT_EQ(shown.pixel(56, 16)[2], 0);
}

TEST_F(StylePass, ADistanceFieldPassReadsTheDepthTheSpritesLeftAndRunsOnlyAfterThem) {
  write("wash.frag", kWashShader);
  write("wash_ring.frag", kRingShader);
  ShaderLibrary library(folder.path());
  Renderer own(library);
  style.draws_cells = true;
  capture::PixelBuffer shown = draw_style(own, 1.0);
  EXPECT_TRUE(library.errors().empty()) << library.errors()[0];
  // Inside the sprite (centred, a quarter wide): the ring's green over its blue.
  EXPECT_EQ(shown.pixel(32, 16)[0], 0);
  EXPECT_EQ(shown.pixel(32, 16)[1], 255);
  EXPECT_EQ(shown.pixel(32, 16)[2], 0);
  EXPECT_EQ(shown.pixel(4, 4)[0], 255);  // outside: the wash, untouched
  EXPECT_EQ(shown.pixel(4, 4)[1], 0);
  // No distance-field sprites drawn: the ring pass does not run.
  batch.clear();
  style.slice(1.0, snapshot, context_of_run, batch);
  batch.sprites.clear();
  own.draw(batch, ring, *patterns, *target);
  shown = target->read_back();
  EXPECT_EQ(shown.pixel(8, 16)[0], 255);
  EXPECT_NE(shown.pixel(32, 16)[1], 255);  // the cube's green ramp there, no ring
}

// The passes of the styles that declare them, sliced and drawn frame after
// frame: once the batch and the renderer have grown, nothing is allocated.
TEST_F(StylePass, ASteadyFrameOfPassesAllocatesNothing) {
  write("wash.frag", kWashShader);
  write("wash_ring.frag", kRingShader);
  ShaderLibrary library(folder.path());
  Renderer own(library);
  style.draws_cells = true;  // a distance-field pass too (voronoi's seeds need a run)
  live::ParamSet params;
  live::TimesliceStyle timeslice(7);
  live::VoronoiStyle voronoi(7);
  timeslice.declare(params);
  voronoi.declare(params);
  ASSERT_EQ(params.set_text("voronoi.edges=2"), "");
  params.snapshot(snapshot);
  context_of_run.output_width = 64;
  context_of_run.output_height = 32;
  const live::Style* styles[] = {&timeslice, &voronoi, &style};
  for (int frame = 0; frame < 4; ++frame) {
    const long before = allocations.load();
    for (const live::Style* s : styles) {
      batch.clear();
      s->slice(1.0, snapshot, context_of_run, batch);
      own.draw(batch, ring, *patterns, *target);
    }
    if (frame == 0) {
      EXPECT_GT(allocations.load() - before, 0) << "the first frame grows the batch (the count counts)";
    } else {
      EXPECT_EQ(allocations.load() - before, 0) << "frame " << frame;
    }
  }
  EXPECT_TRUE(library.errors().empty()) << library.errors()[0];
  EXPECT_FALSE(batch.passes.empty());
}

TEST(SliceBatch, ClearKeepsEveryVectorsCapacity) {
  live::SliceBatch batch;
  batch.passes.resize(3);
  batch.polygons.resize(5);
  batch.polygon_vertices.resize(15);
  batch.sprites.resize(7);
  batch.clear();
  EXPECT_TRUE(batch.passes.empty() && batch.polygons.empty() && batch.sprites.empty());
  EXPECT_GE(batch.passes.capacity(), 3u);
  EXPECT_GE(batch.polygons.capacity(), 5u);
  EXPECT_GE(batch.polygon_vertices.capacity(), 15u);
  EXPECT_GE(batch.sprites.capacity(), 7u);
}

// Storage GL cannot make is said, not drawn black (issue 19: a 16000x1000
// input's 71-frame ring, 4.3 GiB, failed in glTexStorage3D unchecked and
// rendered black with status 0). Mesa's llvmpipe makes no texture over
// 1 GiB; a GPU driver out of memory says the same.
TEST_F(RendererTest, ATextureGlCannotMakeIsAFailureNotABlackRing) {
  FrameRing ring;
  const std::string error = ring.reserve(16000, 1000, 71);
  EXPECT_NE(error.find("GL_OUT_OF_MEMORY"), std::string::npos) << error;
  EXPECT_EQ(ring.failure(), error);
  EXPECT_EQ(ring.texture(), 0u);
  EXPECT_EQ(take_gl_error(), "");  // taken: the next GL call's check is its own
  EXPECT_EQ(ring.reserve(64, 48, 4), "");
  EXPECT_NE(ring.texture(), 0u);
  EXPECT_EQ(ring.failure(), "");
}

TEST_F(RendererTest, APictureGlCannotMakeThrowsOneLine) {
  try {
    RenderTarget target(16384, 16384 + 1);
    FAIL() << "made a picture beyond the limit";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("16384x16385"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
  EXPECT_EQ(take_gl_error(), "");
}

// End to end: the input within the texture limit whose ring GL cannot hold,
// and inputs or sizes beyond the limits, are refused before the first frame
// with status 2 and one line, writing nothing.
TEST(GlLimits, BeyondWhatGlCanHoldIsBadInputBeforeTheFirstFrame) {
  ASSERT_EQ(std::system("ffmpeg -version >/dev/null 2>&1"), 0) << "the ffmpeg CLI is missing (make test installs it)";
  test::TempFolder folder("gl_limits");
  for (const char* size : {"16000x1000", "17000x1000"}) {
    const std::filesystem::path clip = folder.path() / (std::string(size) + ".mkv");
    ASSERT_EQ(std::system(("ffmpeg -nostdin -loglevel error -y -f lavfi -i color=c=red:size=" + std::string(size) +
                           ":rate=25 -frames:v 2 -c:v ffv1 '" + clip.string() + "'")
                              .c_str()),
              0);
    for (const char* extra : {"", " --size 64x48"}) {
      const std::filesystem::path out = folder.path() / "out";
      const test::CommandResult result =
          test::run_cubism("render --input '" + clip.string() + "' --frames 2" + extra + " --out '" + out.string() + "/'");
      EXPECT_EQ(result.status, 2) << size << extra << ": " << result.output;
      EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
      EXPECT_FALSE(std::filesystem::exists(out / "frame_00000.png")) << size << extra;
    }
  }
  const test::CommandResult result =
      test::run_cubism("render --input 'synth:ball?size=64x48&frames=2' --size 20000x48 --out '" +
                       (folder.path() / "o").string() + "/'");
  EXPECT_EQ(result.status, 2) << result.output;
  EXPECT_NE(result.output.find("20000x48"), std::string::npos) << result.output;
}

}  // namespace
}  // namespace cubism::render
