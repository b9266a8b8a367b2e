// The output mapping's pass. See mapping_pass.hpp.
#include "render/mapping_pass.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace cubism::render {

// What set_mapping() works out once for the frames' uniforms.
struct MappingPass::Uniforms {
  std::array<float, 9> homography{};  // column-major
  int blend_count = 0, mask_count = 0;
  std::array<GLint, kMaxBlends> blend_sides{};
  std::array<float, 3 * kMaxBlends> blends{};
  std::array<GLint, 3 * kMaxMasks> masks{};
  std::array<float, kMaxMasks> mask_feather{};
  std::array<float, 4 * kMaxMasks> mask_bounds{};
  std::array<float, 2 * kMaxMaskPoints> mask_points{};
};

MappingPass::MappingPass(ShaderLibrary& shaders, int width, int height, int tessellation)
    : program_(shaders.load("mapping.vert", "mapping.frag")),
      target_(std::make_unique<RenderTarget>(width, height)),
      uniforms_(std::make_unique<Uniforms>()),
      tessellation_(std::max(1, tessellation)) {
  glGenVertexArrays(1, &vao_);
  glGenBuffers(1, &vertices_);
  glGenBuffers(1, &indices_);
  glGenSamplers(1, &linear_);
  glGenSamplers(1, &nearest_sampler_);
  for (GLuint s : {linear_, nearest_sampler_}) {
    const GLint filter = s == linear_ ? GL_LINEAR : GL_NEAREST;
    glSamplerParameteri(s, GL_TEXTURE_MIN_FILTER, filter);
    glSamplerParameteri(s, GL_TEXTURE_MAG_FILTER, filter);
    glSamplerParameteri(s, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glSamplerParameteri(s, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vertices_);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), reinterpret_cast<void*>(2 * sizeof(float)));
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, indices_);
  glBindVertexArray(0);
  set_mapping(Mapping{});
}

MappingPass::~MappingPass() {
  glDeleteSamplers(1, &nearest_sampler_);
  glDeleteSamplers(1, &linear_);
  glDeleteBuffers(1, &indices_);
  glDeleteBuffers(1, &vertices_);
  glDeleteVertexArrays(1, &vao_);
}

void MappingPass::set_mapping(const Mapping& mapping, const MappingGrid& grid) {
  mapping_ = mapping;
  static_assert(sizeof(GLuint) == sizeof(std::uint32_t));
  index_count_ = static_cast<GLsizei>(grid.indices.size());
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vertices_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(grid.vertices.size() * sizeof(float)), grid.vertices.data(),
               GL_STATIC_DRAW);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(grid.indices.size() * sizeof(std::uint32_t)),
               grid.indices.data(), GL_STATIC_DRAW);
  glBindVertexArray(0);

  Uniforms& u = *uniforms_;
  u = Uniforms{};
  const Homography h = mapping_.homography();
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col)
      u.homography[static_cast<std::size_t>(col * 3 + row)] = static_cast<float>(h.m[static_cast<std::size_t>(row * 3 + col)]);
  for (const EdgeBlend& b : mapping_.blends) {
    const auto i = static_cast<std::size_t>(u.blend_count++);
    u.blend_sides[i] = static_cast<GLint>(b.side);
    u.blends[3 * i] = static_cast<float>(b.width);
    u.blends[3 * i + 1] = static_cast<float>(b.gamma);
    u.blends[3 * i + 2] = static_cast<float>(b.power);
  }
  int first = 0;
  for (const Mask& m : mapping_.masks) {
    const auto i = static_cast<std::size_t>(u.mask_count++);
    u.masks[3 * i] = first;
    u.masks[3 * i + 1] = static_cast<GLint>(m.points.size());
    u.masks[3 * i + 2] = m.hide_inside ? 1 : 0;
    u.mask_feather[i] = static_cast<float>(m.feather * target_->height());
    // The box where the distance matters: the points' bounds, half the feather (and a pixel) more.
    const float margin = u.mask_feather[i] * 0.5f + 1.0f;
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (const MapPoint& p : m.points) {
      const float x = static_cast<float>(p.x * target_->width()), y = static_cast<float>(p.y * target_->height());
      x0 = std::min(x0, x);
      y0 = std::min(y0, y);
      x1 = std::max(x1, x);
      y1 = std::max(y1, y);
    }
    u.mask_bounds[4 * i] = x0 - margin;
    u.mask_bounds[4 * i + 1] = y0 - margin;
    u.mask_bounds[4 * i + 2] = x1 + margin;
    u.mask_bounds[4 * i + 3] = y1 + margin;
    for (const MapPoint& p : m.points) {
      u.mask_points[static_cast<std::size_t>(2 * first)] = static_cast<float>(p.x * target_->width());
      u.mask_points[static_cast<std::size_t>(2 * first + 1)] = static_cast<float>(p.y * target_->height());
      ++first;
    }
  }
}

RenderTarget& MappingPass::apply(const RenderTarget& picture) {
  const GLuint id = program_.id();
  if (generation_ != program_.generation()) {
    generation_ = program_.generation();
    homography_ = glGetUniformLocation(id, "u_homography");
    picture_ = glGetUniformLocation(id, "u_picture");
    blend_count_ = glGetUniformLocation(id, "u_blend_count");
    blend_sides_ = glGetUniformLocation(id, "u_blend_sides");
    blends_ = glGetUniformLocation(id, "u_blends");
    mask_count_ = glGetUniformLocation(id, "u_mask_count");
    masks_ = glGetUniformLocation(id, "u_masks");
    mask_feather_ = glGetUniformLocation(id, "u_mask_feather");
    mask_bounds_ = glGetUniformLocation(id, "u_mask_bounds");
    mask_points_ = glGetUniformLocation(id, "u_mask_points");
    output_height_ = glGetUniformLocation(id, "u_output_height");
  }
  const Uniforms& u = *uniforms_;
  target_->bind();
  glViewport(0, 0, target_->width(), target_->height());
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  glUseProgram(id);
  glUniformMatrix3fv(homography_, 1, GL_FALSE, u.homography.data());
  glUniform1i(picture_, 0);
  glUniform1i(blend_count_, u.blend_count);
  if (u.blend_count > 0) {
    glUniform1iv(blend_sides_, u.blend_count, u.blend_sides.data());
    glUniform3fv(blends_, u.blend_count, u.blends.data());
  }
  glUniform1i(mask_count_, u.mask_count);
  if (u.mask_count > 0) {
    glUniform3iv(masks_, u.mask_count, u.masks.data());
    glUniform1fv(mask_feather_, u.mask_count, u.mask_feather.data());
    glUniform4fv(mask_bounds_, u.mask_count, u.mask_bounds.data());
    glUniform2fv(mask_points_, kMaxMaskPoints, u.mask_points.data());
  }
  glUniform1f(output_height_, static_cast<float>(target_->height()));
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, picture.colour_texture());
  glBindSampler(0, nearest_ ? nearest_sampler_ : linear_);
  glBindVertexArray(vao_);
  glDrawElements(GL_TRIANGLES, index_count_, GL_UNSIGNED_INT, nullptr);
  glBindVertexArray(0);
  glBindSampler(0, 0);
  target_->invalidate();
  return *target_;
}

}  // namespace cubism::render
