#version 330 core
// Premultiplied colour, blended with (1, 1 - alpha) over what the scene drew.

in vec2 v_uv;

uniform sampler2D u_image;

out vec4 f_color;

void main() {
    f_color = texture(u_image, v_uv);
}
