// The Output interface's shared parts, the file outputs (PNG through
// OpenCV's imgcodecs, MP4 through FFmpeg's libraries, see H264Writer), the
// snapshot, the window and the watch.
#include "render/output.hpp"

#include "render/control_panel.hpp"
#include "render/h264_writer.hpp"
#include "live/echo.hpp"
#include "live/output_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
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

OutputStatus Output::present(RenderTarget&, std::int64_t) { return {}; }
bool Output::wants_frame(std::int64_t) { return true; }
void Output::missed(std::int64_t) {}
OutputStatus Output::write(const capture::PixelBuffer&, std::int64_t) { return {}; }

OutputCounts Output::counts() const {
  return {offered_.load(std::memory_order_relaxed), written_.load(std::memory_order_relaxed),
          dropped_.load(std::memory_order_relaxed)};
}

void Output::count(const OutputStatus& fate) {
  (fate.ok() ? written_ : dropped_).fetch_add(1, std::memory_order_relaxed);
}

std::string Output::begin(int width, int height, double fps) {
  const OutputStatus status = begin(OutputFormat{width, height, fps});
  return status.failed() ? status.message : std::string();
}

std::string Output::present(RenderTarget& frame) {
  const std::int64_t number = transitional_number_++;
  if (needs() == Needs::pixels && !wants_frame(number)) return {};
  count_offered();
  const OutputStatus status = needs() == Needs::target ? present(frame, number) : write(frame.read_back(), number);
  count(status);
  return status.failed() ? status.message : std::string();
}

std::string RgbaReadBack::begin(int width, int height) {
  pixels_.resize(width, height);
  return ring_.create(width, height, 2, 4);
}

const RgbaPixels* RgbaReadBack::take_oldest() {
  const bool landed = ring_.wait_oldest();
  const std::uint8_t* rows = landed ? ring_.map_oldest() : nullptr;
  if (rows) straighten_rows_top_down(rows, pixels_);
  ring_.release_oldest();
  return rows ? &pixels_ : nullptr;
}

void RgbaReadBack::abort() {
  while (!ring_.empty()) ring_.release_oldest();
}

PngSequenceOutput::PngSequenceOutput(std::filesystem::path folder, bool alpha)
    : folder_(std::move(folder)), alpha_(alpha) {}
PngSequenceOutput::~PngSequenceOutput() {
  if (open_) abort();
}

OutputStatus PngSequenceOutput::begin(const OutputFormat& format) {
  std::error_code ec;
  std::filesystem::create_directories(folder_, ec);
  if (ec) return OutputStatus::bad_input("cannot create output folder " + live::shortened(folder_.string()) + ": " + ec.message());
  // The frames go to FOLDER/.partial-PID/, locked while this render lives (a later one removes it if it was cut off).
  if (std::string error = partial_.create(folder_ / "", "", true); !error.empty())
    return OutputStatus::bad_input("cannot write into " + live::shortened(folder_.string()) + ": " + error);
  bgr_.resize(static_cast<std::size_t>(format.width) * format.height * (alpha_ ? 4 : 3));
  if (alpha_)
    if (std::string error = rgba_.begin(format.width, format.height); !error.empty()) {
      partial_.discard();
      return OutputStatus::failure(error);
    }
  frames_ = 0;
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

// RGB to PNG bytes in `png`, through `bgr` as above. "" or why not.
std::string encode_png_through(const capture::PixelBuffer& rgb, std::vector<std::uint8_t>& bgr,
                               std::vector<std::uint8_t>& png) {
  const cv::Mat source(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.rgb.data()));
  bgr.resize(rgb.rgb.size());
  cv::Mat converted(rgb.height, rgb.width, CV_8UC3, bgr.data());
  static const std::vector<int> kFast = {cv::IMWRITE_PNG_COMPRESSION, 1};
  try {
    cv::cvtColor(source, converted, cv::COLOR_RGB2BGR);
    if (!cv::imencode(".png", converted, png, kFast)) return "cannot encode the picture as PNG";
  } catch (const cv::Exception&) {
    return "cannot encode the picture as PNG";
  }
  return {};
}

}  // namespace

std::string write_png(const capture::PixelBuffer& rgb, const std::filesystem::path& path) {
  std::vector<std::uint8_t> bgr;
  return write_png_through(rgb, path, bgr);
}

