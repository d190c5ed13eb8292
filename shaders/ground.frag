#version 330 core
// Floor colour, anti-aliased grid lines (1 m and 25 cm), the character's soft shadow read
// from the shadow texture, and a fade into the background with distance.

in vec2 v_xz;

uniform vec3 u_ground_color;
uniform vec3 u_line_color;
uniform vec3 u_background;
uniform vec2 u_fade_center;
uniform vec2 u_fade_range;
uniform float u_grid_on;
uniform float u_shadow_on;
uniform sampler2D u_shadow;
uniform vec2 u_shadow_center;
uniform float u_shadow_half_size;

out vec4 f_color;

float grid_line(vec2 xz, float spacing, float width_pixels) {
    vec2 coord = xz / spacing;
    vec2 pixels = abs(fract(coord - 0.5) - 0.5) / fwidth(coord);
    return 1.0 - min(min(pixels.x, pixels.y) / width_pixels, 1.0);
}

void main() {
    vec3 color = u_ground_color;
    if (u_grid_on > 0.5) {
        float minor = 0.35 * grid_line(v_xz, 0.25, 1.0);
        float major = grid_line(v_xz, 1.0, 1.3);
        color = mix(color, u_line_color, 0.65 * max(minor, major));
    }
    if (u_shadow_on > 0.5) {
        vec2 uv = (v_xz - u_shadow_center) / (2.0 * u_shadow_half_size) + 0.5;
        if (all(greaterThanEqual(uv, vec2(0.0))) && all(lessThanEqual(uv, vec2(1.0)))) {
            color *= 1.0 - texture(u_shadow, uv).r;
        }
    }
    float fade = smoothstep(u_fade_range.x, u_fade_range.y, length(v_xz - u_fade_center));
    f_color = vec4(mix(color, u_background, fade), 1.0);
}
