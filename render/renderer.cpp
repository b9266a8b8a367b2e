// Renderer: batch to GPU buffers, one instanced draw per run of sprites.
#include "render/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <glm/glm.hpp>

namespace cubism::render {

namespace {

// Counter-clockwise on screen, in y-down coordinates (as in the shaders).
glm::vec2 screen_rotate(glm::vec2 v, float angle) {
  const float c = std::cos(angle), s = std::sin(angle);
  return {c * v.x + s * v.y, -s * v.x + c * v.y};
}

float since_oldest(double source_time, const FrameRing& ring) {
  return static_cast<float>(source_time - static_cast<double>(ring.oldest()));
}

// Uploads `bytes` into `buffer`, growing (never shrinking) its storage.
void stream(GLuint buffer, const void* data, std::size_t bytes, std::size_t& capacity) {
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  if (bytes > capacity) {
    capacity = std::max(bytes, capacity * 2);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(capacity), nullptr, GL_STREAM_DRAW);
  } else {
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(capacity), nullptr, GL_STREAM_DRAW);  // orphan
  }
  if (bytes > 0) glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(bytes), data);
}

}  // namespace

Renderer::Renderer(ShaderLibrary& shaders)
    : sprite_program_(shaders.load("sprite.vert", "sprite.frag")),
      polygon_program_(shaders.load("polygon.vert", "polygon.frag")) {
  glGenVertexArrays(1, &sprite_vao_);
  glGenBuffers(1, &sprite_buffer_);
  glGenVertexArrays(1, &polygon_vao_);
  glGenBuffers(1, &polygon_buffer_);

  glBindVertexArray(polygon_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, polygon_buffer_);
  const auto stride = static_cast<GLsizei>(sizeof(PolygonVertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, position_uv)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, colour)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, local_time)));
  glEnableVertexAttribArray(3);
  glVertexAttribIPointer(3, 2, GL_INT, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, kind)));
  glBindVertexArray(0);
}

Renderer::~Renderer() {
  glDeleteBuffers(1, &sprite_buffer_);
  glDeleteVertexArrays(1, &sprite_vao_);
  glDeleteBuffers(1, &polygon_buffer_);
  glDeleteVertexArrays(1, &polygon_vao_);
}

void Renderer::refresh_uniforms(const ShaderProgram& program, Uniforms& uniforms) {
  if (uniforms.generation == program.generation()) return;
  const GLuint id = program.id();
  uniforms.generation = program.generation();
  uniforms.frames = glGetUniformLocation(id, "u_frames");
  uniforms.patterns = glGetUniformLocation(id, "u_patterns");
  uniforms.ring_layers = glGetUniformLocation(id, "u_ring_layers");
  uniforms.ring_base = glGetUniformLocation(id, "u_ring_base");
  uniforms.ring_span = glGetUniformLocation(id, "u_ring_span");
  uniforms.output_size = glGetUniformLocation(id, "u_output_size");
  uniforms.input_size = glGetUniformLocation(id, "u_input_size");
  uniforms.depth_scale = glGetUniformLocation(id, "u_depth_scale");
}

void Renderer::set_common_uniforms(const Uniforms& uniforms, const FrameRing& ring, const RenderTarget& target) {
  glUniform1i(uniforms.frames, 0);
  glUniform1i(uniforms.patterns, 1);
  glUniform1i(uniforms.ring_layers, std::max(1, ring.layers()));
  glUniform1i(uniforms.ring_base, ring.layers() > 0 ? ring.layer_of(ring.oldest()) : 0);
  glUniform1f(uniforms.ring_span, static_cast<float>(std::max<std::int64_t>(0, ring.newest() - ring.oldest())));
  glUniform2f(uniforms.output_size, static_cast<float>(target.width()), static_cast<float>(target.height()));
  glUniform2f(uniforms.input_size, static_cast<float>(std::max(1, ring.width())),
              static_cast<float>(std::max(1, ring.height())));
  glUniform1f(uniforms.depth_scale,
              1.0f / std::hypot(static_cast<float>(target.width()), static_cast<float>(target.height())));
}

void Renderer::add_sprite(const live::Sprite& s, const FrameRing& ring) {
  SpriteInstance& g = sprites_.emplace_back();
  g.centre_size[0] = s.centre.x;
  g.centre_size[1] = s.centre.y;
  g.centre_size[2] = s.size.x;
  g.centre_size[3] = s.size.y;
  g.angles[0] = s.angle;
  g.angles[1] = s.texture.angle;
  g.angles[2] = since_oldest(s.source_time, ring);
  g.angles[3] = s.seed_time_offset;
  g.colour[0] = s.colour.r;
  g.colour[1] = s.colour.g;
  g.colour[2] = s.colour.b;
  g.colour[3] = s.colour.a;
  g.texture[0] = s.texture.centre.x;
  g.texture[1] = s.texture.centre.y;
  g.texture[2] = s.texture.size.x;
  g.texture[3] = s.texture.size.y;
  g.kind[0] = static_cast<std::int32_t>(s.material);
  g.kind[1] = static_cast<std::int32_t>(s.atlas);
  g.kind[2] = static_cast<std::int32_t>(s.overlay);
  g.overlay_strength = s.overlay_strength;
}

