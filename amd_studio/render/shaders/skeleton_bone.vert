#version 330 core
// One tapered tube per bone: the unit tube (x/z on the unit circle, y in 0..1) is stretched
// from the parent joint to the child joint, its radius blending from one end to the other.

in vec3 in_position;
in vec3 in_normal;
in vec3 in_start;
in vec3 in_end;
in vec2 in_radii;
in vec3 in_color;

uniform mat4 u_view_proj;

out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;

void main() {
    vec3 axis = in_end - in_start;
    float len = length(axis);
    vec3 dir = len > 1e-6 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 helper = abs(dir.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(helper, dir));
    vec3 w = cross(u, dir);  // (u, dir, w) is right-handed like (x, y, z): winding survives
    float radius = mix(in_radii.x, in_radii.y, in_position.y);
    vec3 world = in_start + axis * in_position.y + (u * in_position.x + w * in_position.z) * radius;
    // A cone's normal leans towards its narrow end by the taper's slope.
    float slope = len > 1e-6 ? (in_radii.x - in_radii.y) / len : 0.0;
    v_normal = normalize(u * in_normal.x + w * in_normal.z + dir * slope);
    v_world = world;
    v_color = in_color;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
