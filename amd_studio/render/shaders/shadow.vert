#version 330 core
// Pass into the shadow texture, looking down on the floor: one rectangle per bone covering
// its footprint, projected along the light (a shear: x/z move by u_shear per metre of height)
// and widened by a blur that grows with the bone's height (higher bones: softer, fainter).

in vec2 in_corner;
in vec3 in_start;
in vec3 in_end;
in float in_radius;

uniform vec2 u_center;
uniform float u_half_size;
uniform float u_floor;
uniform vec2 u_shear;

out vec2 v_xz;
flat out vec2 v_a;
flat out vec2 v_b;
flat out float v_radius;
flat out float v_blur;
flat out float v_strength;

void main() {
    vec2 a = in_start.xz + u_shear * (in_start.y - u_floor);
    vec2 b = in_end.xz + u_shear * (in_end.y - u_floor);
    float height = max(0.5 * (in_start.y + in_end.y) - u_floor, 0.0);
    float blur = 0.03 + 0.12 * height;
    vec2 along = b - a;
    float len = length(along);
    vec2 t = len > 1e-5 ? along / len : vec2(1.0, 0.0);
    vec2 n = vec2(-t.y, t.x);
    float margin = in_radius + blur;
    vec2 xz = (in_corner.x < 0.0 ? a - t * margin : b + t * margin) + n * (in_corner.y * margin);
    v_xz = xz;
    v_a = a;
    v_b = b;
    v_radius = in_radius;
    v_blur = blur;
    v_strength = 0.7 * clamp(1.0 - height / 3.0, 0.0, 1.0);
    gl_Position = vec4((xz - u_center) / u_half_size, 0.0, 1.0);
}
