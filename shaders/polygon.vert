#version 330 core
// Convex polygons, fanned into triangles on the CPU; every vertex carries
// its polygon's material. Output space [0,1]^2, y down.

layout(location = 0) in vec4 a_position_uv;  // position.xy (output space), video uv.xy (input space)
layout(location = 1) in vec4 a_colour;
layout(location = 2) in vec4 a_local_time;   // overlay coordinates.xy, time since oldest, overlay strength
layout(location = 3) in ivec2 a_kind;        // material, overlay layer
layout(location = 4) in float a_blur;        // input pixels

out vec2 v_video_uv;
out vec2 v_local;
out vec4 v_colour;
out float v_since_oldest;
out float v_overlay_strength;
flat out ivec2 v_kind;
flat out float v_blur;

void main() {
  vec2 p = a_position_uv.xy;
  gl_Position = vec4(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, 0.0, 1.0);
  v_video_uv = a_position_uv.zw;
  v_local = a_local_time.xy;
  v_colour = a_colour;
  v_since_oldest = a_local_time.z;
  v_overlay_strength = a_local_time.w;
  v_kind = a_kind;
  v_blur = a_blur;
}
