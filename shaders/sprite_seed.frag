#version 330 core
// Seed-distance sprites (Voronoi cells): a disc in the colour of its seed
// whose depth is the exact 3D distance to the seed, so the depth test keeps
// the nearest seed per pixel.
#include "materials.glsl"

in vec2 v_local;
in vec4 v_colour;
in float v_overlay_strength;
in vec3 v_seed_offset;  // pixels from the seed, x y and time
flat in ivec3 v_kind;   // material, atlas layer, overlay layer

uniform float u_depth_scale;  // 1 / output diagonal in pixels

out vec4 out_colour;

void main() {
  if (length(v_local - 0.5) > 0.5) discard;
  out_colour = apply_overlay(v_colour, v_local, v_kind.z, v_overlay_strength);
  gl_FragDepth = clamp(length(v_seed_offset) * u_depth_scale, 0.0, 1.0);
}
