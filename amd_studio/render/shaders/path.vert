#version 330 core
// The root's path as a flat ribbon just above the floor, coloured by segment.

in vec3 in_strip;  // x, z, frame index
in vec3 in_color;

uniform mat4 u_view_proj;
uniform float u_floor;

out float v_frame;
out vec3 v_color;

void main() {
    v_frame = in_strip.z;
    v_color = in_color;
    gl_Position = u_view_proj * vec4(in_strip.x, u_floor + 0.003, in_strip.y, 1.0);
}
