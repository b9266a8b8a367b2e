#version 330 core
// Convex polygons of any material; built again with VIDEO_ONLY (and
// WITH_OVERLAY, WITH_BLUR) for video polygons, whose pixels then skip the
// branches they would not take.
#include "materials.glsl"

in vec2 v_video_uv;
in vec2 v_local;
in vec4 v_colour;
in float v_since_oldest;
in float v_overlay_strength;
flat in ivec2 v_kind;  // material, overlay layer
flat in float v_blur;  // input pixels: the video as a 3x3 box of taps that far apart (0: sharp)

uniform vec2 u_input_size;  // pixels

out vec4 out_colour;

void main() {
#ifdef VIDEO_ONLY
#ifdef WITH_BLUR
  vec2 step = v_blur / u_input_size;
  vec3 sum = vec3(0.0);
  for (int y = -1; y <= 1; ++y)
    for (int x = -1; x <= 1; ++x) sum += sample_cube(v_video_uv + vec2(x, y) * step, v_since_oldest);
  vec4 video = vec4(sum / 9.0 * v_colour.rgb, v_colour.a);
#else
  vec4 video = vec4(sample_cube(v_video_uv, v_since_oldest) * v_colour.rgb, v_colour.a);
#endif
#ifdef WITH_OVERLAY
  video = apply_overlay(video, v_local, v_kind.y, v_overlay_strength);
#endif
  out_colour = video;
#else
  out_colour = shade_material(v_kind.x, v_colour, v_video_uv, v_since_oldest, v_local, -1, v_kind.y,
                              v_overlay_strength);
#endif
}