OutputStatus PngSequenceOutput::write(const capture::PixelBuffer& pixels, std::int64_t) {
  if (std::string error = write_png_through(pixels, partial_.path() / frame_name(frames_), bgr_); !error.empty())
    return OutputStatus::failure(error);
  ++frames_;
  return {};
}

OutputStatus PngSequenceOutput::present(RenderTarget& frame, std::int64_t number) {
  return rgba_.present(frame, number, [this](const RgbaPixels& pixels) { return write_rgba(pixels); });
}

OutputStatus PngSequenceOutput::write_rgba(const RgbaPixels& pixels) {
  const std::filesystem::path path = partial_.path() / frame_name(frames_);
  const cv::Mat source(pixels.height, pixels.width, CV_8UC4, const_cast<std::uint8_t*>(pixels.rgba.data()));
  cv::Mat converted(pixels.height, pixels.width, CV_8UC4, bgr_.data());
  static const std::vector<int> kFast = {cv::IMWRITE_PNG_COMPRESSION, 1};
  try {
    cv::cvtColor(source, converted, cv::COLOR_RGBA2BGRA);
    if (!cv::imwrite(path.string(), converted, kFast)) return OutputStatus::failure("cannot write " + path.string());
  } catch (const cv::Exception&) {
    return OutputStatus::failure("cannot write " + path.string());
  }
  ++frames_;
  return {};
}

OutputStatus PngSequenceOutput::finish() {
  if (alpha_)
    if (OutputStatus status = rgba_.drain([this](const RgbaPixels& pixels) { return write_rgba(pixels); }); status.failed()) {
      abort();
      return status;
    }
  std::error_code ec;
  // Stale frames of an earlier, longer render would read as part of this one.
  for (const auto& entry : std::filesystem::directory_iterator(folder_, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("frame_", 0) == 0 && entry.path().extension() == ".png") std::filesystem::remove(entry.path(), ec);
  }
  for (std::int64_t k = 0; k < frames_; ++k) {
    std::filesystem::rename(partial_.path() / frame_name(k), folder_ / frame_name(k), ec);
    if (ec) return OutputStatus::failure("cannot move frames into " + live::shortened(folder_.string()) + ": " + ec.message());
  }
  partial_.discard();
  open_ = false;
  return {};
}

void PngSequenceOutput::abort() {
  rgba_.abort();
  partial_.discard();
  open_ = false;
}

struct IntermediateOutput::Encoder {
  IntermediateWriter writer;
};

IntermediateOutput::IntermediateOutput(std::filesystem::path file, bool alpha) : file_(std::move(file)), alpha_(alpha) {}
IntermediateOutput::~IntermediateOutput() {
  if (encoder_) abort();
}

OutputStatus IntermediateOutput::begin(const OutputFormat& format) {
  std::error_code ec;
  if (file_.has_parent_path()) std::filesystem::create_directories(file_.parent_path(), ec);
  live::OutputFile target;
  if (std::string error = live::resolve_output_file(file_, false, target); !error.empty())
    return OutputStatus::bad_input("--out " + error);
  const std::string extension = file_.extension().string();
  if (std::string error = partial_.create(target.path, extension); !error.empty()) return OutputStatus::bad_input(error);
  encoder_ = std::make_unique<Encoder>();
  std::string error = encoder_->writer.open(partial_.path(), extension, format.width, format.height, format.fps, alpha_);
  if (error.empty() && alpha_) error = rgba_.begin(format.width, format.height);
  if (!error.empty()) {
    encoder_.reset();
    partial_.discard();
    return OutputStatus::bad_input(error);
  }
  return {};
}

OutputStatus IntermediateOutput::write(const capture::PixelBuffer& pixels, std::int64_t) {
  if (std::string error = encoder_->writer.write_rgb(pixels.rgb.data()); !error.empty()) return OutputStatus::failure(error);
  return {};
}

OutputStatus IntermediateOutput::write_rgba(const RgbaPixels& pixels) {
  if (std::string error = encoder_->writer.write_rgba(pixels.rgba.data()); !error.empty()) return OutputStatus::failure(error);
  return {};
}

OutputStatus IntermediateOutput::present(RenderTarget& frame, std::int64_t number) {
  return rgba_.present(frame, number, [this](const RgbaPixels& pixels) { return write_rgba(pixels); });
}

