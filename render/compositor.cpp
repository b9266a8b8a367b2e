// Compositor: see compositor.hpp.
#include "render/compositor.hpp"

namespace cubism::render {

Compositor::Compositor(ShaderLibrary& shaders)
    : program_(shaders.load("full_frame.vert", "compose.frag")),
      over_program_(shaders.load("full_frame.vert", "compose.frag", {"B_OVER_TARGET"})) {
  glGenVertexArrays(1, &empty_vao_);
}

Compositor::~Compositor() { glDeleteVertexArrays(1, &empty_vao_); }

void Compositor::compose(const ComposeInputs& in, RenderTarget& out) {
  const GLuint id = program_.id();
  if (generation_ != program_.generation()) {
    generation_ = program_.generation();
    a_ = glGetUniformLocation(id, "u_a");
    a_outgoing_ = glGetUniformLocation(id, "u_a_outgoing");
    b_ = glGetUniformLocation(id, "u_b");
    b_outgoing_ = glGetUniformLocation(id, "u_b_outgoing");
    held_ = glGetUniformLocation(id, "u_held");
    has_ = glGetUniformLocation(id, "u_has");
    weights_ = glGetUniformLocation(id, "u_weights");
    blend_ = glGetUniformLocation(id, "u_blend");
    post_ = glGetUniformLocation(id, "u_post");
    post_values_ = glGetUniformLocation(id, "u_post_values");
    alpha_location_ = glGetUniformLocation(id, "u_alpha");
  }
  out.bind();
  out.invalidate();
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  glUseProgram(id);
  // Units 3..7: the renderer keeps 0..2 (frames, patterns, depth).
  const RenderTarget* pictures[] = {in.a, in.a_outgoing ? in.a_outgoing : in.a, in.b ? in.b : in.a,
                                    in.b_outgoing ? in.b_outgoing : in.a, in.held ? in.held : in.a};
  const GLint locations[] = {a_, a_outgoing_, b_, b_outgoing_, held_};
  for (int i = 0; i < 5; ++i) {
    glActiveTexture(GL_TEXTURE3 + i);
    glBindTexture(GL_TEXTURE_2D, pictures[i]->colour_texture());
    glUniform1i(locations[i], 3 + i);
  }
  glUniform4i(has_, in.a_outgoing ? 1 : 0, in.b ? 1 : 0, in.b && in.b_outgoing ? 1 : 0,
              in.held && in.held_weight > 0.0f ? 1 : 0);
  glUniform4f(weights_, in.a_weight, in.b_weight, in.mix.crossfade, in.held_weight);
  glUniform1i(blend_, static_cast<int>(in.mix.blend));
  glUniform1i(post_, in.mix.post_is_identity() ? 0 : 1);
  glUniform4f(post_values_, in.mix.brightness, in.mix.contrast, in.mix.saturation, in.mix.master);
  glUniform1i(alpha_location_, alpha_ ? 1 : 0);
  glBindVertexArray(empty_vao_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  for (int i = 4; i >= 0; --i) {
    glActiveTexture(GL_TEXTURE3 + i);
    glBindTexture(GL_TEXTURE_2D, 0);
  }
  glActiveTexture(GL_TEXTURE0);
  glEnable(GL_BLEND);
}

void Compositor::lay_over(const RenderTarget& b, float crossfade, RenderTarget& out) {
  const GLuint id = over_program_.id();
  if (over_generation_ != over_program_.generation()) {
    over_generation_ = over_program_.generation();
    over_b_ = glGetUniformLocation(id, "u_b");
    over_alpha_ = glGetUniformLocation(id, "u_alpha");
  }
  out.bind();
  out.invalidate();
  glDisable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
  glBlendColor(0.0f, 0.0f, 0.0f, crossfade);
  glBlendFunc(GL_CONSTANT_ALPHA, GL_ONE_MINUS_CONSTANT_ALPHA);
  glUseProgram(id);
  glActiveTexture(GL_TEXTURE3);
  glBindTexture(GL_TEXTURE_2D, b.colour_texture());
  glUniform1i(over_b_, 3);
  glUniform1i(over_alpha_, alpha_ ? 1 : 0);
  glBindVertexArray(empty_vao_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glBindTexture(GL_TEXTURE_2D, 0);
  glActiveTexture(GL_TEXTURE0);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
}

}  // namespace cubism::render
