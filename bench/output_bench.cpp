// What the outputs cost the frame loop: frames drawn (a full-screen shader
// of some milliseconds, as a style's draw is) and presented, with no pixel
// output, with the live recorder, with v4l2 (a fake loopback device that
// takes every frame), with both; through the OutputSet (one asynchronous
// read-back) and, for comparison, as the frame loops did before it
// (RenderTarget::read_back, synchronous, then the recorder's offer and
// v4l2's conversion and write on the loop).
// Each case twice:
//   settled:   the frame finished (glFinish) before it is presented, as
//              render's loop does, so `present` is the outputs' own cost on
//              the loop: the figure to keep small;
//   unsettled: presented straight after the draw and glFinish after, as
//              headless live does; `present` then includes whatever wait for
//              the frame the read-back makes (llvmpipe: glReadPixels, into a
//              pixel buffer too, copies on the CPU once the frame is drawn),
//              which the glFinish would have made anyway, so compare `frame`.
//   present: milliseconds in the outputs' calls; frame: the whole frame.
//
// --fps F paces the loop at F frames a second, as a show is paced (the
// outputs' threads then run between frames, as they do in a show);
// unpaced, every thread competes with the loop for the cores.
//
// usage: output_bench [--size WxH] [--frames N] [--fps F] [--json FILE] (--help)
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "bench/bench_cli.hpp"
#include "capture/v4l2_device.hpp"
#include "render/gl_context.hpp"
#include "render/output.hpp"
#include "render/output_recorder.hpp"
#include "render/output_set.hpp"
#include "render/render_target.hpp"
#include "render/v4l2_output.hpp"
#include "bench/discarding_loopback.hpp"

namespace {

using namespace cubism;
using Clock = std::chrono::steady_clock;

// A full-screen triangle whose fragments do some arithmetic: a draw that
// takes the GPU (llvmpipe: the CPU) a few milliseconds, as a style's does.
class BusyDraw {
 public:
  BusyDraw() {
    const char* vertex = "#version 330 core\n"
                         "void main() { vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);"
                         " gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }\n";
    const char* fragment = "#version 330 core\n"
                           "uniform float k; out vec4 colour;\n"
                           "void main() { vec2 p = gl_FragCoord.xy * 0.01; float v = 0.0;\n"
                           "  for (int i = 0; i < 6; ++i) v += sin(p.x * float(i) + k) * cos(p.y * float(i) - k);\n"
                           "  colour = vec4(fract(v), fract(v * 0.5), fract(k * 0.01), 1.0); }\n";
    program_ = glCreateProgram();
    for (const auto& [type, source] : {std::pair{GL_VERTEX_SHADER, vertex}, std::pair{GL_FRAGMENT_SHADER, fragment}}) {
      const GLuint shader = glCreateShader(type);
      glShaderSource(shader, 1, &source, nullptr);
      glCompileShader(shader);
      glAttachShader(program_, shader);
      glDeleteShader(shader);
    }
    glLinkProgram(program_);
    glGenVertexArrays(1, &vao_);
  }
  ~BusyDraw() {
    glDeleteVertexArrays(1, &vao_);
    glDeleteProgram(program_);
  }
  void draw(render::RenderTarget& target, std::int64_t k) {
    target.bind();
    glUseProgram(program_);
    glUniform1f(glGetUniformLocation(program_, "k"), static_cast<float>(k));
    glBindVertexArray(vao_);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glUseProgram(0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    target.invalidate();
  }

 private:
  GLuint program_ = 0, vao_ = 0;
};

struct Figures {
  std::string name;
  double present_mean = 0, present_median = 0, present_p95 = 0, frame_mean = 0;
  std::int64_t recorded = 0, record_dropped = 0, v4l2_written = 0, v4l2_dropped = 0;
};

double percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(p * static_cast<double>(values.size() - 1))];
}