void Renderer::add_polygon(const live::SliceBatch& batch, const live::Polygon& polygon, const FrameRing& ring,
                           const RenderTarget& target) {
  if (polygon.vertex_count < 3 ||
      static_cast<std::size_t>(polygon.first_vertex) + polygon.vertex_count > batch.polygon_vertices.size())
    return;
  const glm::vec2* v = batch.polygon_vertices.data() + polygon.first_vertex;
  glm::vec2 low = v[0], high = v[0];
  for (std::uint32_t i = 1; i < polygon.vertex_count; ++i) {
    low = glm::min(low, v[i]);
    high = glm::max(high, v[i]);
  }
  const glm::vec2 extent = glm::max(high - low, glm::vec2(1e-6f));
  const glm::vec2 output_px(static_cast<float>(target.width()), static_cast<float>(target.height()));
  const float time = since_oldest(polygon.source_time, ring);
  auto emit = [&](glm::vec2 p) {
    PolygonVertex& g = polygon_vertices_.emplace_back();
    const glm::vec2 uv = polygon.texture.centre +
                         screen_rotate((p - polygon.anchor) * output_px, polygon.texture.angle) / output_px *
                             polygon.texture.size;
    const glm::vec2 local = (p - low) / extent;
    g.position_uv[0] = p.x;
    g.position_uv[1] = p.y;
    g.position_uv[2] = uv.x;
    g.position_uv[3] = uv.y;
    g.colour[0] = polygon.colour.r;
    g.colour[1] = polygon.colour.g;
    g.colour[2] = polygon.colour.b;
    g.colour[3] = polygon.colour.a;
    g.local_time[0] = local.x;
    g.local_time[1] = local.y;
    g.local_time[2] = time;
    g.local_time[3] = polygon.overlay_strength;
    g.kind[0] = static_cast<std::int32_t>(polygon.material);
    g.kind[1] = static_cast<std::int32_t>(polygon.overlay);
  };
  for (std::uint32_t i = 1; i + 1 < polygon.vertex_count; ++i) {
    emit(v[0]);
    emit(v[i]);
    emit(v[i + 1]);
  }
}

void Renderer::bind_sprite_attributes(std::size_t first_instance) {
  const auto stride = static_cast<GLsizei>(sizeof(SpriteInstance));
  const std::size_t base = first_instance * sizeof(SpriteInstance);
  auto at = [&](std::size_t offset) { return reinterpret_cast<void*>(base + offset); };
  glBindBuffer(GL_ARRAY_BUFFER, sprite_buffer_);
  for (GLuint location = 0; location < 6; ++location) {
    glEnableVertexAttribArray(location);
    glVertexAttribDivisor(location, 1);
  }
  glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteInstance, centre_size)));
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteInstance, angles)));
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteInstance, colour)));
  glVertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteInstance, texture)));
  glVertexAttribIPointer(4, 3, GL_INT, stride, at(offsetof(SpriteInstance, kind)));
  glVertexAttribPointer(5, 1, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteInstance, overlay_strength)));
}

void Renderer::draw_sprites(std::size_t first, std::size_t count, bool seed_distance) {
  if (count == 0) return;
  if (seed_distance) {
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
  } else {
    glDisable(GL_DEPTH_TEST);
  }
  bind_sprite_attributes(first);
  glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(count));
}

void Renderer::draw(const live::SliceBatch& batch, const FrameRing& ring, const PatternLibrary& patterns,
                    RenderTarget& target) {
  target.bind();
  target.invalidate();
  glClearColor(batch.background.r, batch.background.g, batch.background.b, batch.background.a);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, ring.texture());
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D_ARRAY, patterns.texture());
  if (ring.texture() == 0) return;  // nothing has arrived yet: the background alone

  // Sprites: the video background (if any) first, then the batch's own.
  sprites_.clear();
  if (batch.background_video) {
    live::Sprite background;
    background.material = live::Material::video;
    background.source_time = batch.background_time;
    add_sprite(background, ring);
  }
  const std::size_t first_batch_sprite = sprites_.size();
  for (const live::Sprite& sprite : batch.sprites) add_sprite(sprite, ring);
  polygon_vertices_.clear();
  for (const live::Polygon& polygon : batch.polygons) add_polygon(batch, polygon, ring, target);

  stream(sprite_buffer_, sprites_.data(), sprites_.size() * sizeof(SpriteInstance), sprite_capacity_);
  stream(polygon_buffer_, polygon_vertices_.data(), polygon_vertices_.size() * sizeof(PolygonVertex),
         polygon_capacity_);

  refresh_uniforms(sprite_program_, sprite_uniforms_);
  refresh_uniforms(polygon_program_, polygon_uniforms_);

  glUseProgram(sprite_program_.id());
  set_common_uniforms(sprite_uniforms_, ring, target);
  glBindVertexArray(sprite_vao_);
  // The video background is opaque and covers the frame: no blending (on a
  // software rasteriser that is a read of every pixel saved).
  glDisable(GL_BLEND);
  draw_sprites(0, first_batch_sprite, false);
  glEnable(GL_BLEND);

  if (!polygon_vertices_.empty()) {
    glDisable(GL_DEPTH_TEST);
    glUseProgram(polygon_program_.id());
    set_common_uniforms(polygon_uniforms_, ring, target);
    glBindVertexArray(polygon_vao_);
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(polygon_vertices_.size()));
  }

  // Runs of sprites that share a depth rule, in batch order.
  glUseProgram(sprite_program_.id());
  glBindVertexArray(sprite_vao_);
  std::size_t run_start = first_batch_sprite;
  while (run_start < sprites_.size()) {
    const bool seed = batch.sprites[run_start - first_batch_sprite].material == live::Material::seed_distance;
    std::size_t run_end = run_start + 1;
    while (run_end < sprites_.size() &&
           (batch.sprites[run_end - first_batch_sprite].material == live::Material::seed_distance) == seed)
      ++run_end;
    draw_sprites(run_start, run_end - run_start, seed);
    run_start = run_end;
  }
  glDisable(GL_DEPTH_TEST);
  glBindVertexArray(0);
}

}  // namespace cubism::render
