#version 330 core
// A ring on the floor under each foot joint; the fragment shader hides the ones not in contact.

in vec2 in_corner;
in vec3 in_foot;  // x, z, 1 when in contact else 0

uniform mat4 u_view_proj;
uniform float u_floor;
uniform float u_radius;

out vec2 v_local;
flat out float v_active;

void main() {
    v_local = in_corner;
    v_active = in_foot.z;
    vec2 xz = in_foot.xy + in_corner * u_radius;
    gl_Position = u_view_proj * vec4(xz.x, u_floor + 0.005, xz.y, 1.0);
}