OutputStatus IntermediateOutput::finish() {
  if (alpha_)
    if (OutputStatus status = rgba_.drain([this](const RgbaPixels& pixels) { return write_rgba(pixels); }); status.failed()) {
      abort();
      return status;
    }
  const std::string error = encoder_->writer.finish();
  encoder_.reset();
  if (!error.empty()) {
    partial_.discard();
    return OutputStatus::failure(error);
  }
  if (std::string moved = partial_.commit(); !moved.empty()) return OutputStatus::failure(moved);
  return {};
}

void IntermediateOutput::abort() {
  rgba_.abort();
  encoder_.reset();
  partial_.discard();
}

struct Mp4Output::Encoder {
  H264Writer writer;
};

Mp4Output::Mp4Output(std::filesystem::path file) : file_(std::move(file)) {}
Mp4Output::~Mp4Output() {
  if (encoder_) abort();
}

OutputStatus Mp4Output::begin(const OutputFormat& format) {
  std::error_code ec;
  if (file_.has_parent_path()) std::filesystem::create_directories(file_.parent_path(), ec);
  // A symlink writes its target; a folder, a device or what cannot be written is refused before the first frame.
  live::OutputFile target;
  if (std::string error = live::resolve_output_file(file_, false, target); !error.empty())
    return OutputStatus::bad_input("--out " + error);
  // FILE.partial-PID.mp4 beside the target, locked while this render writes it.
  if (std::string error = partial_.create(target.path, ".mp4"); !error.empty()) return OutputStatus::bad_input(error);
  target_ = target.path;
  encoder_ = std::make_unique<Encoder>();
  if (std::string error = encoder_->writer.open(partial_.path(), format.width, format.height, format.fps); !error.empty()) {
    encoder_.reset();
    partial_.discard();
    return OutputStatus::bad_input(error);
  }
  return {};
}

OutputStatus Mp4Output::write(const capture::PixelBuffer& pixels, std::int64_t) {
  if (std::string error = encoder_->writer.write(pixels); !error.empty()) return OutputStatus::failure(error);
  return {};
}

OutputStatus Mp4Output::finish() {
  const std::string error = encoder_->writer.finish();
  encoder_.reset();
  if (!error.empty()) {
    partial_.discard();
    return OutputStatus::failure(error);
  }
  if (std::string moved = partial_.commit(); !moved.empty()) return OutputStatus::failure(moved);
  return {};
}

void Mp4Output::abort() {
  encoder_.reset();
  partial_.discard();
}

void SnapshotOutput::request(std::filesystem::path file) {
  asked_ = std::move(file);
  asking_ = true;
}

OutputStatus SnapshotOutput::begin(const OutputFormat& format) {
  bgr_.resize(static_cast<std::size_t>(format.width) * format.height * 3);
  taken_.reserve(4);
  return {};
}

bool SnapshotOutput::wants_frame(std::int64_t number) {
  if (!asking_) return false;
  asking_ = false;
  std::lock_guard lock(mutex_);
  taken_.emplace_back(number, std::move(asked_));
  return true;
}

void SnapshotOutput::missed(std::int64_t number) {
  std::lock_guard lock(mutex_);
  for (auto it = taken_.begin(); it != taken_.end(); ++it)
    if (it->first == number) {
      if (!asking_) {  // the next frame instead, unless a newer request came
        asked_ = std::move(it->second);
        asking_ = true;
      }
      taken_.erase(it);
      return;
    }
}

OutputStatus SnapshotOutput::write(const capture::PixelBuffer& pixels, std::int64_t number) {
  std::filesystem::path file;
  {
    std::lock_guard lock(mutex_);
    const auto it = std::find_if(taken_.begin(), taken_.end(), [&](const auto& t) { return t.first == number; });
    if (it == taken_.end()) return OutputStatus::dropped_frame();
    file = std::move(it->second);
    taken_.erase(it);
  }
  // Encoded here, written as every output file is (live/output_file.hpp):
  // a partial moved into place, a symlink's target, a device in place.
  if (std::string error = encode_png_through(pixels, bgr_, png_); !error.empty())
    return OutputStatus::dropped_frame("snapshot: " + live::shortened(file.string()) + ": " + error);
  const std::string_view bytes(reinterpret_cast<const char*>(png_.data()), png_.size());
  if (std::string error = live::write_output_file(file, bytes); !error.empty())
    return OutputStatus::dropped_frame("snapshot: " + error);
  return OutputStatus::noted("snapshot: " + live::shortened(file.string()));
}

