#version 330 core
// Distance-field sprites (live::Material::distance_field; Voronoi's cells):
// a square around the sprite's centre in its colour; its depth, set per
// vertex (sprite.vert), orders the sprites at each pixel by their exact 3D
// distance, so the depth test keeps the nearest.
#include "materials.glsl"

in vec2 v_video_uv;  // the second texture's coordinates: the sprite's texture transform
in vec4 v_colour;
in float v_overlay_strength;
flat in ivec3 v_kind;  // material, atlas layer, overlay layer

out vec4 out_colour;

void main() {
  vec4 colour = v_colour;
  if (v_kind.z >= 0 && all(greaterThanEqual(v_video_uv, vec2(0.0))) && all(lessThanEqual(v_video_uv, vec2(1.0)))) {
    // One image per cell, not tiled: outside it the cell is left as it is.
    vec4 second = texture(u_patterns, vec3(v_video_uv, float(v_kind.z)));
    colour.rgb *= mix(vec3(1.0), second.rgb, v_overlay_strength * second.a);
  }
  out_colour = colour;
}
