// Installation configs (app/install_config.*, docs/installation.toml): any
// TOML text parses to a config or one "NAME:LINE:COLUMN: what" line, never
// an exception, and a config that parses holds only finite, positive times.
// Relative paths are taken from a folder the target makes once, holding what
// the seeds name: clip.mp4 (an empty file: a config only checks that a file
// input is there), set.json (a shard set) and presets/calm.toml.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

#include "app/install_config.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace {

void write(const std::filesystem::path& file, const char* text) {
  std::FILE* f = std::fopen(file.c_str(), "w");
  cubism::fuzz::require(f != nullptr, "cannot write the installation's files");
  std::fputs(text, f);
  std::fclose(f);
}

std::filesystem::path installation_folder() {
  char name[] = "/tmp/cubism-fuzz-install.XXXXXX";
  const char* made = mkdtemp(name);
  cubism::fuzz::require(made != nullptr, "cannot make a folder for the relative paths");
  const std::filesystem::path folder = made;
  std::filesystem::create_directory(folder / "presets");
  write(folder / "clip.mp4", "");
  write(folder / "set.json", R"({"lines": [{"keys": [{"t": 0, "a": [0.5, 0], "b": [0.5, 1]}]}]})");
  write(folder / "presets" / "calm.toml", "style = \"mosaic\"\nfade = 2.0\n[params]\n\"mosaic.zoom\" = 1.25\n");
  return folder;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path folder = installation_folder();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  cubism::app::InstallConfig config;
  const std::string error = cubism::app::parse_install_config(text, "fuzz.toml", folder, config);
  if (!error.empty()) {
    cubism::fuzz::require(error.find('\n') == std::string::npos, "an installation config error is more than one line", error);
    return 0;
  }
  cubism::fuzz::require(config.fps > 0.0 && std::isfinite(config.fps), "an installation's fps is not a positive number");
  cubism::fuzz::require(config.crossfade >= 0.0 && std::isfinite(config.crossfade),
                        "an installation's crossfade is not a finite time");
  for (const auto& scene : config.scenes) {
    cubism::fuzz::require(scene.duration >= 0.0 && std::isfinite(scene.duration), "a scene's duration is not a finite time");
    cubism::fuzz::require(scene.camera_fps > 0.0 && std::isfinite(scene.camera_fps),
                          "a scene's camera_fps is not a positive number");
  }
  return 0;
}
