#version 330 core
// The cached GUI, premultiplied by its alpha (as Dear ImGui leaves it in a
// cleared transparent target), drawn with blending ONE, ONE_MINUS_SRC_ALPHA.

in vec2 v_uv;
uniform sampler2D u_gui;
out vec4 o_colour;

void main() { o_colour = texture(u_gui, v_uv); }
