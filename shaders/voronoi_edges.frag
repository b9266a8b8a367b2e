#version 330 core
// The voronoi style's pass (live::VoronoiStyle::kEdgesPass): lines where
// its cells meet, found from the distance field the seed sprites left in
// the depth buffer: inside a cell the distance to its seed
// is convex along any line, and where two cells meet the nearest distance
// (the smaller of two) has a ridge. The second difference across a ridge,
// 2 d(p) - d(p + e) - d(p - e), is positive within |e| of it and never
// inside a cell, so it marks the edges and nothing else.
#include "materials.glsl"

uniform sampler2D u_depth;  // the target's depth buffer (GL rows: bottom up)
uniform vec2 u_output_size;
uniform vec4 u_pass[2];     // as live::VoronoiStyle::slice lays them out
#define u_edge_width u_pass[0].x  // output pixels
#define u_edge_colour u_pass[1]

out vec4 out_colour;

// The distance to the nearest seed at GL pixel `pixel`, in output pixels.
float distance_at(vec2 pixel) {
  vec2 clamped = clamp(pixel, vec2(0.0), u_output_size - 1.0);
  float depth = texelFetch(u_depth, ivec2(clamped), 0).r;
  vec2 output_point = vec2(clamped.x + 0.5, u_output_size.y - clamped.y - 0.5) / u_output_size;  // y down
  vec2 P = (output_point - 0.5) * (u_output_size / u_output_size.x);
  return distance_from_depth(depth, P) * u_output_size.x;
}

void main() {
  vec2 pixel = floor(gl_FragCoord.xy);
  float half_width = max(0.5, 0.5 * u_edge_width);
  float d = distance_at(pixel);
  float ridge = 0.0;
  const vec2 directions[4] = vec2[4](vec2(1.0, 0.0), vec2(0.0, 1.0), vec2(0.7071, 0.7071), vec2(0.7071, -0.7071));
  for (int i = 0; i < 4; ++i) {
    vec2 e = round(directions[i] * half_width);
    float step_length = length(e);
    // Not across the frame's border, where clamping would fake a ridge.
    if (step_length < 0.5 || any(lessThan(pixel - abs(e), vec2(0.0))) ||
        any(greaterThan(pixel + abs(e), u_output_size - 1.0)))
      continue;
    // Per unit of step, so diagonals and rounding weigh alike.
    ridge = max(ridge, (2.0 * d - distance_at(pixel + e) - distance_at(pixel - e)) / step_length);
  }
  // A ridge of two cones rises by up to twice their slopes: full from a
  // quarter of that, faded in below.
  float alpha = smoothstep(0.1, 0.3, ridge) * u_edge_colour.a;
  if (alpha <= 0.0) discard;
  out_colour = vec4(u_edge_colour.rgb, alpha);
}
