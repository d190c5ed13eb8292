#version 330 core
// Darkness of one bone's footprint: full inside its radius, falling off over the blur.
// Bones are combined with MAX blending so overlaps do not double the darkness.

in vec2 v_xz;
flat in vec2 v_a;
flat in vec2 v_b;
flat in float v_radius;
flat in float v_blur;
flat in float v_strength;

out vec4 f_shadow;

void main() {
    vec2 pa = v_xz - v_a;
    vec2 ba = v_b - v_a;
    float h = clamp(dot(pa, ba) / max(dot(ba, ba), 1e-10), 0.0, 1.0);
    float d = length(pa - ba * h);
    float darkness = v_strength * (1.0 - smoothstep(v_radius - v_blur, v_radius + v_blur, d));
    f_shadow = vec4(darkness, 0.0, 0.0, 1.0);
}
