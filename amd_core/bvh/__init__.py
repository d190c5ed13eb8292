"""BVH motion files: read any skeleton, write SMPL-22 motions."""

from amd_core.bvh.reader import BvhMotion, read_bvh

__all__ = ["BvhMotion", "read_bvh"]
