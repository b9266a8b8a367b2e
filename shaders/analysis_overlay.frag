#version 330 core
// What the styles see, over the output: the flow as a colour wheel (hue the
// direction, brightness the speed, inconsistent flow greyed), or importance
// (local colour variance) as a heat map.

in vec2 v_uv;
uniform int u_mode;             // 0 flow wheel, 2 importance
uniform float u_opacity;
uniform float u_flow_scale;     // speed, in analysis pixels a frame, shown at full brightness
uniform float u_variance_scale; // log variance shown as the top of the heat map
uniform sampler2D u_flow;       // RG32F, analysis pixels a frame
uniform sampler2D u_valid;      // R8: the stored 1 (agree) reads as 1/255
uniform sampler2D u_variance;   // R32F
out vec4 o_colour;

vec3 hsv(float h, float s, float v) {
  vec3 k = clamp(abs(mod(h * 6.0 + vec3(0.0, 4.0, 2.0), 6.0) - 3.0) - 1.0, 0.0, 1.0);
  return v * mix(vec3(1.0), k, s);
}

vec3 heat(float x) {  // black, red, yellow, white
  return clamp(vec3(3.0 * x, 3.0 * x - 1.0, 3.0 * x - 2.0), 0.0, 1.0);
}

void main() {
  vec3 colour;
  if (u_mode == 0) {
    vec2 f = texture(u_flow, v_uv).xy;
    float speed = clamp(length(f) / u_flow_scale, 0.0, 1.0);
    float hue = atan(f.y, f.x) / 6.2831853 + 0.5;
    colour = hsv(hue, 1.0, speed);
    if (texture(u_valid, v_uv).r < 0.5 / 255.0) colour = mix(colour, vec3(0.5), 0.7);
  } else {
    float v = log(1.0 + texture(u_variance, v_uv).r) / u_variance_scale;
    colour = heat(clamp(v, 0.0, 1.0));
  }
  o_colour = vec4(colour, u_opacity);
}
