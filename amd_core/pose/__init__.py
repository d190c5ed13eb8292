"""One rigid pose per frame: what the viewport draws and what every exporter writes.

  rigid_motion   RigidMotion: a skeleton (names, parents, fixed rest offsets) with local
                 rotations per frame and the root's path; its joints come from forward kinematics
"""

from amd_core.pose.rigid_motion import RigidMotion

__all__ = ["RigidMotion"]
