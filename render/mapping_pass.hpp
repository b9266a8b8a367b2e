// The output mapping drawn (render/mapping.hpp): the finished picture laid
// through the corner pin and the mesh warp, dimmed by the soft edges and
// cut by the masks, into a picture of the output's size: the last pass
// before the outputs. GL thread only; set_mapping() (a new file) remakes
// the grid, a steady frame allocates nothing.
#pragma once

#include <cstdint>
#include <memory>

#include "render/gl.hpp"
#include "render/mapping.hpp"
#include "render/render_target.hpp"
#include "render/shader_library.hpp"

namespace cubism::render {

class MappingPass {
 public:
  // Pictures of width x height come out (throws as RenderTarget does).
  // Each mesh cell is cut into `tessellation` x `tessellation` grid cells
  // (the corner pin needs none: see mapping.vert; the mesh's bilinear cells do).
  MappingPass(ShaderLibrary& shaders, int width, int height, int tessellation = kTessellation);
  ~MappingPass();
  MappingPass(const MappingPass&) = delete;
  MappingPass& operator=(const MappingPass&) = delete;

  void set_mapping(const Mapping& mapping) { set_mapping(mapping, make_mapping_grid(mapping.mesh, tessellation_)); }
  // With its grid made elsewhere (make_mapping_grid at tessellation()): only the upload is here.
  void set_mapping(const Mapping& mapping, const MappingGrid& grid);
  int tessellation() const { return tessellation_; }
  const Mapping& mapping() const { return mapping_; }
  // The picture is sampled linearly (the default) or nearest (tests read exact pixels).
  void set_nearest(bool nearest) { nearest_ = nearest; }

  // Draws `picture` through the mapping into the pass's own picture (black
  // where nothing maps) and returns it.
  RenderTarget& apply(const RenderTarget& picture);
  RenderTarget& target() { return *target_; }

  static constexpr int kTessellation = 16;

 private:
  struct Uniforms;
  ShaderProgram& program_;
  std::unique_ptr<RenderTarget> target_;
  std::unique_ptr<Uniforms> uniforms_;
  Mapping mapping_;
  int tessellation_;
  bool nearest_ = false;
  GLuint vao_ = 0, vertices_ = 0, indices_ = 0, linear_ = 0, nearest_sampler_ = 0;
  GLsizei index_count_ = 0;
  std::uint64_t generation_ = 0;
  GLint homography_ = -1, picture_ = -1, blend_count_ = -1, blend_sides_ = -1, blends_ = -1, mask_count_ = -1,
        masks_ = -1, mask_feather_ = -1, mask_bounds_ = -1, mask_points_ = -1, output_height_ = -1;
};

}  // namespace cubism::render
