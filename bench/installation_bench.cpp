// What an installation's scene changes cost: unpaced, the time a frame
// takes with no change and with a change (and a one-frame crossfade) every
// 10 frames, so the cost of one change; paced, at the output rate, the
// missed deadlines over the same run with and without changes.
//
// usage: installation_bench [--size WxH] [--json FILE] (--help)
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "app/installation.hpp"
#include "app/session.hpp"
#include "bench/bench_cli.hpp"

namespace {

using cubism::app::InstallOptions;
using cubism::app::InstallResult;

// Two scenes of the bundled recordings, mosaic, turns of `turn_seconds`.
InstallOptions playlist(int width, int height, double turn_seconds, double crossfade, bool paced) {
  InstallOptions options;
  options.window = false;
  options.paced = paced;
  auto& c = options.config;
  c.width = width;
  c.height = height;
  c.fps = 25.0;
  c.crossfade = crossfade;
  for (const char* clip : {"street-640x480.mp4", "ball-320x240.mp4"}) {
    cubism::app::SceneConfig scene;
    scene.input = std::string(CUBISM_RECORDINGS_DIR) + "/" + clip;
    scene.style = "mosaic";
    scene.duration = turn_seconds;
    scene.name = clip;
    c.scenes.push_back(scene);
  }
  return options;
}

struct Timed {
  InstallResult result;
  double seconds = 0.0;
};

Timed run(InstallOptions options, std::int64_t frames) {
  options.frames = frames;
  const auto start = std::chrono::steady_clock::now();
  Timed timed;
  timed.result = cubism::app::run_installation(options);
  timed.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return timed;
}

}  // namespace

int main(int argc, char** argv) {
  std::string size = "640x480", json_path;
  CLI::App cli{"An installation's scene changes, unpaced and paced at 25 fps."};
  cubism::bench::add_size_option(cli, size);
  cli.add_option("--json", json_path, "write the figures here");
  CLI11_PARSE(cli, argc, argv);
  int width = 0, height = 0;
  cubism::app::parse_size(size, width, height);
  constexpr std::int64_t kUnpaced = 1000, kPaced = 250;
  // Unpaced: frame time without changes, and with 100 of them (turns of 10 frames).
  const Timed steady = run(playlist(width, height, 1000.0, 0.0, false), kUnpaced);
  const Timed changing = run(playlist(width, height, 0.4, 0.04, false), kUnpaced);
  const double frame_ms = steady.seconds * 1e3 / kUnpaced;
  const double change_ms =
      (changing.seconds - steady.seconds) * 1e3 / static_cast<double>(std::max<std::int64_t>(1, changing.result.scene_starts - 1));
  std::printf("installation %s unpaced: %.2f ms a frame without scene changes; a scene change (open, fill, one-frame "
              "crossfade, close) adds %.1f ms (%lld changes in %lld frames)\n",
              size.c_str(), frame_ms, change_ms, static_cast<long long>(changing.result.scene_starts - 1),
              static_cast<long long>(kUnpaced));
  // Paced at 25 fps: missed deadlines without and with a change (and a 1 s crossfade) every 2 s.
  const Timed paced_steady = run(playlist(width, height, 1000.0, 0.0, true), kPaced);
  const Timed paced_changing = run(playlist(width, height, 2.0, 1.0, true), kPaced);
  std::printf("installation %s paced at 25 fps, %lld frames: %lld missed deadlines without scene changes, %lld with %lld "
              "changes (1 s crossfades)\n",
              size.c_str(), static_cast<long long>(kPaced), static_cast<long long>(paced_steady.result.missed_deadlines),
              static_cast<long long>(paced_changing.result.missed_deadlines),
              static_cast<long long>(paced_changing.result.scene_starts - 1));
  if (!json_path.empty()) {
    const nlohmann::json json = {{"size", size},
                                 {"unpaced_frame_ms", frame_ms},
                                 {"unpaced_scene_change_ms", change_ms},
                                 {"paced_frames", kPaced},
                                 {"paced_missed_without_changes", paced_steady.result.missed_deadlines},
                                 {"paced_missed_with_changes", paced_changing.result.missed_deadlines},
                                 {"paced_changes", paced_changing.result.scene_starts - 1}};
    std::ofstream(json_path) << json.dump(2) << '\n';
  }
  return 0;
}
