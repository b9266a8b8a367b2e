#include "render/analysis_overlay.hpp"

#include <algorithm>
#include <cmath>

namespace cubism::render {

AnalysisOverlay::AnalysisOverlay(ShaderLibrary& shaders)
    : fill_program_(shaders.load("analysis_overlay.vert", "analysis_overlay.frag")),
      lines_program_(shaders.load("analysis_lines.vert", "analysis_lines.frag")) {
  GLuint textures[5];
  glGenTextures(5, textures);
  flow_.texture = textures[0];
  valid_.texture = textures[1];
  variance_.texture = textures[2];
  orientation_.texture = textures[3];
  magnitude_.texture = textures[4];
  for (GLuint t : textures) {
    glBindTexture(GL_TEXTURE_2D, t);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }
  glBindTexture(GL_TEXTURE_2D, 0);
  glGenVertexArrays(1, &vertex_array_);
}

AnalysisOverlay::~AnalysisOverlay() {
  const GLuint textures[5] = {flow_.texture, valid_.texture, variance_.texture, orientation_.texture,
                              magnitude_.texture};
  glDeleteTextures(5, textures);
  glDeleteVertexArrays(1, &vertex_array_);
}

void AnalysisOverlay::upload(Field& field, int width, int height, GLenum internal, GLenum format, GLenum type,
                             const void* data) {
  glBindTexture(GL_TEXTURE_2D, field.texture);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  // Storage once per size (the analysis size rarely changes); every frame only the pixels.
  if (width != field.width || height != field.height) {
    glTexImage2D(GL_TEXTURE_2D, 0, static_cast<GLint>(internal), width, height, 0, format, type, data);
    field.width = width;
    field.height = height;
    return;
  }
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, width, height, format, type, data);
}

void AnalysisOverlay::draw(const live::FrameAnalysis& a, OverlayMode mode, float opacity, RenderTarget& target) {
  const bool flow = mode == OverlayMode::flow_wheel || mode == OverlayMode::flow_arrows;
  if (flow && (!a.computed.flow_forward || !a.computed.flow_valid || a.flow_forward.empty())) return;
  if (mode == OverlayMode::importance && (!a.computed.importance || a.variance.empty())) return;
  if (mode == OverlayMode::orientation && (!a.computed.gradient || a.orientation.empty())) return;
  const int w = a.width, h = a.height;
  glActiveTexture(GL_TEXTURE0);
  if (flow) {
    upload(flow_, w, h, GL_RG32F, GL_RG, GL_FLOAT, a.flow_forward.data());
    glActiveTexture(GL_TEXTURE1);
    upload(valid_, w, h, GL_R8, GL_RED, GL_UNSIGNED_BYTE, a.flow_valid.data());
  } else if (mode == OverlayMode::importance) {
    glActiveTexture(GL_TEXTURE2);
    upload(variance_, w, h, GL_R32F, GL_RED, GL_FLOAT, a.variance.data());
  } else {
    glActiveTexture(GL_TEXTURE3);
    upload(orientation_, w, h, GL_R32F, GL_RED, GL_FLOAT, a.orientation.data());
    glActiveTexture(GL_TEXTURE4);
    upload(magnitude_, w, h, GL_R32F, GL_RED, GL_FLOAT, a.magnitude.data());
  }

  target.bind();
  glViewport(0, 0, target.width(), target.height());
  glDisable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glBindVertexArray(vertex_array_);
  const float output_per_analysis = static_cast<float>(target.width()) / static_cast<float>(std::max(1, w));
  if (mode == OverlayMode::flow_wheel || mode == OverlayMode::importance) {
    const GLuint p = fill_program_.id();
    glUseProgram(p);
    glUniform1i(glGetUniformLocation(p, "u_mode"), static_cast<int>(mode));
    glUniform1f(glGetUniformLocation(p, "u_opacity"), opacity);
    glUniform1f(glGetUniformLocation(p, "u_flow_scale"), 4.0f);
    glUniform1f(glGetUniformLocation(p, "u_variance_scale"), std::log(1.0f + 3000.0f));
    glUniform1i(glGetUniformLocation(p, "u_flow"), 0);
    glUniform1i(glGetUniformLocation(p, "u_valid"), 1);
    glUniform1i(glGetUniformLocation(p, "u_variance"), 2);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  } else {
    const GLuint p = lines_program_.id();
    glUseProgram(p);
    const int across = std::max(4, target.width() / 16), down = std::max(3, target.height() / 16);
    glUniform1i(glGetUniformLocation(p, "u_mode"), static_cast<int>(mode));
    glUniform2i(glGetUniformLocation(p, "u_grid"), across, down);
    glUniform2f(glGetUniformLocation(p, "u_field_size"), static_cast<float>(w), static_cast<float>(h));
    glUniform1f(glGetUniformLocation(p, "u_arrow_scale"), 3.0f * output_per_analysis);
    glUniform1f(glGetUniformLocation(p, "u_magnitude_scale"), 120.0f);
    glUniform2f(glGetUniformLocation(p, "u_output_size"), static_cast<float>(target.width()),
                static_cast<float>(target.height()));
    glUniform1f(glGetUniformLocation(p, "u_opacity"), std::max(opacity, 0.8f));
    glUniform1i(glGetUniformLocation(p, "u_flow"), 0);
    glUniform1i(glGetUniformLocation(p, "u_orientation"), 3);
    glUniform1i(glGetUniformLocation(p, "u_magnitude"), 4);
    glDrawArraysInstanced(GL_LINES, 0, 6, across * down);
  }
  glBindVertexArray(0);
  glUseProgram(0);
  glDisable(GL_BLEND);
  glActiveTexture(GL_TEXTURE0);
  target.invalidate();
}

}  // namespace cubism::render
