#version 330 core
// A disc on the floor around the point the camera looks at; the fragment shader draws the
// grid on it, so the grid seems endless without any line geometry. The fade into the
// background is worked out here, per vertex of the disc's rings, not per pixel.

in vec2 in_offset;

uniform vec2 u_center;
uniform float u_floor;
uniform vec2 u_fade_range;   // metres from the centre: full floor -> background
uniform vec2 u_minor_range;  // metres from the centre: fine lines -> none (they would alias)
uniform mat4 u_view_proj;

out vec2 v_xz;
out float v_fade;
out float v_minor;

void main() {
    float r = length(in_offset);
    v_xz = u_center + in_offset;
    v_fade = smoothstep(u_fade_range.x, u_fade_range.y, r);
    v_minor = 1.0 - smoothstep(u_minor_range.x, u_minor_range.y, r);
    gl_Position = u_view_proj * vec4(v_xz.x, u_floor, v_xz.y, 1.0);
}
