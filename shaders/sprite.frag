#version 330 core
#include "materials.glsl"

in vec2 v_local;
in vec2 v_video_uv;
in vec4 v_colour;
in float v_since_oldest;
in float v_overlay_strength;
in vec3 v_seed_offset;
flat in ivec3 v_kind;

uniform float u_depth_scale;  // 1 / output diagonal in pixels

out vec4 out_colour;

void main() {
  int material = v_kind.x;
  out_colour = shade_material(material, v_colour, v_video_uv, v_since_oldest, v_local, v_kind.y, v_kind.z,
                              v_overlay_strength);
  if (material == MATERIAL_SEED_DISTANCE) {
    // The exact 3D distance to the seed; the depth test keeps the nearest seed.
    if (length(v_local - 0.5) > 0.5) discard;
    gl_FragDepth = clamp(length(v_seed_offset) * u_depth_scale, 0.0, 1.0);
  } else {
    gl_FragDepth = gl_FragCoord.z;
  }
}
