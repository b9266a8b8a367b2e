#version 330 core
// The final picture from the layers' pictures (render::Compositor): each
// layer its incoming style over its outgoing one while a switch lasts,
// layer b blended over layer a by the crossfader, a held picture fading
// out after a freeze's release, then the post controls and the master.
// All inputs are the output's size: read texel for texel.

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

out vec4 out_colour;

vec3 at(sampler2D picture, ivec2 p) { return texelFetch(picture, p, 0).rgb; }

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
#ifdef B_OVER_TARGET
  // The fast path: layer a is already in the target; fixed-function
  // blending by the crossfader (constant alpha) lays layer b over it.
  out_colour = vec4(at(u_b, p), 1.0);
  return;
#endif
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
  if (u_post != 0) {
    c = (c - 0.5) * u_post_values.y + 0.5 + u_post_values.x;
    float grey = dot(c, vec3(0.299, 0.587, 0.114));
    c = mix(vec3(grey), c, u_post_values.z) * u_post_values.w;
  }
  out_colour = vec4(clamp(c, 0.0, 1.0), 1.0);
}
