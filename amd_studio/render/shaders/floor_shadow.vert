#version 330 core
// The square of floor the shadow texture covers, drawn over the floor.

in vec2 in_corner;

uniform vec2 u_center;
uniform float u_half_size;
uniform float u_floor;
uniform mat4 u_view_proj;

out vec2 v_uv;

void main() {
    v_uv = in_corner * 0.5 + 0.5;
    vec2 xz = u_center + in_corner * u_half_size;
    gl_Position = u_view_proj * vec4(xz.x, u_floor + 0.001, xz.y, 1.0);
}
