"""BVH motion files: read any skeleton, write SMPL-22 motions."""

from amd_core.bvh.reader import BvhMotion, read_bvh
from amd_core.bvh.writer import HIERARCHY_ORDER, write_bvh

__all__ = ["BvhMotion", "HIERARCHY_ORDER", "read_bvh", "write_bvh"]
