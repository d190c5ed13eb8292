"""Exporters: every one writes the same rigid pose, retargeted onto a skeleton profile.

  exporter   export_motion: SMPL-22 joints -> RigidMotion -> rig -> .bvh / .glb / .fbx / .npy
  bvh        any RigidMotion as BVH (the rig's rest pose, chosen units and frame rate)
  gltf       any RigidMotion as glTF 2.0 binary: a skin, a bone mesh and one animation
  fbx        FBX through Blender's exporter, when Blender is installed
"""

from amd_core.export.exporter import FORMATS, ExportResult, export_motion, foot_lock_available, rigid_motion_from_joints

__all__ = ["FORMATS", "ExportResult", "export_motion", "foot_lock_available", "rigid_motion_from_joints"]
