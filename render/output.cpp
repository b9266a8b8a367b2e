// The file outputs (PNG through OpenCV's imgcodecs, MP4 through FFmpeg's
// libraries, see H264Writer) and the window output.
#include "render/output.hpp"

#include "render/control_panel.hpp"
#include "render/h264_writer.hpp"

#include <cstdio>
#include <system_error>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

namespace cubism::render {

namespace {
std::string frame_name(std::int64_t k) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%05lld.png", static_cast<long long>(k));
  return name;
}
}  // namespace

PngSequenceOutput::PngSequenceOutput(std::filesystem::path folder) : folder_(std::move(folder)) {}
PngSequenceOutput::~PngSequenceOutput() {
  if (open_) abort();
}

std::string PngSequenceOutput::begin(int, int, double) {
  std::error_code ec;
  std::filesystem::create_directories(folder_, ec);
  if (ec) return "cannot create output folder " + folder_.string() + ": " + ec.message();
  partial_ = folder_ / (".partial-" + std::to_string(::getpid()));
  std::filesystem::remove_all(partial_, ec);
  std::filesystem::create_directories(partial_, ec);
  if (ec) return "cannot write into " + folder_.string() + ": " + ec.message();
  open_ = true;
  return {};
}

std::string read_image(const std::filesystem::path& path, int width, int height, capture::PixelBuffer& out) {
  cv::Mat bgr;
  try {
    bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
  }
  if (bgr.empty())
    return path.string() + (std::filesystem::exists(path) ? ": not an image" : ": no such file");
  out.resize(width, height);
  cv::Mat scaled;
  cv::resize(bgr, scaled, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  cv::Mat rgb(height, width, CV_8UC3, out.rgb.data());
  cv::cvtColor(scaled, rgb, cv::COLOR_BGR2RGB);
  return {};
}

namespace {

// RGB to a PNG through `bgr` (OpenCV's order; reused across frames, so a sequence allocates nothing).
std::string write_png_through(const capture::PixelBuffer& rgb, const std::filesystem::path& path, std::vector<std::uint8_t>& bgr) {
  const cv::Mat source(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.rgb.data()));
  bgr.resize(rgb.rgb.size());
  cv::Mat converted(rgb.height, rgb.width, CV_8UC3, bgr.data());
  cv::cvtColor(source, converted, cv::COLOR_RGB2BGR);
  static const std::vector<int> kFast = {cv::IMWRITE_PNG_COMPRESSION, 1};
  try {
    if (!cv::imwrite(path.string(), converted, kFast)) return "cannot write " + path.string();
  } catch (const cv::Exception&) {
    return "cannot write " + path.string();
  }
  return {};
}

}  // namespace

std::string write_png(const capture::PixelBuffer& rgb, const std::filesystem::path& path) {
  std::vector<std::uint8_t> bgr;
  return write_png_through(rgb, path, bgr);
}

std::string PngSequenceOutput::present(RenderTarget& target) {
  if (std::string error = write_png_through(target.read_back(), partial_ / frame_name(frames_), bgr_); !error.empty())
    return error;
  ++frames_;
  return {};
}

std::string PngSequenceOutput::finish() {
  std::error_code ec;
  // Stale frames of an earlier, longer render would read as part of this one.
  for (const auto& entry : std::filesystem::directory_iterator(folder_, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("frame_", 0) == 0 && entry.path().extension() == ".png") std::filesystem::remove(entry.path(), ec);
  }
  for (std::int64_t k = 0; k < frames_; ++k) {
    std::filesystem::rename(partial_ / frame_name(k), folder_ / frame_name(k), ec);
    if (ec) return "cannot move frames into " + folder_.string() + ": " + ec.message();
  }
  std::filesystem::remove_all(partial_, ec);
  open_ = false;
  return {};
}

void PngSequenceOutput::abort() {
  std::error_code ec;
  std::filesystem::remove_all(partial_, ec);
  open_ = false;
}

struct Mp4Output::Encoder {
  H264Writer writer;
};

Mp4Output::Mp4Output(std::filesystem::path file) : file_(std::move(file)) {
  partial_ = file_;
  partial_ += ".partial.mp4";
}
Mp4Output::~Mp4Output() {
  if (encoder_) abort();
}

std::string Mp4Output::begin(int width, int height, double fps) {
  std::error_code ec;
  if (file_.has_parent_path()) std::filesystem::create_directories(file_.parent_path(), ec);
  encoder_ = std::make_unique<Encoder>();
  if (std::string error = encoder_->writer.open(partial_, width, height, fps); !error.empty()) {
    encoder_.reset();
    std::filesystem::remove(partial_, ec);
    return error;
  }
  return {};
}

std::string Mp4Output::present(RenderTarget& target) {
  return encoder_->writer.write(target.read_back());
}

std::string Mp4Output::finish() {
  const std::string error = encoder_->writer.finish();
  encoder_.reset();
  std::error_code ec;
  if (!error.empty()) {
    std::filesystem::remove(partial_, ec);
    return error;
  }
  std::filesystem::rename(partial_, file_, ec);
  if (ec) return "cannot move " + partial_.string() + " to " + file_.string() + ": " + ec.message();
  return {};
}

void Mp4Output::abort() {
  encoder_.reset();
  std::error_code ec;
  std::filesystem::remove(partial_, ec);
}

std::string WindowOutput::present(RenderTarget& target) {
  int width = 0, height = 0;
  window_.framebuffer_size(width, height);
  target.blit_to_window(width, height);
  window_.begin_gui();
  if (!messages_.empty()) draw_messages(messages_);
  if (overlay_) overlay_();
  window_.end_frame();
  return {};
}

std::unique_ptr<Output> make_file_output(const std::string& out, std::string& error) {
  if (out.size() > 4 && out.compare(out.size() - 4, 4, ".mp4") == 0) return std::make_unique<Mp4Output>(out);
  if (!out.empty() && out.back() == '/') return std::make_unique<PngSequenceOutput>(out);
  error = "--out " + out + ": expected a file ending in .mp4 or a folder ending in /";
  return nullptr;
}

}  // namespace cubism::render