void summarise(Figures& f, const std::vector<double>& present, const std::vector<double>& frame) {
  double sum = 0, frame_sum = 0;
  for (double v : present) sum += v;
  for (double v : frame) frame_sum += v;
  f.present_mean = sum / static_cast<double>(present.size());
  f.present_median = percentile(present, 0.5);
  f.present_p95 = percentile(present, 0.95);
  f.frame_mean = frame_sum / static_cast<double>(frame.size());
}

double ms_since(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

constexpr int kWarmUp = 20;
double g_fps = 0.0;  // pace: 0, none

// Sleeps until frame k + 1's deadline (paced runs).
void pace(Clock::time_point first, int k) {
  if (g_fps <= 0) return;
  std::this_thread::sleep_until(first + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>((k + 1) / g_fps)));
}

// Through the OutputSet (live policy), with the outputs asked for.
Figures through_set(const std::string& name, render::RenderTarget& target, BusyDraw& busy, int frames, bool record,
                    bool v4l2, bool settled, const std::filesystem::path& folder) {
  Figures f;
  f.name = name;
  render::OutputSet set(render::OutputPolicy::live);
  set.add(std::make_unique<render::NullOutput>());
  render::RecorderOutput* recorder =
      record ? &set.add(std::make_unique<render::RecorderOutput>(folder / "bench.mkv")) : nullptr;
  render::V4l2Output* loopback =
      v4l2 ? &set.add(std::make_unique<render::V4l2Output>("/dev/video10", std::make_unique<bench::DiscardingLoopback>()))
           : nullptr;
  if (const render::OutputStatus status = set.begin({target.width(), target.height(), 25.0}); !status.ok()) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), status.message.c_str());
    return f;
  }
  std::vector<double> present, frame;
  present.reserve(static_cast<std::size_t>(frames));
  frame.reserve(static_cast<std::size_t>(frames));
  const Clock::time_point first = Clock::now();
  for (int k = 0; k < kWarmUp + frames; ++k) {
    const Clock::time_point start = Clock::now();
    busy.draw(target, k);
    if (settled) glFinish();
    const Clock::time_point presenting = Clock::now();
    set.present(target);
    const double present_ms = ms_since(presenting);
    glFinish();  // headless: the frame's GL work done here, as a window's swap waits for it
    if (k >= kWarmUp) {
      present.push_back(present_ms);
      frame.push_back(ms_since(start));
    }
    pace(first, k);
  }
  set.finish();
  summarise(f, present, frame);
  if (recorder) f.recorded = recorder->counts().written, f.record_dropped = recorder->counts().dropped;
  if (loopback) f.v4l2_written = loopback->written(), f.v4l2_dropped = loopback->dropped();
  return f;
}

