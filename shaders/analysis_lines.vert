#version 330 core
// Short line segments on a grid over the output, one instance a cell: flow
// arrows (a shaft and two barbs) or orientation strokes (along the edge,
// as long as the gradient is strong). Fields are read with texelFetch at
// the cell's centre in analysis pixels.

uniform int u_mode;              // 1 flow arrows, 3 orientation
uniform ivec2 u_grid;            // cells across and down
uniform vec2 u_field_size;       // analysis width, height
uniform float u_arrow_scale;     // output pixels per analysis pixel of flow
uniform float u_magnitude_scale; // gradient magnitude drawn at full length
uniform vec2 u_output_size;
uniform sampler2D u_flow;
uniform sampler2D u_orientation;
uniform sampler2D u_magnitude;
out float v_strength;

void main() {
  int cell = gl_InstanceID;
  vec2 cell_uv = (vec2(cell % u_grid.x, cell / u_grid.x) + 0.5) / vec2(u_grid);
  ivec2 texel = ivec2(cell_uv * u_field_size);
  vec2 centre = cell_uv * u_output_size;  // output pixels, y down
  vec2 a, b;
  int v = gl_VertexID;  // 0..5: three segments
  if (u_mode == 1) {
    vec2 f = texelFetch(u_flow, texel, 0).xy * u_arrow_scale;
    vec2 tip = centre + f;
    vec2 back = length(f) > 0.0 ? -normalize(f) * min(4.0, 0.4 * length(f)) : vec2(0.0);
    vec2 side = vec2(-back.y, back.x) * 0.5;
    if (v < 2) { a = centre; b = tip; }
    else if (v < 4) { a = tip; b = tip + back + side; }
    else { a = tip; b = tip + back - side; }
    v_strength = clamp(length(f) / 2.0, 0.2, 1.0);
  } else {
    float angle = texelFetch(u_orientation, texel, 0).r;
    float strength = clamp(texelFetch(u_magnitude, texel, 0).r / u_magnitude_scale, 0.0, 1.0);
    vec2 along = vec2(cos(angle), sin(angle)) * 0.45 * strength * (u_output_size.x / float(u_grid.x));
    a = centre - along;
    b = centre + along;
    if (v >= 2) b = a;  // one segment only
    v_strength = strength;
  }
  vec2 p = (v % 2 == 0) ? a : b;
  gl_Position = vec4(p.x / u_output_size.x * 2.0 - 1.0, 1.0 - p.y / u_output_size.y * 2.0, 0.0, 1.0);
}
