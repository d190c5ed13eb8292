#version 330 core
// Travelled part bright, the part still to come faint, so the playhead's place reads at a glance.

in float v_frame;
in vec3 v_color;

uniform float u_frame;

out vec4 f_color;

void main() {
    bool travelled = v_frame <= u_frame;
    f_color = travelled ? vec4(v_color, 0.95) : vec4(v_color * 0.8, 0.35);
}
