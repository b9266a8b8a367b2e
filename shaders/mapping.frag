#version 330 core
// The output mapping's last pass (render::MappingPass, render/mapping.hpp):
// the picture at (u, v), dimmed by the soft edges (in the picture's space)
// and cut by the masks (in the output's pixels). The same arithmetic as
// render::EdgeBlend::factor and render::Mask::factor, which the tests
// compare with.

const int kMaxBlends = 4;
const int kMaxMasks = 8;
const int kMaxMaskPoints = 64;

uniform sampler2D u_picture;   // GL rows: v = 0 (the top) is t = 1
uniform int u_blend_count;
uniform int u_blend_sides[kMaxBlends];           // 0 left, 1 right, 2 top, 3 bottom
uniform vec3 u_blends[kMaxBlends];               // width, gamma, power
uniform int u_mask_count;
uniform ivec3 u_masks[kMaxMasks];                // first point, point count, hide inside (1) or outside (0)
uniform float u_mask_feather[kMaxMasks];         // in pixels
uniform vec4 u_mask_bounds[kMaxMasks];           // each mask's box, its feather's half outside it: x0, y0, x1, y1 (pixels)
uniform vec2 u_mask_points[kMaxMaskPoints];      // in pixels, y down
uniform float u_output_height;                   // pixels

in vec2 v_picture;
out vec4 out_colour;

float ramp(float t, float power) {
  t = clamp(t, 0.0, 1.0);
  return t < 0.5 ? 0.5 * pow(2.0 * t, power) : 1.0 - 0.5 * pow(2.0 * (1.0 - t), power);
}

// Signed distance to mask m's polygon, negative inside (even-odd).
float signed_distance(vec2 p, int m) {
  int first = u_masks[m].x, count = u_masks[m].y;
  vec2 v0 = u_mask_points[first];
  float d = dot(p - v0, p - v0);
  float s = 1.0;
  for (int k = 0, j = count - 1; k < count; j = k, ++k) {
    vec2 vi = u_mask_points[first + k], vj = u_mask_points[first + j];
    vec2 e = vj - vi, w = p - vi;
    vec2 b = w - e * clamp(dot(w, e) / dot(e, e), 0.0, 1.0);
    d = min(d, dot(b, b));
    bvec3 c = bvec3(p.y >= vi.y, p.y < vj.y, e.x * w.y > e.y * w.x);
    if (all(c) || all(not(c))) s = -s;
  }
  return s * sqrt(d);
}

void main() {
  vec2 uv = v_picture;
  vec3 c = texture(u_picture, vec2(uv.x, 1.0 - uv.y)).rgb;
  float f = 1.0;
  for (int i = 0; i < u_blend_count; ++i) {
    int side = u_blend_sides[i];
    float from_edge = side == 0 ? uv.x : side == 1 ? 1.0 - uv.x : side == 2 ? uv.y : 1.0 - uv.y;
    vec3 b = u_blends[i];
    if (from_edge < b.x) f *= pow(ramp(from_edge / b.x, b.z), 1.0 / b.y);
  }
  vec2 px = vec2(gl_FragCoord.x, u_output_height - gl_FragCoord.y);
  for (int m = 0; m < u_mask_count; ++m) {
    // Outside the box by more than half the feather: plainly outside (no distance to work out).
    vec4 box = u_mask_bounds[m];
    if (any(lessThan(px, box.xy)) || any(greaterThan(px, box.zw))) {
      f *= u_masks[m].z != 0 ? 1.0 : 0.0;
      continue;
    }
    float outside = signed_distance(px, m);
    float feather = u_mask_feather[m];
    float shown_outside = feather > 0.0 ? clamp(0.5 + outside / feather, 0.0, 1.0) : (outside > 0.0 ? 1.0 : 0.0);
    f *= u_masks[m].z != 0 ? shown_outside : 1.0 - shown_outside;
  }
  out_colour = vec4(c * f, 1.0);
}
