#version 330 core
// Multiplied onto the floor (blend ZERO, SRC_COLOR): white leaves it, darkness darkens it.

in vec2 v_uv;

uniform sampler2D u_shadow;

out vec4 f_color;

void main() {
    f_color = vec4(vec3(1.0 - texture(u_shadow, v_uv).r), 1.0);
}
