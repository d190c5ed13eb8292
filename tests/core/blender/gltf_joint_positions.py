"""Run inside Blender: import a .glb with Blender's glTF importer, write its joints' world positions.

    blender -b --factory-startup --python gltf_joint_positions.py -- IN.glb FPS OUT.npy

OUT.npy holds (frames, joints, 3) in glTF's frame (Y up, metres), joints in the order of the
glTF skin's joints (bone names are the node names), frames at FPS from the animation's start.
"""

import sys

import json

import bpy
import numpy as np

# Debian's Blender 3.4 ships a glTF importer that still uses np.bool, which its NumPy 1.24 no
# longer has; Blender's own builds bundle an older NumPy. Give the importer the alias back.
if not hasattr(np, "bool"):
    np.bool = bool

glb, fps, output = sys.argv[sys.argv.index("--") + 1:][:3]
fps = float(fps)
scene = bpy.context.scene
for thing in list(bpy.data.objects):
    bpy.data.objects.remove(thing, do_unlink=True)
scene.render.fps = int(round(fps))
scene.render.fps_base = scene.render.fps / fps
bpy.ops.import_scene.gltf(filepath=glb)
armature = next(o for o in scene.objects if o.type == "ARMATURE")
names = json.loads(open(glb + ".names.json").read())
action = armature.animation_data.action
start, end = (int(round(v)) for v in action.frame_range)
frames = []
for frame in range(start, end + 1):
    scene.frame_set(frame)
    points = [armature.matrix_world @ armature.pose.bones[name].head for name in names]
    frames.append([(p.x, p.z, -p.y) for p in points])  # Blender's Z up back to glTF's Y up
np.save(output, np.asarray(frames, dtype=np.float64))
print(f"wrote {len(frames)} frames from frame {start} of {armature.name}")
