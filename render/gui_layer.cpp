#include "render/gui_layer.hpp"

#include <algorithm>
#include <cstring>

#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

namespace cubism::render {
namespace {

// A fast 64-bit hash of raw bytes, a word at a time: equal draw data gives
// equal signatures; a change anywhere almost surely changes it.
std::uint64_t mix(std::uint64_t hash, const void* bytes, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(bytes);
  constexpr std::uint64_t kMultiplier = 0x9E3779B97F4A7C15ull;
  std::size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    std::uint64_t word;
    std::memcpy(&word, p + i, 8);
    hash = (hash ^ word) * kMultiplier;
    hash ^= hash >> 29;
  }
  std::uint64_t tail = size;
  for (; i < size; ++i) tail = (tail << 8) | p[i];
  hash = (hash ^ tail) * kMultiplier;
  return hash ^ (hash >> 32);
}

}  // namespace

GuiLayer::GuiLayer() : composite_(shaders_.load("gui_composite.vert", "gui_composite.frag")) {
  glGenVertexArrays(1, &vertex_array_);
}

GuiLayer::~GuiLayer() {
  if (framebuffer_) glDeleteFramebuffers(1, &framebuffer_);
  if (texture_) glDeleteTextures(1, &texture_);
  if (vertex_array_) glDeleteVertexArrays(1, &vertex_array_);
}

void GuiLayer::resize(int width, int height) {
  if (width == width_ && height == height_ && framebuffer_) return;
  width_ = width;
  height_ = height;
  if (!texture_) glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindTexture(GL_TEXTURE_2D, 0);
  if (!framebuffer_) glGenFramebuffers(1, &framebuffer_);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, texture_, 0);
  cached_ = false;
}

std::uint64_t GuiLayer::signature(const ImDrawData* data) {
  std::uint64_t hash = mix(0, &data->DisplaySize, sizeof data->DisplaySize);
  for (int n = 0; n < data->CmdListsCount; ++n) {
    const ImDrawList* list = data->CmdLists[n];
    hash = mix(hash, list->VtxBuffer.Data, static_cast<std::size_t>(list->VtxBuffer.Size) * sizeof(ImDrawVert));
    hash = mix(hash, list->IdxBuffer.Data, static_cast<std::size_t>(list->IdxBuffer.Size) * sizeof(ImDrawIdx));
    for (const ImDrawCmd& cmd : list->CmdBuffer) {
      hash = mix(hash, &cmd.ClipRect, sizeof cmd.ClipRect);
      const auto texture = reinterpret_cast<std::uintptr_t>(cmd.TextureId);
      const unsigned counts[3] = {cmd.ElemCount, cmd.IdxOffset, cmd.VtxOffset};
      hash = mix(hash, &texture, sizeof texture);
      hash = mix(hash, counts, sizeof counts);
    }
  }
  return hash;
}

void GuiLayer::draw(ImDrawData* data, GLuint framebuffer, int width, int height) {
  if (!data || data->CmdListsCount == 0 || width <= 0 || height <= 0) return;
  resize(width, height);
  const std::uint64_t now = signature(data);
  if (!cached_ || now != last_signature_) {
    glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
    glViewport(0, 0, width, height);
    glDisable(GL_SCISSOR_TEST);
    glClearColor(0, 0, 0, 0);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(data);
    // The union of what the commands may touch, in framebuffer pixels.
    const float sx = data->FramebufferScale.x, sy = data->FramebufferScale.y;
    float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
    for (int n = 0; n < data->CmdListsCount; ++n)
      for (const ImDrawCmd& cmd : data->CmdLists[n]->CmdBuffer) {
        if (cmd.ElemCount == 0) continue;
        x0 = std::min(x0, (cmd.ClipRect.x - data->DisplayPos.x) * sx);
        y0 = std::min(y0, (cmd.ClipRect.y - data->DisplayPos.y) * sy);
        x1 = std::max(x1, (cmd.ClipRect.z - data->DisplayPos.x) * sx);
        y1 = std::max(y1, (cmd.ClipRect.w - data->DisplayPos.y) * sy);
      }
    x0_ = std::clamp(static_cast<int>(x0), 0, width);
    y0_ = std::clamp(static_cast<int>(y0), 0, height);
    x1_ = std::clamp(static_cast<int>(x1 + 1.0f), 0, width);
    y1_ = std::clamp(static_cast<int>(y1 + 1.0f), 0, height);
    last_signature_ = now;
    cached_ = true;
    ++redraws_;
  }
  if (x1_ <= x0_ || y1_ <= y0_) return;
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer);
  glViewport(0, 0, width, height);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glEnable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glEnable(GL_SCISSOR_TEST);
  glScissor(x0_, height - y1_, x1_ - x0_, y1_ - y0_);  // GL's y goes up
  glUseProgram(composite_.id());
  glUniform1i(glGetUniformLocation(composite_.id(), "u_gui"), 0);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glBindVertexArray(vertex_array_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glBindTexture(GL_TEXTURE_2D, 0);
  glUseProgram(0);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_BLEND);
}

}  // namespace cubism::render
