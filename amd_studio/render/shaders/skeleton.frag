#version 330 core
// Shading shared by bones and joints: a key light, a sky/floor hemisphere for the shadow
// side, a soft highlight, and a rim glow that makes the translucent preview skeleton read.

in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;

uniform vec3 u_eye;
uniform vec3 u_light_dir;  // unit vector towards the light
uniform float u_alpha;
uniform float u_rim;

out vec4 f_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 to_eye = normalize(u_eye - v_world);
    float diffuse = max(dot(n, u_light_dir), 0.0);
    vec3 ambient = mix(vec3(0.20, 0.19, 0.18), vec3(0.42, 0.44, 0.48), 0.5 + 0.5 * n.y);
    vec3 halfway = normalize(u_light_dir + to_eye);
    float highlight = 0.22 * pow(max(dot(n, halfway), 0.0), 32.0);
    float rim = pow(1.0 - max(dot(n, to_eye), 0.0), 2.0);
    vec3 color = v_color * (ambient + 0.72 * diffuse) + highlight + u_rim * rim * v_color;
    f_color = vec4(min(color, vec3(1.0)), u_alpha);
}
