// Shaders from a folder: a broken edit keeps the last good program (and the
// picture), says why, and a fixed edit is picked up again; the folder's
// watcher hands over only sources that changed.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "live/slice_batch.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/frame_ring.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/renderer.hpp"
#include "render/shader_library.hpp"
#include "test_support.hpp"

namespace cubism::render {
namespace {

void write(const std::filesystem::path& path, std::string_view text) {
  std::ofstream(path, std::ios::binary) << text;
  // Some file systems stamp at coarse resolution: make the change visible.
  const auto stamp = std::filesystem::last_write_time(path);
  static int bump = 0;
  std::filesystem::last_write_time(path, stamp + std::chrono::seconds(++bump));
}

// Lets the library's watcher finish a look begun after the edit, then
// builds what it found: what reload() returned.
bool reload_after_a_look(ShaderLibrary& shaders) {
  bool replaced = shaders.reload();  // the first call starts the watcher
  const std::uint64_t looks = shaders.looks();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);  // a stall, not a timing
  while (shaders.looks() < looks + 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_GE(shaders.looks(), looks + 2) << "the watcher never looked";
  return shaders.reload() || replaced;
}

class ShaderReload : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    context = make_headless_context(error);
    ASSERT_TRUE(context) << error;
    for (const char* name : {"sprite.vert", "sprite.frag", "polygon.vert", "polygon.frag", "materials.glsl"})
      write(folder.path() / name, embedded_shader(name));
  }
  capture::PixelBuffer draw_flat(Renderer& renderer, PatternLibrary& patterns, RenderTarget& target) {
    live::SliceBatch batch;
    live::Sprite& sprite = batch.sprites.emplace_back();
    sprite.colour = {1.0f, 0.5f, 0.0f, 1.0f};
    sprite.size = {0.5f, 0.5f};
    renderer.draw(batch, ring, patterns, target);
    return target.read_back();
  }

  test::TempFolder folder{"shaders"};
  std::unique_ptr<GlContext> context;
  FrameRing ring;  // empty: draw() shows only the background, so give it one frame
};

TEST_F(ShaderReload, ABrokenShaderKeepsTheLastGoodProgramAndSaysWhy) {
  ShaderLibrary shaders(folder.path());
  PatternLibrary patterns;
  Renderer renderer(shaders);
  RenderTarget target(64, 64);
  live::VideoCube cube(0, 0);
  auto pixels = std::make_shared<capture::PixelBuffer>();
  pixels->resize(8, 8);
  capture::Frame frame;
  frame.index = 0;
  frame.width = frame.height = 8;
  frame.pixels = pixels;
  cube.prepare(0, frame);
  cube.publish(0);
  ring.sync(cube);

  const capture::PixelBuffer before = draw_flat(renderer, patterns, target);
  EXPECT_EQ(before.pixel(32, 32)[0], 255);
  EXPECT_EQ(before.pixel(32, 32)[1], 128);
  EXPECT_EQ(before.pixel(2, 2)[0], 0);
  EXPECT_TRUE(shaders.errors().empty());

  std::string broken(embedded_shader("sprite.frag"));
  broken += "\nthis is not glsl;\n";
  write(folder.path() / "sprite.frag", broken);
  EXPECT_FALSE(reload_after_a_look(shaders));
  ASSERT_EQ(shaders.errors().size(), 1u);
  EXPECT_NE(shaders.errors()[0].find("sprite.frag"), std::string::npos) << shaders.errors()[0];
  EXPECT_NE(shaders.errors()[0].find("error"), std::string::npos) << shaders.errors()[0];
  EXPECT_EQ(test::psnr(draw_flat(renderer, patterns, target), before), std::numeric_limits<double>::infinity());

  // A working edit replaces the program: make every sprite green.
  std::string green(embedded_shader("sprite.frag"));
  const std::size_t end = green.rfind('}');
  green.insert(end, "  out_colour = vec4(0.0, 1.0, 0.0, 1.0);\n");
  write(folder.path() / "sprite.frag", green);
  EXPECT_TRUE(reload_after_a_look(shaders));
  EXPECT_TRUE(shaders.errors().empty());
  const capture::PixelBuffer after = draw_flat(renderer, patterns, target);
  EXPECT_EQ(after.pixel(32, 32)[0], 0);
  EXPECT_EQ(after.pixel(32, 32)[1], 255);
}

TEST_F(ShaderReload, AFileTouchedButNotChangedIsNotRebuilt) {
  ShaderLibrary shaders(folder.path());
  shaders.load("sprite.vert", "sprite.frag");
  const std::uint64_t builds = shaders.builds();
  EXPECT_FALSE(reload_after_a_look(shaders));
  write(folder.path() / "sprite.frag", embedded_shader("sprite.frag"));  // a new modification time, the same text
  EXPECT_FALSE(reload_after_a_look(shaders));
  EXPECT_EQ(shaders.builds(), builds) << "nothing to compile";
  std::string edited(embedded_shader("sprite.frag"));
  edited += "\n// an edit\n";
  write(folder.path() / "sprite.frag", edited);
  EXPECT_TRUE(reload_after_a_look(shaders));
  EXPECT_EQ(shaders.builds(), builds + 1);
}

TEST_F(ShaderReload, ABrokenFolderShaderAtStartUpFallsBackToTheEmbeddedOne) {
  write(folder.path() / "polygon.frag", "#version 330 core\nvoid main() { nonsense }\n");
  ShaderLibrary shaders(folder.path());
  ShaderProgram& program = shaders.load("polygon.vert", "polygon.frag");
  EXPECT_NE(program.id(), 0u);
  ASSERT_EQ(shaders.errors().size(), 1u);
  EXPECT_NE(shaders.errors()[0].find("polygon.frag"), std::string::npos);
}

TEST(EmbeddedShaders, EveryShaderFileIsInTheBinary) {
  for (const char* name : {"sprite.vert", "sprite.frag", "sprite_video.frag", "sprite_distance.frag", "polygon.vert", "full_frame.vert",
                           "polygon.frag", "materials.glsl", "timeslice.frag", "voronoi_edges.frag"})
    EXPECT_FALSE(embedded_shader(name).empty()) << name;
  EXPECT_TRUE(embedded_shader("nope.frag").empty());
}

}  // namespace
}  // namespace cubism::render
