// What a style hands the GPU for one output time: plain data, two primitive
// kinds (sprites and convex polygons) and full-frame passes of the style's
// own programs, no GL types. Nothing here is named for one style: a style
// that needs more than the materials declares a pass (PassProgram) and
// lists it in its catalogue entry (live/style_catalog.cpp). Cleared and
// refilled every frame; its vectors keep their capacity, so steady state
// allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

namespace cubism::live {

enum class Material : std::uint8_t {
  flat,           // colour
  atlas,          // pattern-library layer (a brush image: grey + alpha) tinted by colour
  video,          // the frame ring sampled at source_time through the texture transform
  // A distance field: colour; depth = the 3D distance from the pixel to the
  // sprite's centre at height Sprite::distance_z, the nearest sprite wins
  // at each pixel (opaque, no blending). A pass of stage distance_field reads it.
  distance_field,
};

// Pattern-library layers, generated at start-up by the renderer. Styles name them here.
enum class Pattern : std::int8_t {
  none = -1,
  soft_brush = 0,
  paint_stroke = 1,
  photo_border = 2,
  paper = 3,
  bubble = 4,
  // Brushes (a stroke along x, across y).
  jellybean = 5,
  leaf = 6,
  butterfly = 7,   // its width flaps over the stroke's life (the style modulates it)
  bristle = 8,     // a dry brush: streaks with gaps
  flat_brush = 9,  // a flat brush: square ends, even paint
  user_brush = 10, // a brush image the user loaded (--atlas FILE.png); until then a copy of paint_stroke
};

// Coordinates: output space is [0,1]^2, x right, y down. Texture space for
// video is the input frame in [0,1]^2, x right, y down. Angles in radians,
// counter-clockwise as seen on screen.
struct TextureTransform {
  glm::vec2 centre{0.5f, 0.5f};  // centre of the source region (input space)
  glm::vec2 size{1.0f, 1.0f};    // size of the source region (input space)
  float angle = 0.0f;            // rotation of the source region
};

struct Sprite {
  glm::vec2 centre{0.5f, 0.5f};
  glm::vec2 size{1.0f, 1.0f};  // full width and height, output space
  float angle = 0.0f;
  glm::vec4 colour{1.0f};      // rgb multiplies the material, a is opacity
  Material material = Material::flat;
  Pattern atlas = Pattern::none;    // atlas material: which brush image
  Pattern overlay = Pattern::none;  // second texture multiplied in, over the sprite's own [0,1]^2
  float overlay_strength = 1.0f;    // 0: no effect, 1: full multiply
  TextureTransform texture;         // video material
  double source_time = 0.0;         // video material: cube time, input frames
  float distance_z = 0.0f;          // distance_field: the centre's third coordinate, in the same units as size.x
};

struct Polygon {
  std::uint32_t first_vertex = 0;  // into SliceBatch::polygon_vertices
  std::uint32_t vertex_count = 0;  // >= 3, convex, either winding
  glm::vec4 colour{1.0f};
  Material material = Material::flat;
  Pattern overlay = Pattern::none;
  float overlay_strength = 1.0f;
  // Video material: output point p samples input point
  // texture.centre + R(texture.angle) * ((p - anchor) * texture.size), so a
  // zoom of 2 is texture.size = 0.5.
  glm::vec2 anchor{0.5f, 0.5f};
  TextureTransform texture;
  double source_time = 0.0;
  float blur = 0.0f;  // video material: a box blur of about this radius, input pixels (0: none)
  // Video material: the video source it samples, 0 the input, 1 the second
  // input (`--input2`; its frame beside the input's frame source_time).
  // Without a second input, 1 shows the input.
  std::uint8_t video_source = 0;
};

// Where a pass runs among the batch's layers.
enum class PassStage : std::uint8_t {
  // Before the polygons: the program writes every pixel, unblended, in place
  // of the background (the video background is not drawn under it).
  background,
  // After the sprites, blended over them: the program reads u_depth, the
  // depth the distance-field sprites left. Runs only if some were drawn.
  distance_field,
};

// A style's own full-frame program: a fragment shader in shaders/ (its
// vertex shader is full_frame.vert, one triangle over the target), built
// at start-up from the catalogue entry that lists it. Define one per
// program with static storage (e.g. an inline constexpr in the style's
// header): the renderer knows a program by its address.
//
// Besides u_pass and u_time (FullFramePass) the program may read what
// every program of the renderer is given: materials.glsl's u_frames and
// ring uniforms (sample_cube), u_patterns, u_output_size, u_input_size,
// u_pattern_size; and, at stage distance_field, u_depth (materials.glsl:
// distance_from_depth).
struct PassProgram {
  std::string_view fragment_file;  // in shaders/, e.g. "timeslice.frag"
  PassStage stage = PassStage::background;
};

// One run of a pass program over the whole output.
struct FullFramePass {
  static constexpr int kValues = 4;
  const PassProgram* program = nullptr;  // none: skipped
  // u_time: a cube time, input frames; the program reads it as frames after
  // the oldest the ring holds (sample_cube's units).
  double time = 0.0;
  // u_pass[kValues]: the program's own parameters, laid out as its shader reads them.
  std::array<glm::vec4, kValues> values{};
};

// Drawn in this order: background (or the passes of stage background, in
// batch order), polygons, sprites, then the passes of stage distance_field.
struct SliceBatch {
  glm::vec4 background{0.0f, 0.0f, 0.0f, 1.0f};
  bool background_video = false;  // fill with the input frame at background_time instead of a colour
  double background_time = 0.0;
  std::vector<FullFramePass> passes;
  std::vector<Polygon> polygons;
  std::vector<glm::vec2> polygon_vertices;
  std::vector<Sprite> sprites;

  void clear() {
    background = {0.0f, 0.0f, 0.0f, 1.0f};
    background_video = false;
    background_time = 0.0;
    passes.clear();
    polygons.clear();
    polygon_vertices.clear();
    sprites.clear();
  }
};

}  // namespace cubism::live
