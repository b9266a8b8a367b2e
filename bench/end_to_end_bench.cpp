// End-to-end benchmark of the instrument's render path, the figures the
// foundation is held to: the mosaic style at 16x12 tiles, slice + draw rate
// (render_fps, through glFinish) and the whole render of a clip, decode to
// H.264 file (end_to_end_fps).
//
// usage: end_to_end_bench [--size WxH] [--input URI] [--json FILE] (--help)
// Prints one line per case; --json writes every case's full stats.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "app/session.hpp"
#include "app/stats_json.hpp"
#include "bench/bench_cli.hpp"
#include "bench/discarding_loopback.hpp"

namespace {

struct Case {
  std::string name;
  std::string style;
  std::vector<std::string> sets;
  bool encode;  // true: to an MP4 (end to end); false: to nowhere (slice + draw)
  std::string style_b = "";  // layer b's style, if any
};

double stage_median(const cubism::app::SessionStats& stats, const std::string& name) {
  for (const auto& stage : stats.stages)
    if (stage.name == name) return stage.median_ms;
  return 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string size = "640x480";
  std::string input = std::string(CUBISM_RECORDINGS_DIR) + "/mandelbrot-640x480.mp4";
  std::string json_path;
  CLI::App cli{"The render path end to end: each style's slice + draw rate and its whole render to H.264."};
  cubism::bench::add_size_option(cli, size);
  cli.add_option("--input", input, "the clip the cases render")->capture_default_str();
  cli.add_option("--json", json_path, "write every case's full stats (as --stats writes them) here");
  CLI11_PARSE(cli, argc, argv);
  int width = 0, height = 0;
  cubism::app::parse_size(size, width, height);

  const std::vector<Case> cases = {
      {"mosaic 16x12, slice + draw", "mosaic", {"mosaic.grid_x=16", "mosaic.grid_y=12"}, false},
      {"mosaic 16x12 with variance, slice + draw", "mosaic",
       {"mosaic.grid_x=16", "mosaic.grid_y=12", "mosaic.rotation.var=10", "mosaic.zoom.var=0.2",
        "mosaic.time_offset.var=4", "mosaic.texture=border"},
       false},
      {"mosaic 16x12, end to end to H.264", "mosaic", {"mosaic.grid_x=16", "mosaic.grid_y=12"}, true},
      {"impressionist defaults, analysis + slice + draw", "impressionist", {}, false},
      {"impressionist defaults, end to end to H.264", "impressionist", {}, true},
      {"voronoi defaults, analysis + slice + draw", "voronoi", {}, false},
      {"voronoi defaults, end to end to H.264", "voronoi", {}, true},
      {"voronoi edges + bubbles, end to end to H.264", "voronoi", {"voronoi.edges=2", "voronoi.texture=bubbles"}, true},
      {"mondrian defaults, analysis + slice + draw", "mondrian", {}, false},
      {"mondrian defaults, end to end to H.264", "mondrian", {}, true},
      {"shards example set, slice + draw", "shards", {}, false},
      {"shards example set, end to end to H.264", "shards", {}, true},
      {"timeslice defaults, slice + draw", "timeslice", {}, false},
      {"timeslice wave + 4 echoes, slice + draw", "timeslice", {"timeslice.amplitude=6", "timeslice.echoes=4"}, false},
      {"timeslice defaults, end to end to H.264", "timeslice", {}, true},
      {"mosaic 16x12 + layer b timeslice, mixed", "mosaic", {"mosaic.grid_x=16", "mosaic.grid_y=12", "mix.crossfade=0.5"}, false, "timeslice"},
      {"timeslice + layer b mosaic 16x12, mixed", "timeslice", {"b.mosaic.grid_x=16", "b.mosaic.grid_y=12", "mix.crossfade=0.5"}, false, "mosaic"},
      {"mosaic 16x12 + layer b mosaic 16x12, mixed", "mosaic", {"mosaic.grid_x=16", "mosaic.grid_y=12", "b.mosaic.grid_x=16", "b.mosaic.grid_y=12", "mix.crossfade=0.5"}, false, "mosaic"},
      {"mosaic 16x12, post saturation 1.5", "mosaic", {"mosaic.grid_x=16", "mosaic.grid_y=12", "post.saturation=1.5"}, false},
  };

  const std::filesystem::path scratch =
      std::filesystem::temp_directory_path() / ("cubism-bench-" + std::to_string(getpid()));
  std::filesystem::create_directories(scratch);
  nlohmann::json results = nlohmann::json::array();
  int status = 0;
  std::printf("%-44s %10s %12s %9s %9s %9s %9s %9s %7s\n", ("case at " + size).c_str(),
              "render_fps", "end_to_end", "decode", "analysis", "slice", "draw", "output", "drawn");
  for (const Case& c : cases) {
    cubism::app::SessionOptions options;
    options.input = input;
    options.style = c.style;
    options.style_b = c.style_b;
    options.sets = c.sets;
    options.width = width;
    options.height = height;
    options.out = c.encode ? (scratch / "bench.mp4").string() : "";
    const cubism::app::SessionResult result = cubism::app::run_render(options);
    if (result.exit_code != 0) {
      std::fprintf(stderr, "end_to_end_bench: %s: %s\n", c.name.c_str(), result.error.c_str());
      status = 1;
      continue;
    }
    const auto& s = result.stats;
    std::printf("%-44s %10.1f %12.1f %7.3fms %7.3fms %7.3fms %7.3fms %7.3fms %7lld\n", c.name.c_str(), s.render_fps,
                s.end_to_end_fps, stage_median(s, "capture"), stage_median(s, "analysis"), stage_median(s, "slice"),
                stage_median(s, "draw"), stage_median(s, "output"), static_cast<long long>(s.drawn_median));
    nlohmann::json entry = cubism::app::stats_json(s);
    entry["case"] = c.name;
    results.push_back(entry);
  }
  // Live, headless, 640x480 at 30 fps for 5 s: the frame loop's median work
  // (slice + draw + output) and the p95 of the interval between presented
  // frames (after the first second), without and with --record-output (x264
  // ultrafast on its own thread) and --v4l2-out (a fake loopback device
  // that keeps up). Pixel outputs share one asynchronous read-back: the
  // target is under 1 ms more.
  struct LiveCase {
    const char* name;
    bool record, loopback;
  };
  double bare_p95_ms = 0.0;
  for (const LiveCase& c : {LiveCase{"live", false, false}, LiveCase{"live record-output", true, false},
                            LiveCase{"live v4l2-out", false, true}, LiveCase{"live record-output v4l2-out", true, true}}) {
    cubism::app::SessionOptions options;
    options.input = "synth:pan?size=640x480&fps=30";
    options.style = "mosaic";
    options.window = false;
    options.frames = 150;
    options.presets_folder = "/nonexistent";
    if (c.record) options.record_output = (scratch / "show.mkv").string();
    if (c.loopback) {
      options.v4l2_out = "/dev/video10";
      options.v4l2_device = [] { return std::make_unique<cubism::bench::DiscardingLoopback>(); };
    }
    std::vector<double> intervals_ms;
    intervals_ms.reserve(static_cast<std::size_t>(options.frames));
    std::chrono::steady_clock::time_point last{};
    const cubism::app::SessionResult result = cubism::app::run_live(options, [&](cubism::app::FrameReport& r) {
      const auto now = std::chrono::steady_clock::now();
      if (r.k > 30) intervals_ms.push_back(std::chrono::duration<double, std::milli>(now - last).count());
      last = now;
    });
    if (result.exit_code != 0) {
      std::fprintf(stderr, "end_to_end_bench: %s: %s\n", c.name, result.error.c_str());
      status = 1;
      continue;
    }
    std::sort(intervals_ms.begin(), intervals_ms.end());
    const double p95_ms = intervals_ms.empty() ? 0.0 : intervals_ms[intervals_ms.size() * 95 / 100];
    if (!c.record && !c.loopback) bare_p95_ms = p95_ms;
    const auto& st = result.stats;
    const double loop_ms = stage_median(st, "slice") + stage_median(st, "draw") + stage_median(st, "output");
    std::printf("%-44s %9.3f ms loop (output %7.3f ms), interval p95 %7.3f ms (%+.3f), %lld missed deadlines, "
                "%lld recorded (%lld dropped), %lld to v4l2 (%lld dropped)\n",
                c.name, loop_ms, stage_median(st, "output"), p95_ms, p95_ms - bare_p95_ms,
                static_cast<long long>(st.missed_deadlines), static_cast<long long>(st.output_recorded),
                static_cast<long long>(st.output_record_dropped), static_cast<long long>(st.v4l2_out_written),
                static_cast<long long>(st.v4l2_out_dropped));
    nlohmann::json entry = cubism::app::stats_json(st);
    entry["case"] = c.name;
    entry["loop_median_ms"] = loop_ms;
    entry["interval_p95_ms"] = p95_ms;
    results.push_back(entry);
  }
  std::filesystem::remove_all(scratch);
  if (!results.empty()) std::printf("renderer: %s\n", results[0]["renderer"].get<std::string>().c_str());
  if (!json_path.empty()) std::ofstream(json_path) << results.dump(2) << "\n";
  return status;
}
