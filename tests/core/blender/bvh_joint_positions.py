"""Run inside Blender: import a .bvh with Blender's own importer, write its joints' world positions.

    blender -b --factory-startup --python bvh_joint_positions.py -- IN.bvh OUT.npy

OUT.npy holds (frames, joints, 3) in the BVH's frame (Y up, the file's units as Blender's
metres), joints in the order the file lists them, one row per frame of the scene the importer
set up; OUT.json beside it the scene's frame rate and frame range.
"""

import builtins
import json
import sys

# Debian's Blender 3.4 opens BVH files with mode "rU", which Python 3.11 no longer accepts;
# the "U" (universal newlines) is what text mode does anyway.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402
import numpy as np  # noqa: E402

bvh, output = sys.argv[sys.argv.index("--") + 1:][:2]
scene = bpy.context.scene
for thing in list(bpy.data.objects):
    bpy.data.objects.remove(thing, do_unlink=True)
bpy.ops.import_anim.bvh(filepath=bvh, global_scale=1.0, frame_start=1, use_fps_scale=False,
                        update_scene_fps=True, update_scene_duration=True, rotate_mode="NATIVE",
                        axis_forward="-Z", axis_up="Y")
armature = next(o for o in scene.objects if o.type == "ARMATURE")
names = []
with _open(bvh) as handle:
    for line in handle:
        words = line.split()
        if words and words[0] in ("ROOT", "JOINT"):
            names.append(words[1])
        elif words and words[0] == "MOTION":
            break
frames = []
for frame in range(scene.frame_start, scene.frame_end + 1):
    scene.frame_set(frame)
    points = [armature.matrix_world @ armature.pose.bones[name].head for name in names]
    frames.append([(p.x, p.z, -p.y) for p in points])  # Blender's Z up back to the file's Y up
np.save(output, np.asarray(frames, dtype=np.float64))
with _open(output[: -len(".npy")] + ".json", "w") as handle:
    json.dump({"names": names, "fps": scene.render.fps / scene.render.fps_base,
               "frame_start": scene.frame_start, "frame_end": scene.frame_end}, handle)
print(f"wrote {len(frames)} frames of {len(names)} joints from {armature.name}")