// As the frame loops did before the OutputSet: read_back() (glReadPixels, waiting for the frame), then by hand.
Figures synchronous(const std::string& name, render::RenderTarget& target, BusyDraw& busy, int frames, bool record,
                    bool v4l2, bool settled, const std::filesystem::path& folder) {
  Figures f;
  f.name = name;
  render::OutputRecorder recorder;
  if (record && !recorder.open(folder / "bench-sync.mkv", target.width(), target.height(), 25.0).empty()) return f;
  render::V4l2Output loopback("/dev/video10", std::make_unique<bench::DiscardingLoopback>());
  if (v4l2 && !loopback.open(target.width(), target.height()).empty()) return f;
  std::vector<double> present, frame;
  const Clock::time_point first = Clock::now();
  for (int k = 0; k < kWarmUp + frames; ++k) {
    const Clock::time_point start = Clock::now();
    busy.draw(target, k);
    if (settled) glFinish();
    const Clock::time_point presenting = Clock::now();
    if (record) recorder.offer(target.read_back());
    if (v4l2) loopback.write(target.read_back());
    const double present_ms = ms_since(presenting);
    glFinish();
    if (k >= kWarmUp) {
      present.push_back(present_ms);
      frame.push_back(ms_since(start));
    }
    pace(first, k);
  }
  if (record) {
    recorder.finish();
    f.recorded = recorder.written();
    f.record_dropped = recorder.dropped();
  }
  f.v4l2_written = loopback.written();
  f.v4l2_dropped = loopback.dropped();
  summarise(f, present, frame);
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  std::string size = "640x480", json_path;
  int frames = 200;
  CLI::App cli{"What the outputs (the recorder, v4l2, both) cost the frame loop."};
  cubism::bench::add_size_option(cli, size);
  cli.add_option("--frames", frames, "frames a case")->capture_default_str()->check(CLI::PositiveNumber);
  cli.add_option("--fps", g_fps, "pace the loop at this rate (0: unpaced)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cli.add_option("--json", json_path, "write the figures here");
  CLI11_PARSE(cli, argc, argv);
  int width = 0, height = 0;
  cubism::app::parse_size(size, width, height);
  std::string error;
  const std::unique_ptr<render::GlContext> context = render::make_headless_context(error);
  if (!context) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const std::filesystem::path folder = std::filesystem::temp_directory_path() / ("cubism-output-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(folder);
  render::RenderTarget target(width, height);
  BusyDraw busy;

  std::printf("outputs on the frame loop, %dx%d, %d frames a case (after %d to warm up), %s, %s\n", width, height, frames,
              kWarmUp, g_fps > 0 ? ("paced at " + std::to_string(g_fps) + " fps").c_str() : "unpaced",
              context->describe().c_str());
  nlohmann::json json;
  json["size"] = size;
  json["frames"] = frames;
  json["renderer"] = context->describe();
  json["fps"] = g_fps;
  for (const bool settled : {true, false}) {
    const char* mode = settled ? "settled" : "unsettled";
    std::vector<Figures> all;
    for (const auto& [name, record, v4l2] : {std::tuple{"no pixel outputs", false, false}, std::tuple{"recorder", true, false},
                                             std::tuple{"v4l2", false, true}, std::tuple{"recorder + v4l2", true, true}}) {
      all.push_back(through_set(std::string("set: ") + name, target, busy, frames, record, v4l2, settled, folder));
      all.push_back(synchronous(std::string("sync: ") + name, target, busy, frames, record, v4l2, settled, folder));
    }
    std::printf("\n%s (%s)\n", mode,
                settled ? "glFinish, then present: the outputs' own cost" : "present straight after the draw, then glFinish");
    std::printf("%-28s %9s %9s %9s %9s   %s\n", "", "present", "median", "p95", "frame", "recorded/dropped  v4l2 written/dropped");
    for (const Figures& f : all) {
      std::printf("%-28s %7.3fms %7.3fms %7.3fms %7.2fms   %5lld/%-5lld %5lld/%-5lld\n", f.name.c_str(), f.present_mean,
                  f.present_median, f.present_p95, f.frame_mean, static_cast<long long>(f.recorded),
                  static_cast<long long>(f.record_dropped), static_cast<long long>(f.v4l2_written),
                  static_cast<long long>(f.v4l2_dropped));
      json[mode].push_back({{"name", f.name},
                            {"present_ms_mean", f.present_mean},
                            {"present_ms_median", f.present_median},
                            {"present_ms_p95", f.present_p95},
                            {"frame_ms_mean", f.frame_mean},
                            {"recorded", f.recorded},
                            {"record_dropped", f.record_dropped},
                            {"v4l2_written", f.v4l2_written},
                            {"v4l2_dropped", f.v4l2_dropped}});
    }
    std::printf("set: recorder + v4l2 cost the loop %.3f ms a frame more than no pixel outputs (present, median); "
                "synchronously %.3f ms\n",
                all[6].present_median - all[0].present_median, all[7].present_median - all[1].present_median);
  }
  std::filesystem::remove_all(folder);
  if (!json_path.empty()) std::ofstream(json_path) << json.dump(2) << "\n";
  return 0;
}
