#version 330 core
// Flat and atlas sprites (impressionist strokes, dabs): the colour, tinted
// by a brush image when the sprite has one. The hot path of a painting
// style, so it reads only what it needs (see sprite_video, sprite_distance):
// the second texture only in the variant built with WITH_OVERLAY.
#include "materials.glsl"

in vec2 v_local;
in vec4 v_colour;
in float v_overlay_strength;
flat in ivec3 v_kind;  // material, atlas layer (-1: none), overlay layer
flat in float v_brush_lod;

out vec4 out_colour;

void main() {
  vec4 result = v_colour;
  if (v_kind.y >= 0) result = tint_by_brush(v_colour, textureLod(u_patterns, vec3(v_local, float(v_kind.y)), v_brush_lod));
#ifdef WITH_OVERLAY
  result = apply_overlay(result, v_local, v_kind.z, v_overlay_strength);
#endif
  out_colour = result;
}
