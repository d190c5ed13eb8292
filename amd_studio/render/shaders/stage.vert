#version 330 core
// The stage layer: flat coloured triangles just above the floor (stage edges, marks, paths).

in vec3 in_vertex;  // x, z, lift above the floor (metres): later layers sit a little higher
in vec4 in_color;

uniform mat4 u_view_proj;
uniform float u_floor;

out vec4 v_color;

void main() {
    v_color = in_color;
    gl_Position = u_view_proj * vec4(in_vertex.x, u_floor + in_vertex.z, in_vertex.y, 1.0);
}
