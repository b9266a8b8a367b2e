#version 330 core
// Video sprites (mosaic tiles, a background between two frames): the cube
// sampled at the sprite's time through its texture transform.
#include "materials.glsl"

in vec2 v_local;
in vec2 v_video_uv;
in vec4 v_colour;
in float v_since_oldest;
in float v_overlay_strength;
flat in ivec3 v_kind;  // material, atlas layer, overlay layer

out vec4 out_colour;

void main() {
  vec4 video = vec4(sample_cube(v_video_uv, v_since_oldest) * v_colour.rgb, v_colour.a);
  out_colour = apply_overlay(video, v_local, v_kind.z, v_overlay_strength);
}
