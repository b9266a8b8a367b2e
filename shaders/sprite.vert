#version 330 core
// One quad per live::Sprite, its four corners four vertices (see Renderer). Output space [0,1]^2, y down;
// rotations happen in pixels so they do not shear on non-square outputs.

layout(location = 0) in vec4 a_centre_size;  // centre.xy, size.xy (output space)
layout(location = 1) in vec4 a_angles;       // angle, texture angle, time since oldest, distance z
layout(location = 2) in vec4 a_colour;
layout(location = 3) in vec4 a_texture;      // source centre.xy, source size.xy (input space)
layout(location = 4) in ivec4 a_kind;        // material, atlas layer, overlay layer, corner 0..3
layout(location = 5) in float a_overlay_strength;

uniform vec2 u_output_size;  // pixels
uniform vec2 u_input_size;   // pixels
uniform float u_pattern_size;  // pixels of a pattern-library layer

const int MATERIAL_DISTANCE_FIELD = 3;
// Distance-field depth (see materials.glsl: DISTANCE_DEPTH_LIFT, DISTANCE_DEPTH_RANGE).
const float DISTANCE_DEPTH_LIFT = 4.0;
const float DISTANCE_DEPTH_RANGE = 6.0;

out vec2 v_local;
out vec2 v_video_uv;
out vec4 v_colour;
out float v_since_oldest;
out float v_overlay_strength;
flat out ivec3 v_kind;
flat out float v_brush_lod;  // mip level of the brush image: one per sprite, no derivatives

// Counter-clockwise on screen, in y-down coordinates.
vec2 screen_rotate(vec2 v, float angle) {
  float c = cos(angle), s = sin(angle);
  return vec2(c * v.x + s * v.y, -s * v.x + c * v.y);
}

void main() {
  vec2 q = vec2(float(a_kind.w & 1), float(a_kind.w >> 1)) - 0.5;
  vec2 offset = screen_rotate(q * a_centre_size.zw * u_output_size, a_angles.x);
  vec2 p = a_centre_size.xy + offset / u_output_size;
  float depth = 0.0;
  if (a_kind.x == MATERIAL_DISTANCE_FIELD) {
    // The squared 3D distance to the sprite's centre S (at height z),
    // d^2 = |P - S|^2 + z^2 (in output widths, from the frame's centre), less
    // |P|^2, which every sprite shares at a pixel: what remains,
    // |S|^2 + z^2 - 2 P.S, orders the sprites at a pixel exactly as their distance does and is linear in P, so the
    // rasteriser interpolates it without error and the depth test keeps the
    // nearest seed, with early depth tests (no gl_FragDepth). Lifted and
    // scaled into [0, 1] for |P|^2 <= LIFT and d^2 <= RANGE - LIFT.
    vec2 to_widths = u_output_size / u_output_size.x;
    vec2 P = (p - 0.5) * to_widths, S = (a_centre_size.xy - 0.5) * to_widths;
    float z = a_angles.w;
    depth = (dot(S, S) + z * z - 2.0 * dot(P, S) + DISTANCE_DEPTH_LIFT) / DISTANCE_DEPTH_RANGE;
  }
  gl_Position = vec4(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, depth * 2.0 - 1.0, 1.0);

  v_local = q + 0.5;
  v_video_uv = a_texture.xy + screen_rotate(q * a_texture.zw * u_input_size, a_angles.y) / u_input_size;
  v_colour = a_colour;
  v_since_oldest = a_angles.z;
  v_overlay_strength = a_overlay_strength;
  v_kind = a_kind.xyz;
  // As a GPU would choose for an unturned sprite: the level where a texel
  // covers a pixel along the sprite's narrower side.
  vec2 size_px = max(a_centre_size.zw * u_output_size, vec2(1e-3));
  v_brush_lod = max(0.0, log2(u_pattern_size / min(size_px.x, size_px.y)));
}