OutputStatus WindowOutput::present(RenderTarget& frame, std::int64_t) {
  int width = 0, height = 0;
  window_.framebuffer_size(width, height);
  frame.blit_to_window(width, height);
  window_.begin_gui();
  if (!messages_.empty()) draw_messages(messages_);
  if (overlay_) overlay_();
  window_.end_frame();
  return {};
}

WatchOutput::WatchOutput(int width, double looks_per_second, PictureCallback on_picture)
    : width_(width), looks_per_second_(looks_per_second), on_picture_(std::move(on_picture)) {}

void WatchOutput::set_paused(bool paused) {
  if (paused_ && !paused) last_look_ = -1;
  paused_ = paused;
}

OutputStatus WatchOutput::begin(const OutputFormat& format) {
  if (width_ < 2 || format.width <= 0 || format.height <= 0)
    return OutputStatus::bad_input("watch: no picture " + std::to_string(width_) + " wide of a " +
                                   std::to_string(format.width) + "x" + std::to_string(format.height) + " frame");
  height_ = std::max(16, format.height * width_ / format.width);
  every_ = format.fps > 0 && looks_per_second_ > 0
               ? std::max<std::int64_t>(1, std::llround(format.fps / looks_per_second_))
               : 1;
  last_look_ = -1;
  try {
    small_ = std::make_unique<RenderTarget>(width_, height_);
    picture_.resize(width_, height_);
  } catch (const std::exception& e) {
    small_.reset();
    return OutputStatus::failure(std::string("watch: ") + e.what());
  }
  if (std::string error = ring_.create(width_, height_, 2); !error.empty()) {
    small_.reset();
    return OutputStatus::failure("watch: " + error);
  }
  return {};
}

// Hands the oldest picture in flight to on_picture_ once it has landed
// (`wait`: waiting for it). False: not landed yet, or (waiting) lost.
bool WatchOutput::deliver(bool wait) {
  if (!(wait ? ring_.wait_oldest() : ring_.oldest_ready())) {
    if (wait) ring_.release_oldest();
    return false;
  }
  const std::int64_t number = ring_.oldest_number();
  const std::uint8_t* rows = ring_.map_oldest();
  if (rows) copy_rows_top_down(rows, picture_);
  ring_.release_oldest();
  if (rows && on_picture_) on_picture_(number, picture_);
  return rows != nullptr;
}

OutputStatus WatchOutput::present(RenderTarget& frame, std::int64_t number) {
  while (!ring_.empty() && ring_.oldest_ready()) deliver(false);
  const RenderTarget* source = std::exchange(source_, nullptr);
  if (paused_ || (last_look_ >= 0 && number - last_look_ < every_) || ring_.full()) return {};
  last_look_ = number;
  (source ? *source : frame).copy_to(*small_);
  ring_.start(*small_, number);
  return {};
}

OutputStatus WatchOutput::finish() {
  bool lost = false;
  while (!ring_.empty()) lost = !deliver(true) || lost;
  small_.reset();
  if (lost) return OutputStatus::failure("watch: the last picture could not be read back");
  return {};
}

void WatchOutput::abort() {
  while (!ring_.empty()) ring_.release_oldest();
  small_.reset();
}

namespace {
bool ends_with(const std::string& text, const char* end) {
  const std::size_t n = std::char_traits<char>::length(end);
  return text.size() > n && text.compare(text.size() - n, n, end) == 0;
}
}  // namespace

std::unique_ptr<Output> make_file_output(const std::string& out, std::string& error, bool alpha) {
  if (ends_with(out, ".mp4")) return std::make_unique<Mp4Output>(out);
  if (ends_with(out, ".mov") || ends_with(out, ".mkv")) return std::make_unique<IntermediateOutput>(out, alpha);
  if (!out.empty() && out.back() == '/') return std::make_unique<PngSequenceOutput>(out, alpha);
  error = "--out " + live::quoted(out) + ": expected a file ending in .mp4, .mov or .mkv, or a folder ending in /";
  return nullptr;
}

bool file_output_takes_alpha(const std::string& out) {
  return ends_with(out, ".mov") || ends_with(out, ".mkv") || (!out.empty() && out.back() == '/');
}

}  // namespace cubism::render
