#version 330 core
// An image laid over the target at a rectangle of whole pixels (measured from the top left,
// as the image's own rows are), so its text stays sharp.

in vec2 in_corner;  // -1..1

uniform vec4 u_rect;    // x, y from the top, width, height: pixels of the target
uniform vec2 u_target;  // the target's width and height in pixels

out vec2 v_uv;

void main() {
    vec2 corner = in_corner * 0.5 + 0.5;  // 0..1, y down: texture row 0 (the top row) at the top
    v_uv = corner;
    vec2 pixel = u_rect.xy + corner * u_rect.zw;
    gl_Position = vec4(pixel.x / u_target.x * 2.0 - 1.0, 1.0 - pixel.y / u_target.y * 2.0, 0.0, 1.0);
}
