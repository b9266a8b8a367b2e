// Shared test support.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>
#include <sys/wait.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace cubism::test {

TempFolder::TempFolder(const std::string& tag) {
  std::random_device random;
  path_ = std::filesystem::temp_directory_path() / ("cubism-test-" + tag + "-" + std::to_string(random()));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

TempFolder::~TempFolder() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

double psnr(const capture::PixelBuffer& a, const capture::PixelBuffer& b) {
  if (a.width != b.width || a.height != b.height) throw std::invalid_argument("psnr: sizes differ");
  double sum = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = static_cast<double>(a.rgb[i]) - static_cast<double>(b.rgb[i]);
    sum += d * d;
  }
  const double mse = sum / static_cast<double>(a.rgb.size());
  if (mse == 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

capture::PixelBuffer read_png(const std::filesystem::path& path) {
  const cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error("cannot read " + path.string());
  capture::PixelBuffer image;
  image.resize(bgr.cols, bgr.rows);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, image.rgb.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return image;
}

void write_png(const std::filesystem::path& path, const capture::PixelBuffer& image) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::filesystem::create_directories(path.parent_path());
  if (!cv::imwrite(path.string(), bgr)) throw std::runtime_error("cannot write " + path.string());
}

capture::IndexReading read_index(const capture::PixelBuffer& image) {
  return capture::read_index_pattern(image.rgb.data(), image.width, image.height, image.width * 3, false);
}

CommandResult run_cubism(const std::string& arguments) {
  const std::string command = std::string(CUBISM_BINARY) + " " + arguments + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> chunk{};
  std::size_t n = 0;
  while ((n = fread(chunk.data(), 1, chunk.size(), pipe)) > 0) result.output.append(chunk.data(), n);
  const int status = pclose(pipe);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::filesystem::path recordings_folder() { return std::filesystem::path(CUBISM_TEST_DATA) / ".." / "recordings"; }
std::filesystem::path golden_folder() { return std::filesystem::path(CUBISM_TEST_DATA) / "golden"; }

bool updating_golden() {
  const char* flag = std::getenv("CUBISM_UPDATE_GOLDEN");
  return flag && std::string(flag) == "1";
}

std::unique_ptr<capture::FrameSource> open_source(const std::string& uri, bool paced) {
  capture::SourceOptions options;
  options.paced = paced;
  std::string error;
  auto source = capture::make_source(uri, options, error);
  EXPECT_TRUE(source) << error;
  if (source) {
    EXPECT_EQ(source->open(), "");
  }
  return source;
}

}  // namespace cubism::test
