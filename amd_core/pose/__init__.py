"""One rigid pose per frame: what the viewport draws and what every exporter writes.

  rigid_motion   RigidMotion: a skeleton (names, parents, fixed rest offsets) with local
                 rotations per frame and the root's path; its joints come from forward kinematics
  solve          generated joints -> a RigidMotion on the target skeleton's bone lengths
  foot_lock      contacts (model channels confirmed by height and speed), feet pinned by IK
  pipeline       posed_motion: the solve and the foot lock together, the one motion to show
  metrics        toe sliding on contact frames, jerk, bone-length spread
"""

from amd_core.pose.rigid_motion import RigidMotion

__all__ = ["RigidMotion"]
