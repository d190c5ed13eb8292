"""Run inside Blender by `amd_core.export.fbx`: import a .glb, export it as FBX.

    blender -b --factory-startup --python blender_fbx.py -- IN.glb OUT.fbx FPS
"""

import sys


def main() -> None:
    """Import the .glb named on Blender's command line after '--' and export it as FBX."""
    import bpy  # only inside Blender: importing this module elsewhere does nothing
    import numpy as np

    # Debian's Blender 3.4 ships a glTF importer that still uses np.bool, which its NumPy 1.24 no
    # longer has; Blender's own builds bundle an older NumPy. Give the importer the alias back.
    if not hasattr(np, "bool"):
        np.bool = bool

    source, target, fps = sys.argv[sys.argv.index("--") + 1:][:3]
    scene = bpy.context.scene
    for thing in list(bpy.data.objects):
        bpy.data.objects.remove(thing, do_unlink=True)
    scene.render.fps = int(round(float(fps)))
    scene.render.fps_base = scene.render.fps / float(fps)
    bpy.ops.import_scene.gltf(filepath=source)
    armature = next(o for o in scene.objects if o.type == "ARMATURE")
    action = armature.animation_data.action
    scene.frame_start, scene.frame_end = (int(round(v)) for v in action.frame_range)
    bpy.ops.export_scene.fbx(filepath=target, add_leaf_bones=False, bake_anim=True, bake_anim_use_all_actions=False,
                             bake_anim_use_nla_strips=False, object_types={"ARMATURE", "MESH"})


if __name__ == "__main__":
    main()
