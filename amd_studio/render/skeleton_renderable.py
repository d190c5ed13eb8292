"""A skeleton drawn as instanced joint spheres and tapered bones: two draw calls per pose.

GL life in two phases: the constructor makes the buffers and vertex arrays once; `set_pose`
only stores numpy arrays, which `render` uploads when they changed; `release` frees it all.
"""

from __future__ import annotations

import moderngl
import numpy as np

from amd_core.skeleton import JOINT_NAMES

from .geometry import Mesh, open_cylinder, uv_sphere
from .programs import ProgramLibrary, set_uniform, write_matrix

DEFAULT_JOINT_RADIUS = 0.032
# Sphere radii (metres) that suggest the body's volume at a glance: a big head, a broad
# pelvis and chest, small hands and feet.
SMPL22_JOINT_RADII = {
    "pelvis": 0.055, "spine1": 0.045, "spine2": 0.045, "spine3": 0.05, "neck": 0.035,
    "head": 0.09, "l_hip": 0.04, "r_hip": 0.04, "l_collar": 0.035, "r_collar": 0.035,
    "l_wrist": 0.028, "r_wrist": 0.028, "l_foot": 0.028, "r_foot": 0.028,
}  # fmt: skip
BONE_TO_JOINT_RADIUS = 0.6
# Left limbs lighter, right limbs darker: who lifts which foot must read without labels.
LEFT_SHADE, RIGHT_SHADE = 1.15, 0.78


def joint_radii(names: tuple[str, ...]) -> np.ndarray:
    return np.array([SMPL22_JOINT_RADII.get(n, DEFAULT_JOINT_RADIUS) for n in names], np.float32)


def side_shades(names: tuple[str, ...]) -> np.ndarray:
    """Brightness factor per joint by body side, from the `l_` / `r_` name prefixes."""
    return np.array(
        [LEFT_SHADE if n.startswith("l_") else RIGHT_SHADE if n.startswith("r_") else 1.0 for n in names],
        dtype=np.float32,
    )


class SkeletonRenderable:
    """Joints and bones of one skeleton; `parents[j]` is joint j's parent, -1 for the root."""

    def __init__(
        self,
        ctx: moderngl.Context,
        programs: ProgramLibrary,
        parents: tuple[int, ...],
        names: tuple[str, ...] | None = None,
        sphere: Mesh | None = None,
        tube: Mesh | None = None,
    ):
        self._ctx = ctx
        parents_array = np.asarray(parents)
        self._children = np.flatnonzero(parents_array >= 0)
        self._bone_parents = parents_array[self._children]
        if names is None:
            names = JOINT_NAMES if len(parents) == len(JOINT_NAMES) else ("",) * len(parents)
        self.joint_radii = joint_radii(names)
        self.side_shades = side_shades(names)
        self._bone_radii = np.stack(
            [self.joint_radii[self._bone_parents], self.joint_radii[self._children]], axis=1
        ) * BONE_TO_JOINT_RADIUS
        self.joint_count, self.bone_count = len(parents), len(self._children)

        sphere = sphere or uv_sphere()
        tube = tube or open_cylinder()
        self._joint_program = programs.get("skeleton_joint", "skeleton")
        self._bone_program = programs.get("skeleton_bone", "skeleton")
        self._gl: list = []  # every GL object this renderable owns, for release()
        sphere_vbo = self._own(ctx.buffer(sphere.vertices.tobytes()))
        sphere_ibo = self._own(ctx.buffer(sphere.indices.tobytes()))
        tube_vbo = self._own(ctx.buffer(tube.vertices.tobytes()))
        tube_ibo = self._own(ctx.buffer(tube.indices.tobytes()))
        self._joint_instances = self._own(ctx.buffer(reserve=self.joint_count * 7 * 4, dynamic=True))
        self._bone_instances = self._own(ctx.buffer(reserve=self.bone_count * 11 * 4, dynamic=True))
        self._joint_vao = self._own(
            ctx.vertex_array(
                self._joint_program,
                [
                    (sphere_vbo, "3f 3f", "in_position", "in_normal"),
                    (self._joint_instances, "3f 1f 3f/i", "in_center", "in_radius", "in_color"),
                ],
                sphere_ibo,
                index_element_size=4,
            )
        )
        self._bone_vao = self._own(
            ctx.vertex_array(
                self._bone_program,
                [
                    (tube_vbo, "3f 3f", "in_position", "in_normal"),
                    (
                        self._bone_instances,
                        "3f 3f 2f 3f/i",
                        "in_start", "in_end", "in_radii", "in_color",
                    ),
                ],
                tube_ibo,
                index_element_size=4,
            )
        )
        self._joint_data = np.zeros((self.joint_count, 7), np.float32)
        self._bone_data = np.zeros((self.bone_count, 11), np.float32)
        self._dirty = False
        self._has_pose = False

    def _own(self, gl_object):
        self._gl.append(gl_object)
        return gl_object

    def set_pose(
        self, positions: np.ndarray, joint_colours: np.ndarray, bone_colours: np.ndarray
    ) -> None:
        """Positions (J, 3), colours (J, 3) and (B, 3) with B = bones in parent order."""
        self._joint_data[:, 0:3] = positions
        self._joint_data[:, 3] = self.joint_radii
        self._joint_data[:, 4:7] = joint_colours
        self._bone_data[:, 0:3] = positions[self._bone_parents]
        self._bone_data[:, 3:6] = positions[self._children]
        self._bone_data[:, 6:8] = self._bone_radii
        self._bone_data[:, 8:11] = bone_colours
        self._dirty = True
        self._has_pose = True

    def clear_pose(self) -> None:
        self._has_pose = False

    @property
    def has_pose(self) -> bool:
        return self._has_pose

    def bone_colour_shades(self) -> np.ndarray:
        """Side shade of each bone (the child joint's side), (B,)."""
        return self.side_shades[self._children]

    def bone_segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Current bones as (starts (B, 3), ends (B, 3), radii (B,)) for the shadow pass."""
        return self._bone_data[:, 0:3], self._bone_data[:, 3:6], self._bone_radii.max(axis=1)

    def render(
        self,
        view_proj: np.ndarray,
        eye: np.ndarray,
        light_dir: np.ndarray,
        alpha: float = 1.0,
        rim: float = 0.0,
    ) -> None:
        if not self._has_pose:
            return
        if self._dirty:
            self._joint_instances.write(self._joint_data.tobytes())
            self._bone_instances.write(self._bone_data.tobytes())
            self._dirty = False
        for program in (self._joint_program, self._bone_program):
            write_matrix(program, "u_view_proj", view_proj)
            set_uniform(program, "u_eye", np.asarray(eye, np.float32))
            set_uniform(program, "u_light_dir", np.asarray(light_dir, np.float32))
            set_uniform(program, "u_alpha", float(alpha))
            set_uniform(program, "u_rim", float(rim))
        self._joint_vao.render(moderngl.TRIANGLES, instances=self.joint_count)
        self._bone_vao.render(moderngl.TRIANGLES, instances=self.bone_count)

    def release(self) -> None:
        for gl_object in reversed(self._gl):
            gl_object.release()
        self._gl.clear()
