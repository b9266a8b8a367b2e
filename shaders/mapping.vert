#version 330 core
// The output mapping's last pass (render::MappingPass): a tessellated grid
// over the picture. Each vertex carries its picture point (u, v) and where
// the mesh warp puts it in the corner pin's unit square; the corner pin's
// homography is applied here, its W becoming the clip w, so GL's
// perspective-correct interpolation makes (u, v) linear in the unit
// square's space: the corner pin is exact per fragment, however coarse the
// grid (the grid only follows the mesh warp's bilinear cells).

layout(location = 0) in vec2 a_warped;   // the mesh's point, in the corner pin's unit square
layout(location = 1) in vec2 a_picture;  // the picture's point (u, v), y down

uniform mat3 u_homography;  // unit square -> output (0..1, y down); column-major as GL takes it

out vec2 v_picture;

void main() {
  vec3 h = u_homography * vec3(a_warped, 1.0);  // (X, Y, W): the output point is (X / W, Y / W)
  // Output (x, y down) in 0..1 to clip space, multiplied through by W.
  gl_Position = vec4(2.0 * h.x - h.z, h.z - 2.0 * h.y, 0.0, h.z);
  v_picture = a_picture;
}
