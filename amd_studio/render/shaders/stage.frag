#version 330 core

in vec4 v_color;

out vec4 f_color;

void main() {
    f_color = v_color;
}
