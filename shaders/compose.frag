#version 330 core
// The final picture from the layers' pictures (render::Compositor): each
// layer its incoming style over its outgoing one while a switch lasts,
// layer b blended over layer a by the crossfader, a held picture fading
// out after a freeze's release, then the post controls and the master.
// All inputs are the output's size: read texel for texel.
//
// u_alpha (--alpha): the pictures' alpha is carried through, premultiplied
// (as the renderer leaves it; render_target.hpp, "Alpha"): the crossfades
// and the held picture's fade mix colour and alpha alike; the blend modes
// work on the premultiplied colours (a gap is transparent black, as it is
// black without --alpha) with alpha the union a + b - a b; the post
// controls work on the straight colour (brightness, contrast, saturation,
// and the master fading to black: the shape stays, its alpha unchanged).
// Off: every pixel opaque, as before.

uniform sampler2D u_a;
uniform sampler2D u_a_outgoing;
uniform sampler2D u_b;
uniform sampler2D u_b_outgoing;
uniform sampler2D u_held;
uniform ivec4 u_has;     // a outgoing, b, b outgoing, held
uniform vec4 u_weights;  // a's incoming weight, b's incoming weight, the crossfader, the held picture's weight
uniform int u_blend;     // live::Blend: normal, add, multiply, screen, difference
uniform int u_post;      // 0: the post controls are identity (skipped, so nothing rounds)
uniform vec4 u_post_values;  // brightness, contrast, saturation, master
uniform int u_alpha;     // 1: carry alpha (above); 0: opaque

out vec4 out_colour;

vec3 at(sampler2D picture, ivec2 p) { return texelFetch(picture, p, 0).rgb; }
vec4 at4(sampler2D picture, ivec2 p) { return texelFetch(picture, p, 0); }

vec3 post(vec3 c) {
  c = (c - 0.5) * u_post_values.y + 0.5 + u_post_values.x;
  float grey = dot(c, vec3(0.299, 0.587, 0.114));
  return mix(vec3(grey), c, u_post_values.z) * u_post_values.w;
}

// The same with alpha, premultiplied in and out.
vec4 with_alpha(ivec2 p) {
  vec4 a = at4(u_a, p);
  if (u_has.x != 0) a = mix(at4(u_a_outgoing, p), a, u_weights.x);
  vec4 c = a;
  if (u_has.y != 0) {
    vec4 b = at4(u_b, p);
    if (u_has.z != 0) b = mix(at4(u_b_outgoing, p), b, u_weights.y);
    vec4 blended = b;
    float both = a.a + b.a - a.a * b.a;
    if (u_blend == 1) blended = vec4(min(a.rgb + b.rgb, vec3(1.0)), both);
    else if (u_blend == 2) blended = vec4(a.rgb * b.rgb, both);
    else if (u_blend == 3) blended = vec4(1.0 - (1.0 - a.rgb) * (1.0 - b.rgb), both);
    else if (u_blend == 4) blended = vec4(abs(a.rgb - b.rgb), both);
    c = mix(a, blended, u_weights.z);
  }
  if (u_has.w != 0) c = mix(c, at4(u_held, p), u_weights.w);
  c = clamp(c, 0.0, 1.0);
  if (u_post != 0 && c.a > 0.0) c.rgb = clamp(post(c.rgb / c.a), 0.0, 1.0) * c.a;
  return vec4(min(c.rgb, vec3(c.a)), c.a);
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
#ifdef B_OVER_TARGET
  // The fast path: layer a is already in the target; fixed-function
  // blending by the crossfader (constant alpha) lays layer b over it.
  // With alpha, the blend's constant alpha mixes b's alpha in as well.
  out_colour = u_alpha != 0 ? at4(u_b, p) : vec4(at(u_b, p), 1.0);
  return;
#endif
  if (u_alpha != 0) {
    out_colour = with_alpha(p);
    return;
  }
  vec3 a = at(u_a, p);
  if (u_has.x != 0) a = mix(at(u_a_outgoing, p), a, u_weights.x);
  vec3 c = a;
  if (u_has.y != 0) {
    vec3 b = at(u_b, p);
    if (u_has.z != 0) b = mix(at(u_b_outgoing, p), b, u_weights.y);
    vec3 blended = b;
    if (u_blend == 1) blended = min(a + b, vec3(1.0));
    else if (u_blend == 2) blended = a * b;
    else if (u_blend == 3) blended = 1.0 - (1.0 - a) * (1.0 - b);
    else if (u_blend == 4) blended = abs(a - b);
    c = mix(a, blended, u_weights.z);
  }
  if (u_has.w != 0) c = mix(c, at(u_held, p), u_weights.w);
  if (u_post != 0) c = post(c);
  out_colour = vec4(clamp(c, 0.0, 1.0), 1.0);
}
