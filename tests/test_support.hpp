// What several tests share: temporary folders, image comparison, running
// the `cubism` binary, reading the index pattern off a rendered frame.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "capture/frame.hpp"
#include "capture/frame_source.hpp"
#include "capture/synthetic_source.hpp"

namespace cubism::test {

// A fresh empty folder under the system's temp dir, removed on destruction.
class TempFolder {
 public:
  explicit TempFolder(const std::string& tag);
  ~TempFolder();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// PSNR in dB between two RGB8 images of the same size (infinity when equal).
double psnr(const capture::PixelBuffer& a, const capture::PixelBuffer& b);

// RGB8 PNG I/O (the files are RGB, top row first).
capture::PixelBuffer read_png(const std::filesystem::path& path);
void write_png(const std::filesystem::path& path, const capture::PixelBuffer& image);

capture::IndexReading read_index(const capture::PixelBuffer& image);

struct CommandResult {
  int status = -1;
  std::string output;  // stdout and stderr together
};
// Runs the cubism binary with `arguments` (shell-quoted by the caller).
CommandResult run_cubism(const std::string& arguments);

// An opened source for `uri` (a failure fails the test); `paced`: at its own rate, as live.
std::unique_ptr<capture::FrameSource> open_source(const std::string& uri, bool paced);

// The folder of committed recordings and the golden images.
std::filesystem::path recordings_folder();
std::filesystem::path golden_folder();
// True when CUBISM_UPDATE_GOLDEN=1: golden tests rewrite their references instead of comparing.
bool updating_golden();

}  // namespace cubism::test
