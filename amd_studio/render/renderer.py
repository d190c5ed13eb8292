"""The viewport's scene on any moderngl context: the skeleton, its shadow, the floor grid, the
stage with its marks and paths, the root path, foot contacts, onion-skin ghosts of the poses
around the playhead, and the translucent preview skeleton shown while a segment denoises.

Two-phase GL life (as aitviewer's renderables): the constructor makes every GL object on the
given context; `set_motion` / `set_preview` only store checked numpy arrays, which `draw`
uploads when they changed; `release` frees every GL object. Qt-free: the viewport wraps its GL
window's context with `moderngl.create_context()`, tests and the command line use a headless
EGL one.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from amd_core.errors import AmdError, InvalidInputError
from amd_core.skeleton import FOOT_JOINTS, JOINT_NAMES, PARENTS

from .camera import OrbitCamera
from .contact_rings import ContactRingsRenderable
from .display_motion import DisplayMotion
from .ground import GroundRenderable
from .onion_skin import check_onion_settings, ghosts
from .programs import ProgramLibrary
from .root_path import RootPathRenderable
from .shadow import ShadowCaster
from .skeleton_renderable import SkeletonRenderable
from .stage_renderable import StageRenderable, StageScene

LIGHT_DIRECTION = np.array([0.45, 0.85, 0.35]) / np.linalg.norm([0.45, 0.85, 0.35])
NEUTRAL_BONE = np.array([0.72, 0.72, 0.74], np.float32)
SEGMENT_TINT = 0.7  # how much of the segment's colour the bones take
JOINT_COLOUR = np.array([0.93, 0.92, 0.90], np.float32)
CONTACT_COLOUR = np.array([1.0, 0.22, 0.38], np.float32)
PREVIEW_COLOUR = np.array([0.9, 0.94, 1.0], np.float32)
PREVIEW_ALPHA = 0.4
# Colour blended over what is there; the target's alpha stays 1. A Qt widget composes its GL
# framebuffer as premultiplied colour, so a translucent draw that lowered it would make bright
# decals (a white mark) wrap to black in the window.
OVER_KEEPING_ALPHA = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE)


class RendererReleasedError(AmdError, RuntimeError):
    """The renderer's GL objects were freed by `release()`; make a new renderer to draw again."""


@dataclass
class RenderOptions:
    """What the viewport shows; the toggles of its View menu."""

    grid: bool = True
    shadow: bool = True
    root_path: bool = True
    contacts: bool = True
    preview: bool = True
    stage: bool = True  # the stage, its marks and paths, once a scene is set (set_stage_scene)
    onion_skin: bool = False  # ghost poses every `onion_every` frames around the playhead
    onion_every: int = 10
    onion_before: int = 3
    onion_after: int = 3
    floor_height: float = 0.0
    background: tuple[float, float, float] = (0.15, 0.16, 0.18)


