// The output mapping's pass (render/mapping_pass.hpp) at 1920x1080 (or
// --size WxH), drawn and finished (glFinish) each iteration: the identity
// drawn through the pass anyway (a show skips it: the floor of the pass's
// cost, a textured full-screen draw), docs/mapping.toml (a corner pin, a
// 3x3 mesh, a soft edge, a mask) and a 16x9 bezier mesh in a corner pin.
// Google Benchmark, real time (the GPU's, llvmpipe's threads).
//
// usage: mapping_bench [--size WxH] [Google Benchmark's options]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "app/session.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/mapping.hpp"
#include "render/mapping_pass.hpp"
#include "render/render_target.hpp"
#include "render/shader_library.hpp"

namespace {

using namespace cubism;

int g_width = 1920, g_height = 1080;

render::Mapping bezier_16x9() {
  render::Mapping m;
  m.corners = {{{0.03, 0.02}, {0.98, 0.0}, {1.0, 0.97}, {0.0, 1.0}}};
  m.mesh.columns = 16;
  m.mesh.rows = 9;
  m.mesh.interpolation = render::MeshWarp::Interpolation::bezier;
  m.mesh.points.clear();
  for (int j = 0; j < 9; ++j)
    for (int i = 0; i < 16; ++i) {
      const double u = i / 15.0, v = j / 8.0;
      // A gentle bulge, as a curved screen's.
      m.mesh.points.push_back({u + 0.01 * std::sin(3.1 * v), v + 0.02 * std::sin(3.14159 * u) * std::sin(3.14159 * v)});
    }
  return m;
}

render::Mapping documented() {
  render::Mapping m;
  const std::filesystem::path file = std::filesystem::path(CUBISM_SOURCE_DIR) / "docs" / "mapping.toml";
  if (std::string error = render::read_mapping(file, m); !error.empty()) std::fprintf(stderr, "%s\n", error.c_str());
  return m;
}

void run_pass(benchmark::State& state, const render::Mapping& mapping) {
  std::string error;
  const std::unique_ptr<render::GlContext> context = render::make_headless_context(error);
  if (!context) {
    state.SkipWithError(error.c_str());
    return;
  }
  render::ShaderLibrary shaders;
  render::RenderTarget picture(g_width, g_height);
  picture.clear();
  render::MappingPass pass(shaders, g_width, g_height);
  pass.set_mapping(mapping);
  pass.apply(picture);  // the program compiled (llvmpipe: at its first draw)
  glFinish();
  for (auto _ : state) {
    pass.apply(picture);
    glFinish();
  }
  state.SetLabel(std::to_string(g_width) + "x" + std::to_string(g_height) + ", " + context->describe());
}

void BM_MappingIdentity(benchmark::State& state) { run_pass(state, render::Mapping{}); }
void BM_MappingDocsExample(benchmark::State& state) { run_pass(state, documented()); }
void BM_MappingBezier16x9(benchmark::State& state) { run_pass(state, bezier_16x9()); }

BENCHMARK(BM_MappingIdentity)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);
BENCHMARK(BM_MappingDocsExample)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);
BENCHMARK(BM_MappingBezier16x9)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);

}  // namespace

int main(int argc, char** argv) {
  // --size WxH is ours; the rest is Google Benchmark's.
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--size") == 0 && i + 1 < argc) {
      if (!app::parse_size(argv[++i], g_width, g_height)) {
        std::fprintf(stderr, "mapping_bench: --size: expected WxH, each 16..8192\n");
        return 2;
      }
      continue;
    }
    rest.push_back(argv[i]);
  }
  int count = static_cast<int>(rest.size());
  benchmark::Initialize(&count, rest.data());
  if (benchmark::ReportUnrecognizedArguments(count, rest.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
