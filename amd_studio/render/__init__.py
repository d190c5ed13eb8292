"""The viewport's renderer: moderngl, Qt-free, on the viewport's Qt GL context or a headless one.

- `renderer.SkeletonRenderer(ctx, shader_dir)`: `set_motion`, `set_preview`, `draw`, `release`.
- `camera.OrbitCamera`: orbit, pan, zoom, follow, reset; view and projection matrices.
- `headless`: EGL context, offscreen framebuffer, `render_image` and `render_to_png`.
- `camera_presets`: front, side and top views that frame the character.
- `onion_skin`: the ghost poses around the playhead (`RenderOptions.onion_skin`).
- `turntable`: MP4 / GIF recordings with the camera orbiting while the motion plays.
"""