class SkeletonRenderer:
    def __init__(
        self,
        ctx: moderngl.Context,
        shader_dir=None,
        parents: tuple[int, ...] = PARENTS,
        options: RenderOptions | None = None,
    ):
        self.ctx = ctx
        self.parents = tuple(int(p) for p in parents)
        self.options = options if options is not None else RenderOptions()
        names = JOINT_NAMES if self.parents == PARENTS else None
        # Foot highlights only mean something on the SMPL-22 skeleton they are defined for.
        self._feet = np.array(FOOT_JOINTS) if self.parents == PARENTS else np.zeros(0, int)
        self._programs = ProgramLibrary(ctx, shader_dir)
        self._parts: list = []  # every renderable, released in reverse order
        try:
            self._skeleton = self._add(SkeletonRenderable(ctx, self._programs, self.parents, names))
            self._preview_skeleton = self._add(SkeletonRenderable(ctx, self._programs, self.parents, names))
            self._ghost_skeleton = self._add(SkeletonRenderable(ctx, self._programs, self.parents, names))
            self._shadow = self._add(
                ShadowCaster(ctx, self._programs, self._skeleton.bone_count, LIGHT_DIRECTION)
            )
            self._ground = self._add(GroundRenderable(ctx, self._programs))
            self._stage = self._add(StageRenderable(ctx, self._programs))
            self._path = self._add(RootPathRenderable(ctx, self._programs))
            self._rings = self._add(
                ContactRingsRenderable(ctx, self._programs, max(len(self._feet), 1), CONTACT_COLOUR)
            )
        except Exception:
            self._release_gl()  # a shader that fails to build must not strand the others
            raise
        self._motion: DisplayMotion | None = None
        self._shown: tuple | None = None  # (motion, frame, contacts shown) of the uploaded pose
        self._preview: DisplayMotion | None = None
        self._preview_start = 0
        self._released = False

    # --- data (no GL calls: safe before the context is current) ------------------------------

    def set_motion(
        self,
        joints: np.ndarray,
        segment_index: np.ndarray | None = None,
        palette: np.ndarray | None = None,
        contacts: np.ndarray | None = None,
    ) -> None:
        """Show a motion: joints (N, J, 3) metres Y up at 20 fps, the segment of each frame
        (N,) indexing palette (S, 3) RGB in 0..1, and foot contacts (N, 4) bool or None to
        detect them from the joints."""
        self._check_alive()
        motion = DisplayMotion.build(
            joints, segment_index, palette, contacts,
            joint_count=len(self.parents), floor_height=self.options.floor_height,
        )  # fmt: skip
        self._motion = motion
        colours = motion.palette[motion.segment_index]
        self._path.set_path(motion.joints[:, 0, [0, 2]], colours)

    def clear_motion(self) -> None:
        self._motion = None
        self._path.clear()
        self._skeleton.clear_pose()

    def set_preview(self, joints: np.ndarray, start_frame: int = 0) -> None:
        """Show the model's current estimate (F, J, 3) as a translucent skeleton; its frame 0
        lines up with frame `start_frame` of the motion's playhead."""
        self._check_alive()
        joints = np.asarray(joints)
        contacts = np.zeros((len(joints), len(FOOT_JOINTS)), bool) if joints.ndim == 3 else None
        self._preview = DisplayMotion.build(
            joints, contacts=contacts, joint_count=len(self.parents)
        )
        self._preview_start = int(start_frame)

    def set_stage_scene(self, scene: StageScene | None) -> None:
        """Show the stage, the segments' marks and the selected segment's path (None: nothing)."""
        self._check_alive()
        self._stage.set_scene(scene)

    @property
    def stage_scene(self) -> StageScene | None:
        return self._stage.scene

    def clear_preview(self) -> None:
        self._preview = None
        self._preview_skeleton.clear_pose()

    @property
    def frame_count(self) -> int:
        return 0 if self._motion is None else self._motion.frame_count

    @property
    def has_preview(self) -> bool:
        return self._preview is not None

    def pose_at(self, frame: float) -> np.ndarray | None:
        """The interpolated joints (J, 3) shown at a fractional frame; None without a motion."""
        return None if self._motion is None else self._motion.pose_at(frame)

    def root_position(self, frame: float) -> np.ndarray | None:
        """Where the root is at a fractional frame, for the camera to follow; None if no motion."""
        pose = self.pose_at(frame)
        return None if pose is None else pose[0].astype(np.float64)

    # --- drawing ----------------------------------------------------------------------------

    def draw(
        self,
        frame: float,
        camera: OrbitCamera,
        width: int,
        height: int,
        target: moderngl.Framebuffer | None = None,
        origin: tuple[int, int] = (0, 0),
    ) -> None:
        """Draw the scene at a fractional frame into `target` (default: the context's current
        framebuffer; a Qt widget passes `ctx.detect_framebuffer()`), in the width x height
        rectangle whose lower-left corner is `origin` (a second, inset view draws there)."""
        self._check_alive()
        if int(width) <= 0 or int(height) <= 0:
            raise InvalidInputError(f"viewport must be at least 1x1 pixels, got {width}x{height}")
        width, height = int(width), int(height)
        region = (int(origin[0]), int(origin[1]), width, height)
        target = target if target is not None else self.ctx.fbo
        options = self.options
        floor = float(options.floor_height)
        view_proj = camera.view_projection(width / height)
        eye = camera.eye()

        motion = self._motion
        pose = None
        if motion is not None:
            pose = motion.pose_at(frame)
            # A paused playhead redraws the same pose: skip rebuilding and re-uploading it.
            shown = (motion, float(frame), options.contacts)
            if shown != self._shown:
                contacts = motion.contacts_at(frame) if options.contacts else np.zeros(len(self._feet), bool)
                bone_colours = self._bone_colours(motion.segment_colour_at(frame))
                self._skeleton.set_pose(pose, self._joint_colours(contacts), bone_colours)
                self._shown = shown
        shadow_on = options.shadow and pose is not None
        if shadow_on:
            self._shadow.cast(*self._skeleton.bone_segments(), floor)

        target.use()
        target.viewport = region
        target.depth_mask = True  # a clear with depth writes off would leave old depths
        background = np.asarray(options.background, np.float32)
        target.clear(*background, 1.0, depth=1.0, viewport=region)

        ctx = self.ctx
        # The skeleton goes first: the floor's pixels behind it then fail the depth test
        # before their shader runs, and the floor is the most expensive thing to shade.
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        if pose is not None:
            self._skeleton.render(view_proj, eye, LIGHT_DIRECTION)
        ctx.enable_only(moderngl.DEPTH_TEST)
        self._ground.render(view_proj, camera.target[[0, 2]], floor, background, options.grid)

        # Floor decals blend over the floor without writing depth, so they never hide each other.
        target.depth_mask = False
        if shadow_on:
            self._shadow.receive(view_proj, floor)
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.BLEND)
        ctx.blend_func = OVER_KEEPING_ALPHA
        if options.stage:
            self._stage.render(view_proj, floor)
        if motion is not None and options.root_path:
            self._path.render(view_proj, floor, frame)
        if pose is not None and options.contacts and len(self._feet):
            self._rings.render(view_proj, floor, pose[self._feet], motion.contacts_at(frame))
        target.depth_mask = True

        if motion is not None and options.onion_skin:
            self._draw_ghosts(motion, frame, view_proj, eye, target)
        if self._preview is not None and options.preview:
            self._draw_preview(frame, view_proj, eye)
        ctx.enable_only(moderngl.NOTHING)

    def _draw_preview(self, frame: float, view_proj: np.ndarray, eye: np.ndarray) -> None:
        """The translucent skeleton of the model's current estimate, drawn last to blend."""
        pose = self._preview.pose_at(float(frame) - self._preview_start)
        joint_colours = np.broadcast_to(PREVIEW_COLOUR, (len(self.parents), 3))
        bone_colours = np.broadcast_to(PREVIEW_COLOUR, (self._preview_skeleton.bone_count, 3))
        self._preview_skeleton.set_pose(pose, joint_colours, bone_colours)
        self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        self.ctx.blend_func = OVER_KEEPING_ALPHA
        self._preview_skeleton.render(view_proj, eye, LIGHT_DIRECTION, alpha=PREVIEW_ALPHA, rim=0.8)

    def _draw_ghosts(self, motion: DisplayMotion, frame: float, view_proj: np.ndarray, eye: np.ndarray,
                     target: moderngl.Framebuffer) -> None:
        """Translucent poses every N frames around the playhead, after the opaque scene so they
        blend over it; they write no depth, so no ghost hides another."""
        options = self.options
        check_onion_settings(options.onion_every, options.onion_before, options.onion_after)
        around = ghosts(frame, motion.frame_count, options.onion_every, options.onion_before, options.onion_after)
        if not around:
            return
        self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        self.ctx.blend_func = OVER_KEEPING_ALPHA
        target.depth_mask = False
        joint_count, bone_count = len(self.parents), self._ghost_skeleton.bone_count
        for ghost in around:
            self._ghost_skeleton.set_pose(
                motion.pose_at(ghost.frame),
                np.broadcast_to(ghost.colour, (joint_count, 3)),
                np.broadcast_to(ghost.colour, (bone_count, 3)),
            )
            self._ghost_skeleton.render(view_proj, eye, LIGHT_DIRECTION, alpha=ghost.alpha, rim=0.5)
        target.depth_mask = True

    def _joint_colours(self, contacts: np.ndarray) -> np.ndarray:
        colours = np.tile(JOINT_COLOUR, (len(self.parents), 1))
        if len(self._feet):
            colours[self._feet[contacts]] = CONTACT_COLOUR
        return colours

    def _bone_colours(self, segment_colour: np.ndarray) -> np.ndarray:
        base = (1.0 - SEGMENT_TINT) * NEUTRAL_BONE + SEGMENT_TINT * segment_colour
        shades = self._skeleton.bone_colour_shades()[:, None]
        return np.clip(base[None, :] * shades, 0.0, 1.0)

    # --- lifetime ---------------------------------------------------------------------------

    def _add(self, part):
        self._parts.append(part)
        return part

    def release(self) -> None:
        """Free every GL object (the context must be current); safe to call twice."""
        if self._released:
            return
        self._release_gl()
        self._motion = self._preview = None
        self._released = True

    def _release_gl(self) -> None:
        for part in reversed(self._parts):
            part.release()
        self._parts.clear()
        self._programs.release()

    def _check_alive(self) -> None:
        if self._released:
            raise RendererReleasedError("this renderer was released; create a new SkeletonRenderer")
