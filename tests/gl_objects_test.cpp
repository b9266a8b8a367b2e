// GL objects made at start: a picture that cannot be made leaves no GL
// names behind (GL refusing it, or its read-back memory), and a run makes
// its frame ring once, not once to check and again to keep.
// The binary replaces operator new (to refuse one allocation on request)
// and glTexStorage3D (to see each texture array made, then make it).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <new>
#include <tuple>
#include <vector>

#include <dlfcn.h>

#include "app/session.hpp"
#include "render/gl_context.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace {
// While set on a thread, that thread's allocations of at least this many bytes fail.
thread_local std::size_t refuse_from_bytes = 0;

// The texture arrays made (target, width, height, layers), in order.
std::mutex storage_mutex;
std::vector<std::tuple<GLenum, GLsizei, GLsizei, GLsizei>> arrays_made;
}  // namespace

// GCC takes the replaced pair for a mismatch where it inlines them (-Wmismatched-new-delete): they match.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t bytes) {
  if (refuse_from_bytes > 0 && bytes >= refuse_from_bytes) throw std::bad_alloc();
  if (void* p = std::malloc(bytes > 0 ? bytes : 1)) return p;
  throw std::bad_alloc();
}
// The nothrow new too, so that every new this delete frees is one of these
// (LLVM inside Mesa allocates with nothrow new and frees with plain delete;
// without this one, AddressSanitizer's nothrow new is paired with free).
void* operator new(std::size_t bytes, const std::nothrow_t&) noexcept { return std::malloc(bytes > 0 ? bytes : 1); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

// The project's calls land here (its libraries are linked into this binary),
// and go on to the GL library's own.
extern "C" void glTexStorage3D(GLenum target, GLsizei levels, GLenum internal_format, GLsizei width, GLsizei height,
                               GLsizei depth) {
  using Real = void (*)(GLenum, GLsizei, GLenum, GLsizei, GLsizei, GLsizei);
  static const auto real = reinterpret_cast<Real>(dlsym(RTLD_NEXT, "glTexStorage3D"));
  {
    std::lock_guard lock(storage_mutex);
    arrays_made.emplace_back(target, width, height, depth);
  }
  real(target, levels, internal_format, width, height, depth);
}

namespace cubism {
namespace {

// How many of the names 1..kNames are textures and framebuffers now.
constexpr GLuint kNames = 4096;
struct NameCount {
  int textures = 0, framebuffers = 0;
};
NameCount names_in_use() {
  NameCount count;
  for (GLuint name = 1; name <= kNames; ++name) {
    count.textures += glIsTexture(name) == GL_TRUE;
    count.framebuffers += glIsFramebuffer(name) == GL_TRUE;
  }
  return count;
}

class GlObjects : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    context = render::make_headless_context(error);
    ASSERT_TRUE(context) << error;
  }
  std::unique_ptr<render::GlContext> context;
};

TEST_F(GlObjects, PicturesGlCannotMakeLeaveNoNamesBehind) {
  GLint limit = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &limit);
  ASSERT_GT(limit, 0);
  const NameCount before = names_in_use();
  for (int i = 0; i < 20; ++i) {
    EXPECT_THROW(render::RenderTarget(limit + 1 + i, 16), std::runtime_error);
    EXPECT_THROW(render::RenderTarget(16, -1 - i), std::runtime_error);
  }
  const NameCount after = names_in_use();
  EXPECT_EQ(after.textures, before.textures);
  EXPECT_EQ(after.framebuffers, before.framebuffers);
  EXPECT_EQ(render::take_gl_error(), "");
}

TEST_F(GlObjects, APictureWhoseReadBackMemoryCannotBeHadLeavesNoNamesBehind) {
  const NameCount before = names_in_use();
  for (int i = 0; i < 20; ++i) {
    // GL makes its textures and framebuffers; the read-back's 3 MiB are refused.
    refuse_from_bytes = 1 << 20;
    EXPECT_THROW(render::RenderTarget(1024, 1024), std::bad_alloc);
    refuse_from_bytes = 0;
  }
  const NameCount after = names_in_use();
  EXPECT_EQ(after.textures, before.textures) << "textures left by the targets that threw";
  EXPECT_EQ(after.framebuffers, before.framebuffers) << "framebuffers left by the targets that threw";
  // And one that can be had is made as before.
  const render::RenderTarget made(1024, 1024);
  EXPECT_EQ(glIsFramebuffer(made.framebuffer()), GL_TRUE);
}

// The ring of a run's input (an odd size no other texture has) is made
// once at start, by the check of the GL limits, and kept for the frames.
TEST(GlStart, ARunMakesItsFrameRingOnce) {
  for (const bool live_run : {false, true}) {
    {
      std::lock_guard lock(storage_mutex);
      arrays_made.clear();
    }
    app::SessionOptions o;
    o.input = "synth:ball?size=72x40&frames=6";
    o.style = "mosaic";
    o.window = false;
    o.frames = 4;
    o.presets_folder = "/nonexistent";
    const app::SessionResult result = live_run ? app::run_live(o) : app::run_render(o);
    ASSERT_EQ(result.exit_code, 0) << result.error;
    std::lock_guard lock(storage_mutex);
    int rings = 0;
    for (const auto& [target, width, height, depth] : arrays_made)
      rings += target == GL_TEXTURE_2D_ARRAY && width == 72 && height == 40;
    EXPECT_EQ(rings, 1) << (live_run ? "live" : "render") << ": the input's ring made " << rings << " times";
  }
}

}  // namespace
}  // namespace cubism
