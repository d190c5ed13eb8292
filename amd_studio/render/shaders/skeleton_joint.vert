#version 330 core
// One sphere per joint: the unit sphere scaled by the joint's radius and moved to its centre.

in vec3 in_position;
in vec3 in_normal;
in vec3 in_center;
in float in_radius;
in vec3 in_color;

uniform mat4 u_view_proj;

out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;

void main() {
    vec3 world = in_center + in_position * in_radius;
    v_world = world;
    v_normal = in_normal;
    v_color = in_color;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
