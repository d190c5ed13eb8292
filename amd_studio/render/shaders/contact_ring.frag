#version 330 core

in vec2 v_local;
flat in float v_active;

uniform vec3 u_color;

out vec4 f_color;

void main() {
    float d = length(v_local);
    float edge = fwidth(d);
    float ring = smoothstep(0.62 - edge, 0.62 + edge, d) * (1.0 - smoothstep(1.0 - 2.0 * edge, 1.0, d));
    float alpha = ring * v_active;
    if (alpha < 0.01) {
        discard;
    }
    f_color = vec4(u_color, 0.9 * alpha);
}
