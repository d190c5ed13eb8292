#version 330 core
// Floor colour with anti-aliased grid lines every metre and every 25 cm, faded into the
// background. Kept to a few operations: it covers most of the window on a software rasteriser.

in vec2 v_xz;
in float v_fade;
in float v_minor;

uniform vec3 u_ground_color;
uniform vec3 u_line_color;
uniform vec3 u_background;
uniform float u_grid_on;

out vec4 f_color;

void main() {
    vec3 color = u_ground_color;
    if (u_grid_on > 0.5) {
        vec2 quarters = v_xz * 4.0;
        vec2 width = fwidth(quarters);
        vec2 minor = abs(fract(quarters - 0.5) - 0.5) / width;
        vec2 major = abs(fract(v_xz - 0.5) - 0.5) / (0.25 * 1.3 * width);
        float line = max(0.35 * v_minor * (1.0 - min(min(minor.x, minor.y), 1.0)),
                         1.0 - min(min(major.x, major.y), 1.0));
        color = mix(color, u_line_color, 0.65 * line);
    }
    f_color = vec4(mix(color, u_background, v_fade), 1.0);
}
