// What the fuzz targets share: the parameters every file may name, and a
// file in memory for the parsers that read a path.
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "live/all_params.hpp"

namespace cubism::fuzz {

// Every parameter a file may name (both layers' styles, the analysis, the
// mix, the camera): what presets, control logs and scenes resolve names against.
inline const live::ParamSet& all_params() {
  static const live::AllParams all;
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
