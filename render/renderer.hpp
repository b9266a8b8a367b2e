// Draws a live::SliceBatch into a RenderTarget: instanced sprites and
// batched convex polygons, all materials, shared by every style. GL thread
// only; buffers grow to the largest batch seen and are reused.
#pragma once

#include <cstdint>
#include <vector>

#include "live/slice_batch.hpp"
#include "render/frame_ring.hpp"
#include "render/pattern_library.hpp"
#include "render/render_target.hpp"
#include "render/shader_library.hpp"

namespace cubism::render {

class Renderer {
 public:
  explicit Renderer(ShaderLibrary& shaders);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Background, then polygons, then sprites, in batch order. Cube times are
  // clamped to the frames the ring holds.
  void draw(const live::SliceBatch& batch, const FrameRing& ring, const PatternLibrary& patterns,
            RenderTarget& target);

 private:
  struct SpriteInstance {
    float centre_size[4];
    float angles[4];  // angle, texture angle, time since oldest, seed time offset
    float colour[4];
    float texture[4];
    std::int32_t kind[3];  // material, atlas, overlay
    float overlay_strength;
  };
  struct PolygonVertex {
    float position_uv[4];
    float colour[4];
    float local_time[4];  // overlay coordinates, time since oldest, overlay strength
    std::int32_t kind[2];
  };
  struct Uniforms {
    std::uint64_t generation = 0;
    GLint frames = -1, patterns = -1, ring_layers = -1, ring_base = -1, ring_span = -1;
    GLint output_size = -1, input_size = -1, depth_scale = -1;
  };

  void refresh_uniforms(const ShaderProgram& program, Uniforms& uniforms);
  void set_common_uniforms(const Uniforms& uniforms, const FrameRing& ring, const RenderTarget& target);
  void add_sprite(const live::Sprite& sprite, const FrameRing& ring);
  void add_polygon(const live::SliceBatch& batch, const live::Polygon& polygon, const FrameRing& ring,
                   const RenderTarget& target);
  void draw_sprites(std::size_t first, std::size_t count, bool seed_distance);
  void bind_sprite_attributes(std::size_t first_instance);

  ShaderProgram& sprite_program_;
  ShaderProgram& polygon_program_;
  Uniforms sprite_uniforms_, polygon_uniforms_;
  GLuint sprite_vao_ = 0, sprite_buffer_ = 0;
  GLuint polygon_vao_ = 0, polygon_buffer_ = 0;
  std::size_t sprite_capacity_ = 0, polygon_capacity_ = 0;  // bytes allocated on the GPU
  std::vector<SpriteInstance> sprites_;
  std::vector<PolygonVertex> polygon_vertices_;
};

}  // namespace cubism::render
