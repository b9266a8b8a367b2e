// What the fuzz targets share: the parameters every file may name, and a
// file in memory for the parsers that read a path.
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "live/camera_params.hpp"
#include "live/frame_analyser.hpp"
#include "live/mix.hpp"
#include "live/param_set.hpp"
#include "live/style.hpp"

namespace cubism::fuzz {

// Every style's parameters (layer a, and layer b under "b."), the analysis,
// the mix and the camera: what presets, control logs and scenes resolve names against.
inline const live::ParamSet& all_params() {
  struct All {
    live::ParamSet params;
    std::vector<std::unique_ptr<live::Style>> styles;
    All() {
      for (const char* prefix : {"", "b."}) {
        params.set_prefix(prefix);
        for (const live::StyleEntry& entry : live::style_catalog()) {
          styles.push_back(entry.make(1));
          styles.back()->declare(params);
        }
      }
      params.set_prefix("");
      live::declare_analysis_params(params);
      live::declare_mix_params(params);
      live::declare_camera_params(params);
    }
  };
  static const All all;
  return all.params;
}

// A file that holds the fuzz input, in memory (memfd): parsers that take a
// path read it as /proc/self/fd/N, so nothing touches the disk.
class MemoryFile {
 public:
  MemoryFile() : fd_(memfd_create("cubism-fuzz", MFD_CLOEXEC)) {
    if (fd_ < 0) {
      std::perror("memfd_create");
      std::abort();
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  // Replaces the file's contents with the `size` bytes at `data`; returns its path.
  const std::string& hold(const std::uint8_t* data, std::size_t size) {
    if (ftruncate(fd_, 0) != 0 || (size > 0 && pwrite(fd_, data, size, 0) != static_cast<ssize_t>(size))) {
      std::perror("memfd write");
      std::abort();
    }
    return path_;
  }

 private:
  int fd_;
  std::string path_;
};

// Stops the run with a message when a property the parser promises fails (libFuzzer keeps the input).
// `detail` (the parser's message, say) is printed after it, cut to 400 bytes.
inline void require(bool holds, const char* what, const std::string& detail = "") {
  if (!holds) {
    std::fprintf(stderr, "fuzz: %s\n", what);
    if (!detail.empty()) std::fprintf(stderr, "fuzz: it said: %.400s\n", detail.c_str());
    std::abort();
  }
}

}  // namespace cubism::fuzz
