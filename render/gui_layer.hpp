// Dear ImGui's draw data over a framebuffer, through a cache. The GUI is
// rendered into a texture only when what it draws changed since the last
// frame (a hash of its vertices, indices and commands); every frame the
// texture is composited over the frame inside the GUI's bounds. A still
// panel then costs one textured quad a frame instead of its every layer,
// which matters on a software rasteriser. GL thread only.
#pragma once

#include <cstdint>

#include "render/gl.hpp"
#include "render/shader_library.hpp"

struct ImDrawData;

namespace cubism::render {

class GuiLayer {
 public:
  GuiLayer();
  ~GuiLayer();
  GuiLayer(const GuiLayer&) = delete;
  GuiLayer& operator=(const GuiLayer&) = delete;

  // Draws `data` (after ImGui::Render) over `framebuffer`, which is width x height.
  void draw(ImDrawData* data, GLuint framebuffer, int width, int height);
  // How many frames re-rendered the GUI (tests, benchmarks).
  std::uint64_t redraws() const { return redraws_; }

 private:
  static std::uint64_t signature(const ImDrawData* data);
  void resize(int width, int height);

  ShaderLibrary shaders_;
  ShaderProgram& composite_;
  GLuint framebuffer_ = 0, texture_ = 0, vertex_array_ = 0;
  int width_ = 0, height_ = 0;
  std::uint64_t last_signature_ = 0;
  bool cached_ = false;
  int x0_ = 0, y0_ = 0, x1_ = 0, y1_ = 0;  // the GUI's bounds, framebuffer pixels, y down
  std::uint64_t redraws_ = 0;
};

}  // namespace cubism::render
