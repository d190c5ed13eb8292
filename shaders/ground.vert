#version 330 core
// A large square on the floor around the point the camera looks at; the fragment shader
// draws the grid on it, so the grid seems endless without any line geometry.

in vec2 in_corner;

uniform vec2 u_center;
uniform float u_half_size;
uniform float u_floor;
uniform mat4 u_view_proj;

out vec2 v_xz;

void main() {
    v_xz = u_center + in_corner * u_half_size;
    gl_Position = u_view_proj * vec4(v_xz.x, u_floor, v_xz.y, 1.0);
}
