// The controls' two figures: what the panel costs a frame (ImGui build +
// its draw, through glFinish, on a headless context at the output size), and
// control latency (an OSC message's arrival to the presentation of the frame
// that shows it) in a live run, headless, paced at its output rate.
//
// usage: controls_bench [--size WxH] [--fps F] [--json FILE] (--help)
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <lo/lo.h>
#include <nlohmann/json.hpp>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "bench/bench_cli.hpp"
#include "live/param_set.hpp"
#include "live/style.hpp"
#include "render/control_panel.hpp"
#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/render_target.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Summary {
  double median_ms = 0, p95_ms = 0;
};

Summary summarise(std::vector<double> samples) {
  std::sort(samples.begin(), samples.end());
  if (samples.empty()) return {};
  return {samples[samples.size() / 2], samples[std::min(samples.size() - 1, samples.size() * 95 / 100)]};
}

// The panel over every parameter of every style, with a busy monitor.
// `changing`: a counter moves every frame, so the panel is re-rendered each
// time (a performer dragging a slider); else it is still (a beat every 20 frames).
bool measure_panel(int width, int height, bool changing, Summary& build, Summary& total) {
  std::string error;
  auto context = cubism::render::make_headless_context(error);
  if (!context) {
    std::fprintf(stderr, "controls_bench: %s\n", error.c_str());
    return false;
  }
  cubism::live::ParamSet params;
  std::vector<std::unique_ptr<cubism::live::Style>> styles;
  std::vector<std::string_view> names;
  for (const auto& entry : cubism::live::style_catalog()) {
    styles.push_back(entry.make(1));
    styles.back()->declare(params);
    names.push_back(entry.name);
  }
  cubism::render::RenderTarget target(width, height);
  cubism::render::OffscreenGui gui(width, height);
  cubism::render::ControlPanel panel(params);
  std::vector<std::string> presets{"calm", "wild", "pulse", "still"};
  std::vector<std::string> lines(24, "midi cubism: cc 20 ch1 = 0.50 -> mosaic.zoom");
  std::vector<std::string_view> monitor(lines.begin(), lines.end());
  cubism::render::PanelStatus status;
  status.style = names[0];
  status.styles = names;
  status.presets = presets;
  status.monitor = monitor;
  status.tempo_source = "tap";
  cubism::render::PanelRequests requests;
  std::vector<double> build_ms, total_ms;
  for (int i = 0; i < 400; ++i) {
    glBindFramebuffer(GL_FRAMEBUFFER, target.framebuffer());
    glClear(GL_COLOR_BUFFER_BIT);
    glFinish();
    const auto start = Clock::now();
    gui.set_mouse(static_cast<float>(width) - 200.0f, 200.0f, false);  // hovering over the sliders
    gui.new_frame(1.0f / 60.0f);
    status.beats += 0.05;
    if (changing) ++status.dropped;
    panel.draw(params, status, requests);
    const auto built = Clock::now();
    gui.render(target);
    glFinish();
    const auto done = Clock::now();
    requests.clear();
    if (i < 50) continue;  // warm-up: fonts, buffers
    build_ms.push_back(std::chrono::duration<double, std::milli>(built - start).count());
    total_ms.push_back(std::chrono::duration<double, std::milli>(done - start).count());
  }
  build = summarise(build_ms);
  total = summarise(total_ms);
  return true;
}

// A live run (headless: paced by the output rate, as a window's vsync would)
// with OSC messages arriving at random phases of the frame.
bool measure_latency(int width, int height, double fps, cubism::app::SessionStats& stats) {
  cubism::app::SessionOptions options;
  options.input = "synth:ball";
  options.window = false;
  options.width = width;
  options.height = height;
  options.fps = fps;
  options.frames = static_cast<std::int64_t>(fps * 6);
  options.osc_port = 0;
  options.presets_folder = "/nonexistent";
  std::atomic<int> port{0};
  std::atomic<bool> done{false};
  std::thread sender([&] {
    while (port.load() == 0 && !done.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    // Steady state: once the look-ahead has filled and frames are being shown.
    std::this_thread::sleep_for(std::chrono::seconds(1));
    lo_address to = lo_address_new("127.0.0.1", std::to_string(port.load()).c_str());
    for (int i = 0; !done.load(); ++i) {
      lo_send(to, "/cubism/mosaic/zoom", "f", static_cast<float>((i % 100) / 100.0));
      std::this_thread::sleep_for(std::chrono::microseconds(37'000 + (i * 7919) % 11'000));
    }
    lo_address_free(to);
  });
  const cubism::app::SessionResult result = cubism::app::run_live(
      options, {}, [&](cubism::app::Controls& controls) { port.store(controls.osc()->port()); });
  done.store(true);
  sender.join();
  if (result.exit_code != 0) {
    std::fprintf(stderr, "controls_bench: live: %s\n", result.error.c_str());
    return false;
  }
  stats = result.stats;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string size = "640x480", json_path;
  double fps = 60.0;
  CLI::App cli{"The panel's cost a frame, and control latency through OSC."};
  cubism::bench::add_size_option(cli, size);
  cli.add_option("--fps", fps, "the live run's rate")->capture_default_str()->check(CLI::PositiveNumber);
  cli.add_option("--json", json_path, "write the figures here");
  CLI11_PARSE(cli, argc, argv);
  int width = 0, height = 0;
  cubism::app::parse_size(size, width, height);
  Summary build, total, changing_build, changing_total;
  if (!measure_panel(width, height, false, build, total)) return 1;
  if (!measure_panel(width, height, true, changing_build, changing_total)) return 1;
  std::printf("panel at %s, still: build %.3f ms, build + draw %.3f ms (p95 %.3f) a frame\n", size.c_str(),
              build.median_ms, total.median_ms, total.p95_ms);
  std::printf("panel at %s, changing every frame: build %.3f ms, build + draw %.3f ms (p95 %.3f) a frame\n",
              size.c_str(), changing_build.median_ms, changing_total.median_ms, changing_total.p95_ms);
  cubism::app::SessionStats stats;
  if (!measure_latency(width, height, fps, stats)) return 1;
  std::printf("live: %lld frames out, %lld held, %lld caught up, %lld dropped\n", (long long)stats.frames_out, (long long)stats.held, (long long)stats.caught_up, (long long)stats.dropped);
  std::printf("control latency (OSC, live headless at %.0f fps, %s): median %.1f ms, p95 %.1f ms over %zu events\n",
              fps, size.c_str(), stats.control_latency_median_ms, stats.control_latency_p95_ms,
              stats.control_latency_samples);
  if (!json_path.empty()) {
    nlohmann::json json = {
        {"size", size},
        {"panel_ms", {{"still", {{"build_median", build.median_ms}, {"total_median", total.median_ms},
                                 {"total_p95", total.p95_ms}}},
                      {"changing", {{"build_median", changing_build.median_ms},
                                    {"total_median", changing_total.median_ms}, {"total_p95", changing_total.p95_ms}}}}},
        {"control_latency_ms", {{"fps", fps}, {"median", stats.control_latency_median_ms},
                                {"p95", stats.control_latency_p95_ms}, {"samples", stats.control_latency_samples}}},
        {"renderer", stats.renderer}};
    std::ofstream(json_path) << json.dump(2) << "\n";
  }
  return 0;
}
