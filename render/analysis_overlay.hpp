// `--show analysis`: what the styles see, drawn over the output frame so a
// performer and a developer can check it: the optical flow as a colour
// wheel or as arrows, importance (colour variance) as a heat map, the
// orientation field as short strokes along the edges. The fields of the
// frame nearest the output time are uploaded as textures and mapped to
// colour in shaders. GL thread only.
#pragma once

#include "live/video_cube.hpp"
#include "render/gl.hpp"
#include "render/render_target.hpp"
#include "render/shader_library.hpp"

namespace cubism::render {

enum class OverlayMode { flow_wheel = 0, flow_arrows = 1, importance = 2, orientation = 3 };

class AnalysisOverlay {
 public:
  explicit AnalysisOverlay(ShaderLibrary& shaders);
  ~AnalysisOverlay();
  AnalysisOverlay(const AnalysisOverlay&) = delete;
  AnalysisOverlay& operator=(const AnalysisOverlay&) = delete;

  // Draws `analysis` over the target's contents. Fields it lacks draw nothing.
  void draw(const live::FrameAnalysis& analysis, OverlayMode mode, float opacity, RenderTarget& target);

 private:
  struct Field {
    GLuint texture = 0;
    int width = 0, height = 0;  // of its storage
  };
  void upload(Field& field, int width, int height, GLenum internal, GLenum format, GLenum type, const void* data);

  ShaderProgram& fill_program_;
  ShaderProgram& lines_program_;
  Field flow_, valid_, variance_, orientation_, magnitude_;
  GLuint vertex_array_ = 0;
};

}  // namespace cubism::render
