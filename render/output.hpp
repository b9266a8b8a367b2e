// Where rendered frames go: a window, an H.264 MP4, a PNG sequence, or
// nowhere (benchmarks). File outputs write to a partial name and move into
// place only on finish(), so an interrupted run leaves nothing that looks complete.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "render/gl_context.hpp"
#include "render/render_target.hpp"

namespace cubism::render {

class Output {
 public:
  virtual ~Output() = default;
  // Before the first frame. Returns an empty string, or one line naming what is wrong.
  virtual std::string begin(int width, int height, double fps) = 0;
  // GL thread, once per output frame. Returns an empty string, or what went wrong.
  virtual std::string present(RenderTarget& target) = 0;
  // After the last frame: makes the result visible under its final name.
  virtual std::string finish() = 0;
  // Instead of finish(): removes whatever was partly written.
  virtual void abort() = 0;
};

class NullOutput final : public Output {
 public:
  std::string begin(int, int, double) override { return {}; }
  std::string present(RenderTarget&) override { return {}; }
  std::string finish() override { return {}; }
  void abort() override {}
};

// Frames frame_00000.png, frame_00001.png, ... in `folder`.
class PngSequenceOutput final : public Output {
 public:
  explicit PngSequenceOutput(std::filesystem::path folder);
  ~PngSequenceOutput() override;
  std::string begin(int width, int height, double fps) override;
  std::string present(RenderTarget& target) override;
  std::string finish() override;
  void abort() override;

 private:
  std::filesystem::path folder_, partial_;
  std::int64_t frames_ = 0;
  std::vector<std::uint8_t> bgr_;
  bool open_ = false;
};

// H.264 in MP4 through FFmpeg.
class Mp4Output final : public Output {
 public:
  explicit Mp4Output(std::filesystem::path file);
  ~Mp4Output() override;
  std::string begin(int width, int height, double fps) override;
  std::string present(RenderTarget& target) override;
  std::string finish() override;
  void abort() override;

 private:
  struct Encoder;
  std::filesystem::path file_, partial_;
  std::unique_ptr<Encoder> encoder_;
};

// The live window: shows the target letterboxed, with any messages and the
// overlay (the control panel) drawn over it through Dear ImGui.
class WindowOutput final : public Output {
 public:
  explicit WindowOutput(WindowContext& window) : window_(window) {}
  // Called each frame between the blit and the swap, where ImGui may draw.
  void set_overlay(std::function<void()> overlay) { overlay_ = std::move(overlay); }
  std::string begin(int, int, double) override { return {}; }
  std::string present(RenderTarget& target) override;
  std::string finish() override { return {}; }
  void abort() override {}
  // Shown on every frame until replaced; empty: none.
  void set_messages(const std::vector<std::string>& lines) { messages_ = lines; }

 private:
  WindowContext& window_;
  std::vector<std::string> messages_;
  std::function<void()> overlay_;
};

// Reads an image (PNG, JPEG, ...) as RGB, scaled to width x height. "" or what is wrong with it.
std::string read_image(const std::filesystem::path& path, int width, int height, capture::PixelBuffer& out);

// Writes `rgb` to a PNG (fast compression). "" or what went wrong.
std::string write_png(const capture::PixelBuffer& rgb, const std::filesystem::path& path);

// Picks the output a command-line OUT names: "*.mp4" a video, "*/" a PNG folder.
// Returns nullptr and sets `error` otherwise.
std::unique_ptr<Output> make_file_output(const std::string& out, std::string& error);

}  // namespace cubism::render
