"""Skeleton profiles shared by import and export: which rig a file's joints come from, how they
map onto SMPL-22, and how a motion is retargeted onto a rig's own skeleton and rest pose.

  naming     a joint name's side and body part, whatever rig spelled it
  profiles   SMPL-22, Bandai-Namco, CMU, Mixamo, Rokoko and Unreal mannequin: joints, hierarchy,
             rest pose (metres, Y up, facing +Z) and the SMPL joint that drives each joint
  matching   any humanoid skeleton onto SMPL-22 by names and hierarchy (a clear error naming
             the SMPL joints it could not find)
  retarget   a RigidMotion on SMPL-22 onto a profile, with rest-pose corrections per joint
"""

from amd_core.skeleton_profiles.matching import (
    SkeletonDescription,
    SkeletonMappingError,
    SmplMapping,
    map_onto_smpl,
)
from amd_core.skeleton_profiles.profiles import RIGS, SkeletonProfile, get_profile, recognise
from amd_core.skeleton_profiles.retarget import retarget

__all__ = [
    "RIGS", "SkeletonDescription", "SkeletonMappingError", "SkeletonProfile", "SmplMapping", "get_profile",
    "map_onto_smpl", "recognise", "retarget",
]
