// What a style hands the GPU for one output time: plain data, two primitive
// kinds (sprites and convex polygons), no GL types. Cleared and refilled
// every frame; its vectors keep their capacity, so steady state allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

namespace cubism::live {

enum class Material : std::uint8_t {
  flat,           // colour
  atlas,          // pattern-library layer (a brush image: grey + alpha) tinted by colour
  video,          // the frame ring sampled at source_time through the texture transform
  seed_distance,  // colour; depth = 3D distance to the seed, nearest wins (Voronoi)
};

// Pattern-library layers, generated at start-up by the renderer. Styles name them here.
enum class Pattern : std::int8_t {
  none = -1,
  soft_brush = 0,
  paint_stroke = 1,
  photo_border = 2,
  paper = 3,
  bubble = 4,
  // Impressionist brushes (a stroke along x, across y).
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
  float seed_time_offset = 0.0f;    // seed_distance: (seed t - output t) in the same units as size.x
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
  // Video material: 0 the input, 1 the second input (`--input2`; its frame
  // beside the input's frame source_time). Without a second input, 1 shows the input.
  std::uint8_t stream = 0;
};

// A full-frame pass over the background: output pixel p (output space)
// shows the cube at time  base + offset(p),  linear between frames, where
// offset is a tilted plane, a travelling sine wave and a radial cone
// summed, or, for slit-scan, how long ago a moving scanline passed p.
// Echoes: K moments spaced `echo_spacing` frames further back, each
// weighted by echo_decay^i (normalised), or, with echo_edges, the first
// moment whole and the others adding only the edge strength of their frame.
struct TimeField {
  bool enabled = false;
  double base = 0.0;                 // cube time, input frames
  glm::vec2 tilt{0.0f};              // frames per output width (x) and height (y)
  float wave_amplitude = 0.0f;       // frames
  float wave_wavelength = 1.0f;      // output widths
  float wave_angle = 0.0f;           // radians, the direction the wave runs, counter-clockwise on screen
  float wave_phase = 0.0f;           // radians
  glm::vec2 radial_centre{0.5f, 0.5f};
  float radial_slope = 0.0f;         // frames per output width from the centre
  bool slit = false;                 // slit-scan instead of the sum above
  float slit_position = 0.0f;        // where the scanline is now, 0..1 across the output
  float slit_speed = 0.01f;          // output widths a frame the scanline moves (> 0)
  int echoes = 1;                    // 1..kMaxEchoes
  float echo_spacing = 4.0f;         // frames
  float echo_decay = 0.6f;           // weight of echo i: decay^i
  bool echo_edges = false;
  static constexpr int kMaxEchoes = 8;
};

// Drawn in this order: background (or the time field), polygons, sprites.
struct SliceBatch {
  glm::vec4 background{0.0f, 0.0f, 0.0f, 1.0f};
  bool background_video = false;  // fill with the input frame at background_time instead of a colour
  double background_time = 0.0;
  // Seed-distance sprites: lines of about this many output pixels where two
  // cells meet, found from the distance field (0: none).
  float cell_edge_width = 0.0f;
  glm::vec4 cell_edge_colour{0.0f, 0.0f, 0.0f, 1.0f};
  TimeField time_field;
  std::vector<Polygon> polygons;
  std::vector<glm::vec2> polygon_vertices;
  std::vector<Sprite> sprites;

  void clear() {
    background = {0.0f, 0.0f, 0.0f, 1.0f};
    background_video = false;
    background_time = 0.0;
    cell_edge_width = 0.0f;
    cell_edge_colour = {0.0f, 0.0f, 0.0f, 1.0f};
    time_field = TimeField{};
    polygons.clear();
    polygon_vertices.clear();
    sprites.clear();
  }
};

}  // namespace cubism::live
