// Draws a live::SliceBatch into a RenderTarget: sprites and convex
// polygons, all materials, and the full-frame passes styles declare
// (live::PassProgram), shared by every style and named for none. GL thread
// only; buffers grow to the largest batch seen and are reused.
//
// Sprites are expanded to four vertices each and drawn as indexed
// triangles, not instanced: a software rasteriser (llvmpipe) runs its
// vertex pipeline once per instance, which cost ~2.8 us a sprite; in one
// batch the same work is ~1.7 us (bench/end_to_end_bench, impressionist).
// Each material class has its own fragment program (sprite.frag: flat and
// atlas, with or without a second texture; sprite_video.frag;
// sprite_distance.frag), so a stroke's pixel does not
// pay for the branches and inputs of the others; runs of consecutive
// sprites of one class are one draw each, in batch order.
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
  // Builds its own programs and the pass programs of every style in
  // live::style_catalog(); a pass program met later in a batch is built
  // when first drawn. All of them reload with the library (--shader-dir).
  explicit Renderer(ShaderLibrary& shaders);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Background (or the passes of stage background), then polygons, then
  // sprites, in batch order, then the passes of stage distance_field. Cube
  // times are clamped to the frames the ring holds. `second`: the second
  // input's ring for polygons of video_source 1 (none: they show `ring`);
  // its frame for cube time t is t + second_shift (live aligns the two
  // streams' newest frames).
  void draw(const live::SliceBatch& batch, const FrameRing& ring, const PatternLibrary& patterns,
            RenderTarget& target, const FrameRing* second = nullptr, double second_shift = 0.0);

  // Draws, into `target` with `ring` and `patterns` bound, one small
  // primitive through every program and GL state draw() can use: each pass
  // program at its stage, every sprite and polygon program, the video
  // background drawn and blitted. A software rasteriser (llvmpipe) compiles
  // a program's code for the state it is drawn in at its first draw, tens
  // to hundreds of milliseconds; a run calls this before its first frame
  // for every picture it will show, so no frame of the show (an input
  // switched to, a style shown first) pays for that. What it leaves in
  // `target` is meaningless: the caller clears it. Draws with `ring` empty too.
  void warm_up(const FrameRing& ring, const PatternLibrary& patterns, RenderTarget& target);

  // --alpha: where a batch has no video background and no background pass
  // covers the frame, the picture starts transparent (0, 0, 0, 0) instead
  // of the batch's background colour, so what no tile, cell or stroke
  // covers stays transparent. Either way alpha accumulates coverage
  // (src.a + dst.a (1 - src.a)) and the colour is blended as it always is:
  // over transparent black that leaves the colour premultiplied by alpha
  // (render_target.hpp, "Alpha"). Off (the default) nothing changes.
  void set_alpha(bool transparent_background) { alpha_ = transparent_background; }
  bool alpha() const { return alpha_; }

  static constexpr std::size_t kFirstSprites = 16384;  // the sprite buffers' first size, in sprites

 private:
  // One corner of a sprite's quad; the four corners carry the same sprite.
  struct SpriteVertex {
    float centre_size[4];
    float angles[4];  // angle, texture angle, time since oldest, distance z
    float colour[4];
    float texture[4];
    std::int32_t kind[4];  // material, atlas, overlay, corner 0..3 (x = bit 0, y = bit 1)
    float overlay_strength;
  };
  struct PolygonVertex {
    float position_uv[4];
    float colour[4];
    float local_time[4];  // overlay coordinates, time since oldest, overlay strength
    std::int32_t kind[2];
    float blur;  // input pixels
  };
  struct Uniforms {
    std::uint64_t generation = 0;
    GLint frames = -1, patterns = -1, ring_layers = -1, ring_base = -1, ring_span = -1;
    GLint output_size = -1, input_size = -1, pattern_size = -1;
    GLint depth = -1, time = -1, pass = -1;  // a pass program's (live::FullFramePass)
  };
  // The sprite programs, by material class.
  enum SpriteProgram { brush_sprites, brush_overlay_sprites, video_sprites, distance_sprites, sprite_program_count };
  static SpriteProgram program_for(const live::Sprite& sprite);

  void refresh_uniforms(const ShaderProgram& program, Uniforms& uniforms);
  void set_common_uniforms(const Uniforms& uniforms, const FrameRing& ring, const RenderTarget& target);
  // Copies the frame at the batch's background time into the target when
  // that time is a whole frame (no mix of two): a blit, not a full-frame
  // shader, a third of the draw on a software rasteriser. False: draw it.
  bool blit_background(const live::SliceBatch& batch, const FrameRing& ring, const RenderTarget& target);
  void add_sprite(const live::Sprite& sprite, const FrameRing& ring);
  void add_polygon(const live::SliceBatch& batch, const live::Polygon& polygon, const FrameRing& ring,
                   double time_shift, const RenderTarget& target);
  void use_sprite_program(SpriteProgram which, const FrameRing& ring, const RenderTarget& target);
  void draw_sprites(std::size_t first, std::size_t count, SpriteProgram which);
  void bind_sprite_attributes();
  void ensure_sprite_indices(std::size_t sprites);

  ShaderProgram* sprite_programs_[sprite_program_count];
  // The polygon programs: any material, and video ones without the
  // branches they do not take (a video polygon's pixel is the hot path).
  enum PolygonProgram { any_polygons, video_polygons, video_overlay_polygons, video_blur_polygons, polygon_program_count };
  static PolygonProgram program_for(const live::Polygon& polygon);
  ShaderProgram* polygon_programs_[polygon_program_count];
  struct PolygonRun {
    std::size_t first = 0, count = 0;  // vertices
    PolygonProgram program = any_polygons;
    const FrameRing* ring = nullptr;  // the stream its video comes from
  };
  std::vector<PolygonRun> polygon_runs_;
  // The pass programs, each built once, found by the address of its declaration.
  struct BuiltPass {
    const live::PassProgram* declared = nullptr;
    ShaderProgram* program = nullptr;
    Uniforms uniforms;
  };
  std::vector<BuiltPass> pass_programs_;
  ShaderLibrary& shaders_;  // builds a pass program first met in a batch
  BuiltPass& pass_program(const live::PassProgram& declared);
  // The batch's passes of `stage`, in batch order; false if it has none.
  bool draw_passes(const live::SliceBatch& batch, live::PassStage stage, const FrameRing& ring, RenderTarget& target);
  Uniforms sprite_uniforms_[sprite_program_count], polygon_uniforms_[polygon_program_count];
  GLuint sprite_vao_ = 0, sprite_buffer_ = 0, sprite_index_buffer_ = 0;
  std::size_t sprite_index_capacity_ = 0;  // sprites the index buffer covers
  GLuint polygon_vao_ = 0, polygon_buffer_ = 0;
  GLuint background_framebuffer_ = 0;  // reads a ring layer for blit_background
  GLuint empty_vao_ = 0;                // for passes whose vertices come from gl_VertexID
  std::size_t sprite_capacity_ = 0, polygon_capacity_ = 0;  // bytes allocated on the GPU
  std::vector<SpriteVertex> sprite_vertices_;  // four per sprite
  std::vector<std::uint32_t> sprite_indices_;  // six per sprite, for growing the index buffer
  std::vector<PolygonVertex> polygon_vertices_;
  bool alpha_ = false;
};

}  // namespace cubism::render
