#version 330 core
// The timeslice style's pass (live::TimesliceStyle::kPass, a
// live::TimeField): output pixel p shows the cube at base + offset(p),
// linear between frames, with up to MAX_ECHOES older moments mixed in.
// offset() is the same formula as live::TimesliceStyle::offset_at on the
// CPU; keep the two equal.
#include "materials.glsl"

const int MAX_ECHOES = 8;  // live::TimeField::kMaxEchoes
const float PI = 3.14159265358979;

uniform vec2 u_output_size;
uniform vec2 u_input_size;
uniform float u_time;          // base time, frames after the oldest held
uniform vec4 u_pass[4];        // as live::TimesliceStyle::pass_of lays them out
#define u_base u_time
#define u_wave u_pass[0]             // amplitude (frames), wavelength (widths), angle (rad), phase (rad)
#define u_tilt u_pass[1].xy          // frames per width, per height
#define u_slit_scan u_pass[1].zw     // position now (0..1), speed (widths per frame)
#define u_radial u_pass[2].xyz       // centre (output space), slope (frames per width)
#define u_slit (u_pass[2].w != 0.0)  // slit-scan instead of the sum
#define u_echo u_pass[3].xyz         // spacing (frames), decay, edges (0 or 1)
#define u_echoes int(u_pass[3].w)

out vec4 out_colour;

float fract_of(float x) { return x - floor(x); }

float offset_at(vec2 p) {
  if (u_slit) return -fract_of(u_slit_scan.x - p.x) / u_slit_scan.y;
  float aspect = u_output_size.x / u_output_size.y;
  vec2 q = vec2(p.x - 0.5, (p.y - 0.5) / aspect);
  float offset = dot(u_tilt, p);
  float along = q.x * cos(u_wave.z) - q.y * sin(u_wave.z);
  offset += u_wave.x * sin(2.0 * PI * along / u_wave.y - u_wave.w);
  vec2 c = vec2(u_radial.x - 0.5, (u_radial.y - 0.5) / aspect);
  offset += u_radial.z * length(q - c);
  return offset;
}

float luma(vec3 c) { return dot(c, vec3(0.299, 0.587, 0.114)); }

// The edge strength of the cube at uv and time s (a Sobel of luma, 0..1).
float edge_at(vec2 uv, float s) {
  vec2 e = 1.0 / u_input_size;
  float tl = luma(sample_cube(uv + vec2(-e.x, -e.y), s)), tc = luma(sample_cube(uv + vec2(0.0, -e.y), s));
  float tr = luma(sample_cube(uv + vec2(e.x, -e.y), s)), ml = luma(sample_cube(uv + vec2(-e.x, 0.0), s));
  float mr = luma(sample_cube(uv + vec2(e.x, 0.0), s)), bl = luma(sample_cube(uv + vec2(-e.x, e.y), s));
  float bc = luma(sample_cube(uv + vec2(0.0, e.y), s)), br = luma(sample_cube(uv + vec2(e.x, e.y), s));
  float gx = (tr + 2.0 * mr + br) - (tl + 2.0 * ml + bl);
  float gy = (bl + 2.0 * bc + br) - (tl + 2.0 * tc + tr);
  return clamp(length(vec2(gx, gy)) * 0.5, 0.0, 1.0);
}

void main() {
  vec2 p = vec2(gl_FragCoord.x, u_output_size.y - gl_FragCoord.y) / u_output_size;  // output space, y down
  float s = u_base + offset_at(p);
  vec3 colour = sample_cube(p, s);
  if (u_echoes > 1) {
    float weight = 1.0, total = 1.0;
    vec3 light = vec3(0.0);
    for (int i = 1; i < MAX_ECHOES; ++i) {
      if (i >= u_echoes) break;
      weight *= u_echo.y;
      float si = s - float(i) * u_echo.x;
      if (u_echo.z > 0.5) {
        light += vec3(weight * smoothstep(0.08, 0.35, edge_at(p, si)));  // edges, not grain
      } else {
        colour += weight * sample_cube(p, si);
        total += weight;
      }
    }
    colour = colour / total + light;
  }
  out_colour = vec4(clamp(colour, 0.0, 1.0), 1.0);
}
