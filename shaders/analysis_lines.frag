#version 330 core
in float v_strength;
uniform float u_opacity;
out vec4 o_colour;

void main() { o_colour = vec4(1.0, 1.0, 0.2, u_opacity * v_strength); }
