// Shared by the sprite and polygon fragment shaders: the materials of
// live::Material and the frame ring sampled at a cube time.

uniform sampler2DArray u_frames;    // the frame ring, one layer per slot
uniform sampler2DArray u_patterns;  // brush images and second textures (live::Pattern)
uniform int u_ring_layers;
uniform int u_ring_base;            // layer of the oldest frame on the GPU
uniform float u_ring_span;          // newest - oldest, in frames

const int MATERIAL_FLAT = 0;
const int MATERIAL_ATLAS = 1;
const int MATERIAL_VIDEO = 2;
const int MATERIAL_DISTANCE_FIELD = 3;

// Distance-field sprites store d^2 - |P|^2, lifted and scaled (sprite.vert):
// depth = (d^2 - |P|^2 + LIFT) / RANGE, P the pixel in output widths from
// the frame's centre. Keep these equal to sprite.vert's.
const float DISTANCE_DEPTH_LIFT = 4.0;
const float DISTANCE_DEPTH_RANGE = 6.0;

// The 3D distance to the nearest distance-field sprite's centre, in output
// widths, from the depth buffer at pixel `P` (output widths from the centre).
float distance_from_depth(float depth, vec2 P) {
  return sqrt(max(0.0, depth * DISTANCE_DEPTH_RANGE - DISTANCE_DEPTH_LIFT + dot(P, P)));
}

// The cube at input point uv and time `since_oldest` (frames after the
// oldest held): bilinear in space, linear between the two frames around it.
vec3 sample_cube(vec2 uv, float since_oldest) {
  float s = clamp(since_oldest, 0.0, u_ring_span);
  float f = floor(s);
  float w = s - f;
  int l0 = (u_ring_base + int(f)) % u_ring_layers;
  vec3 a = texture(u_frames, vec3(uv, float(l0))).rgb;
  if (w <= 0.0) return a;
  int l1 = (u_ring_base + min(int(f) + 1, int(u_ring_span))) % u_ring_layers;
  vec3 b = texture(u_frames, vec3(uv, float(l1))).rgb;
  return mix(a, b, w);
}

// The second texture multiplied in over the element's own [0,1]^2.
vec4 apply_overlay(vec4 colour, vec2 local, int overlay, float overlay_strength) {
  if (overlay >= 0) {
    vec3 second = texture(u_patterns, vec3(local, float(overlay))).rgb;
    colour.rgb *= mix(vec3(1.0), second, overlay_strength);
  }
  return colour;
}

// The brush image tints: its grey scales the colour, its alpha the cover.
vec4 tint_by_brush(vec4 colour, vec4 brush) {
  return vec4(colour.rgb * brush.r, colour.a * brush.a);
}

vec4 shade_material(int material, vec4 colour, vec2 video_uv, float since_oldest, vec2 local, int atlas,
                    int overlay, float overlay_strength) {
  vec4 result = colour;
  if (material == MATERIAL_VIDEO) {
    result = vec4(sample_cube(video_uv, since_oldest) * colour.rgb, colour.a);
  } else if (material == MATERIAL_ATLAS && atlas >= 0) {
    result = tint_by_brush(colour, texture(u_patterns, vec3(local, float(atlas))));
  }
  return apply_overlay(result, local, overlay, overlay_strength);
}
