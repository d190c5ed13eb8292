"""Write a RigidMotion as glTF 2.0 binary (.glb): the skeleton as a skin, with its animation.

Every joint is a node (rest translation: its offset; rest rotation: none), the skin lists them
with their inverse bind matrices, and one animation moves them: a rotation channel per joint
and a translation channel for the root, one key per frame, linear. A small mesh of one
octahedral "bone" per bone, skinned to the bone's joint, makes the skeleton visible in viewers
that draw only meshes. glTF is Y up, metres, the model facing +Z: the motion's own frame, so
nothing is converted. Blender's glTF importer makes an animated armature of it; so do
three.js, Unity's glTFast and Unreal's glTF importer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from amd_core.atomic_files import replace_atomically
from amd_core.bvh.resample import resample_motion
from amd_core.errors import InvalidInputError
from amd_core.pose import RigidMotion

_FLOAT, _UINT16, _UINT32 = 5126, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def write_glb(path: str | Path, motion: RigidMotion, fps: float | None = None, name: str = "motion") -> Path:
    """Write `motion` (resampled to `fps`, default its own) to `path` as .glb, atomically."""
    data = glb_bytes(motion, fps=fps, name=name)
    return replace_atomically(path, lambda temporary: Path(temporary).write_bytes(data))


def glb_bytes(motion: RigidMotion, fps: float | None = None, name: str = "motion") -> bytes:
    import pygltflib as gl

    fps = motion.fps if fps is None else float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidInputError(f"fps must be a positive number of frames per second, got {fps}")
    rotations, root = resample_motion(np.asarray(motion.local_rotations, dtype=np.float64),
                                      np.asarray(motion.root_positions, dtype=np.float64), motion.fps, fps)
    joints = len(motion.names)
    parents = list(motion.parents)
    offsets = np.asarray(motion.offsets, dtype=np.float64)
    rest = np.zeros((joints, 3))
    for joint, parent in enumerate(parents):
        rest[joint] = offsets[joint] + (rest[parent] if parent >= 0 else 0.0)
    roots = [j for j, p in enumerate(parents) if p < 0]

    blob = _Blob()
    times = np.arange(len(rotations), dtype=np.float32) / np.float32(fps)
    inverse_bind = np.tile(np.eye(4, dtype=np.float32), (joints, 1, 1))
    inverse_bind[:, :3, 3] = -rest  # rest rotations are the identity
    bind_accessor = blob.accessor(np.ascontiguousarray(inverse_bind.transpose(0, 2, 1)), "MAT4")  # column major
    time_accessor = blob.accessor(times, "SCALAR", with_bounds=True)

    nodes = []
    for joint in range(joints):
        children = [c for c, p in enumerate(parents) if p == joint]
        translation = (root[0] if parents[joint] < 0 else offsets[joint]).tolist()
        nodes.append(gl.Node(name=motion.names[joint], translation=[float(v) for v in translation],
                             children=children or None))
    positions, joint_ids, indices = _bone_mesh(rest, parents)
    mesh = gl.Mesh(name=f"{name}_bones", primitives=[gl.Primitive(
        attributes=gl.Attributes(
            POSITION=blob.accessor(positions, "VEC3", with_bounds=True, target=_ARRAY_BUFFER),
            JOINTS_0=blob.accessor(joint_ids, "VEC4", target=_ARRAY_BUFFER),
            WEIGHTS_0=blob.accessor(np.tile(np.float32([1, 0, 0, 0]), (len(positions), 1)), "VEC4",
                                    target=_ARRAY_BUFFER)),
        indices=blob.accessor(indices, "SCALAR", target=_ELEMENT_ARRAY_BUFFER))])
    mesh_node = len(nodes)
    nodes.append(gl.Node(name=f"{name}_bones", mesh=0, skin=0))
    armature = len(nodes)
    nodes.append(gl.Node(name=name, children=roots))  # the armature object in Blender

    samplers, channels = [], []
    for joint in range(joints):
        xyzw = np.ascontiguousarray(rotations[:, joint][:, [1, 2, 3, 0]], dtype=np.float32)
        samplers.append(gl.AnimationSampler(input=time_accessor, output=blob.accessor(xyzw, "VEC4"),
                                            interpolation="LINEAR"))
        channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                            target=gl.AnimationChannelTarget(node=joint, path="rotation")))
    for joint in roots:
        samplers.append(gl.AnimationSampler(input=time_accessor, output=blob.accessor(root.astype(np.float32), "VEC3"),
                                            interpolation="LINEAR"))
        channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                            target=gl.AnimationChannelTarget(node=joint, path="translation")))

    document = gl.GLTF2(
        asset=gl.Asset(generator="AMD Studio", version="2.0"),
        scene=0,
        scenes=[gl.Scene(name=name, nodes=[armature, mesh_node])],
        nodes=nodes,
        meshes=[mesh],
        skins=[gl.Skin(name=name, joints=list(range(joints)), inverseBindMatrices=bind_accessor,
                       skeleton=roots[0])],
        animations=[gl.Animation(name=name, samplers=samplers, channels=channels)],
        accessors=blob.accessors,
        bufferViews=blob.views,
        buffers=[gl.Buffer(byteLength=len(blob.data))],
    )
    document.set_binary_blob(bytes(blob.data))
    return b"".join(document.save_to_bytes())


class _Blob:
    """The binary buffer, its views and accessors, each array aligned to 4 bytes."""

    _TYPES = {np.dtype(np.float32): _FLOAT, np.dtype(np.uint16): _UINT16, np.dtype(np.uint32): _UINT32}

    def __init__(self):
        self.data = bytearray()
        self.views = []
        self.accessors = []

    def accessor(self, array: np.ndarray, kind: str, with_bounds: bool = False, target: int | None = None) -> int:
        import pygltflib as gl

        array = np.ascontiguousarray(array)
        while len(self.data) % 4:
            self.data.append(0)
        self.views.append(gl.BufferView(buffer=0, byteOffset=len(self.data), byteLength=array.nbytes, target=target))
        self.data.extend(array.tobytes())
        flat = array.reshape(len(array), -1)
        bounds = {}
        if with_bounds:
            bounds = {"min": [float(v) for v in flat.min(axis=0)], "max": [float(v) for v in flat.max(axis=0)]}
        self.accessors.append(gl.Accessor(bufferView=len(self.views) - 1, componentType=self._TYPES[array.dtype],
                                          count=len(array), type=kind, **bounds))
        return len(self.accessors) - 1


def _bone_mesh(rest: np.ndarray, parents) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An octahedron from each joint to each child (6 vertices, 8 triangles), bound to the joint."""
    positions, joint_ids, indices = [], [], []
    faces = [(0, 2, 3), (0, 3, 4), (0, 4, 5), (0, 5, 2), (1, 3, 2), (1, 4, 3), (1, 5, 4), (1, 2, 5)]
    for child, parent in enumerate(parents):
        if parent < 0:
            continue
        bone = rest[child] - rest[parent]
        length = float(np.linalg.norm(bone))
        if length < 1e-6:
            continue
        axis = bone / length
        helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(axis, helper)
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        waist = rest[parent] + 0.15 * bone
        radius = 0.08 * length
        start = len(positions)
        positions += [rest[parent], rest[child], waist + radius * u, waist + radius * v, waist - radius * u,
                      waist - radius * v]
        joint_ids += [[parent, 0, 0, 0]] * 6
        indices += [start + k for face in faces for k in face]
    index_type = np.uint16 if len(positions) < 65536 else np.uint32
    return (np.asarray(positions, dtype=np.float32), np.asarray(joint_ids, dtype=np.uint16),
            np.asarray(indices, dtype=index_type))
