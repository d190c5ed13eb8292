"""Keeping moderngl's idea of the bound framebuffer valid while framebuffers come and go."""

from __future__ import annotations

import moderngl


def unbind_before_release(ctx: moderngl.Context, *framebuffers: moderngl.Framebuffer) -> None:
    """Bind the default framebuffer if one of `framebuffers` is bound.

    moderngl rebinds the current framebuffer after creating a new one; if that framebuffer
    was released, the rebind fails with GL_INVALID_OPERATION.
    """
    if any(ctx.fbo is framebuffer for framebuffer in framebuffers):
        default = ctx.detect_framebuffer(0)
        default.use()
        default.release()  # deleting framebuffer 0 is a no-op; this only drops the wrapper
