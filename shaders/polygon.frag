#version 330 core
#include "materials.glsl"

in vec2 v_video_uv;
in vec2 v_local;
in vec4 v_colour;
in float v_since_oldest;
in float v_overlay_strength;
flat in ivec2 v_kind;

out vec4 out_colour;

void main() {
  out_colour = shade_material(v_kind.x, v_colour, v_video_uv, v_since_oldest, v_local, -1, v_kind.y,
                              v_overlay_strength);
}
