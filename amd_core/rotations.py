"""Rotation maths on numpy arrays and torch tensors alike (batched over leading axes).

Quaternions are arrays whose last axis is (w, x, y, z), the order HumanML3D uses. The 6D
representation is the first two columns of the rotation matrix, concatenated
([m00, m10, m20, m01, m11, m21]), as HumanML3D's `quaternion_to_cont6d` writes it.

Functions accept numpy arrays or torch tensors and return the same kind. Euler angles and
scipy interop (the numpy side's heavy lifting) are in `to_scipy` / `from_scipy`.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

Array = Any  # np.ndarray | torch.Tensor


def _is_torch(x: Array) -> bool:
    # torch is imported only by callers that use it: a tensor cannot exist before that, and
    # numpy-only users (the renderer, BVH tools) skip its seconds-long import.
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(x, torch.Tensor)


def _torch():
    import torch

    return torch


def _stack(items: list, axis: int, like: Array) -> Array:
    return _torch().stack(items, dim=axis) if _is_torch(like) else np.stack(items, axis=axis)


def _cat(items: list, axis: int, like: Array) -> Array:
    return _torch().cat(items, dim=axis) if _is_torch(like) else np.concatenate(items, axis=axis)


def _cross(a: Array, b: Array) -> Array:
    if _is_torch(a):
        a, b = _torch().broadcast_tensors(a, b)
        return _torch().linalg.cross(a, b, dim=-1)
    return np.cross(a, b, axis=-1)


def _sqrt(x: Array) -> Array:
    return _torch().sqrt(x) if _is_torch(x) else np.sqrt(x)


def identity_quaternion(shape: tuple[int, ...] = ()) -> np.ndarray:
    q = np.zeros(shape + (4,))
    q[..., 0] = 1.0
    return q


def _sum_last(x: Array) -> Array:
    return x.sum(-1, keepdim=True) if _is_torch(x) else x.sum(-1, keepdims=True)


def qnormalize(q: Array) -> Array:
    return q / _sqrt(_sum_last(q * q))


def qmul(a: Array, b: Array) -> Array:
    """Hamilton product a * b (apply b first, then a)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
        a,
    )


def qinv(q: Array) -> Array:
    """Inverse of a unit quaternion (its conjugate)."""
    sign = q.new_tensor([1.0, -1.0, -1.0, -1.0]) if _is_torch(q) else np.array([1.0, -1.0, -1.0, -1.0])
    return q * sign


def qrot(q: Array, v: Array) -> Array:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4); leading axes broadcast."""
    qvec = q[..., 1:]
    uv = _cross(qvec, v)
    uuv = _cross(qvec, uv)
    return v + 2 * (q[..., :1] * uv + uuv)


def qbetween(v0: Array, v1: Array) -> Array:
    """The shortest-arc rotation taking direction v0 to direction v1 (HumanML3D's qbetween)."""
    v = _cross(v0, v1)
    w = _sqrt(_sum_last(v0 * v0) * _sum_last(v1 * v1)) + _sum_last(v0 * v1)
    return qnormalize(_cat([w, v], -1, v))


def qfix(q: np.ndarray) -> np.ndarray:
    """Flip signs along the time axis (axis 0) so consecutive quaternions stay in one hemisphere."""
    result = np.array(q, copy=True)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = (np.cumsum(dots < 0, axis=0) % 2).astype(bool)
    result[1:][flips] *= -1
    return result


def quat_to_matrix(q: Array) -> Array:
    r, i, j, k = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    two_s = 2.0 / (q * q).sum(-1)
    rows = [
        1 - two_s * (j * j + k * k),
        two_s * (i * j - k * r),
        two_s * (i * k + j * r),
        two_s * (i * j + k * r),
        1 - two_s * (i * i + k * k),
        two_s * (j * k - i * r),
        two_s * (i * k - j * r),
        two_s * (j * k + i * r),
        1 - two_s * (i * i + j * j),
    ]
    m = _stack(rows, -1, q)
    return m.reshape(tuple(q.shape[:-1]) + (3, 3))


def matrix_to_6d(m: Array) -> Array:
    return _cat([m[..., :, 0], m[..., :, 1]], -1, m)


def quat_to_6d(q: Array) -> Array:
    return matrix_to_6d(quat_to_matrix(q))


def sixd_to_matrix(d6: Array) -> Array:
    """Gram-Schmidt the two stored columns back into a rotation matrix (columns x, y, z)."""
    a1, a2 = d6[..., 0:3], d6[..., 3:6]
    b1 = a1 / _sqrt(_sum_last(a1 * a1))
    b2 = a2 - _sum_last(b1 * a2) * b1
    b2 = b2 / _sqrt(_sum_last(b2 * b2))
    b3 = _cross(b1, b2)
    return _stack([b1, b2, b3], -1, d6)


def matrix_to_quat(m: Array) -> Array:
    """Rotation matrices (..., 3, 3) to unit quaternions with w >= 0."""
    if _is_torch(m):
        flat = m.detach().cpu().double().numpy()
        q = _matrix_to_quat_np(flat)
        return _torch().from_numpy(q).to(dtype=m.dtype, device=m.device)
    return _matrix_to_quat_np(np.asarray(m, dtype=np.float64))


def _matrix_to_quat_np(m: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    shape = m.shape[:-2]
    xyzw = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat()
    q = xyzw[:, [3, 0, 1, 2]]
    q[q[:, 0] < 0] *= -1
    return q.reshape(shape + (4,))


def sixd_to_quat(d6: Array) -> Array:
    return matrix_to_quat(sixd_to_matrix(d6))


def to_scipy(q: np.ndarray):
    """wxyz quaternions (..., 4) -> a flat scipy Rotation (for Euler angles, Slerp, ...)."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    return Rotation.from_quat(q[:, [1, 2, 3, 0]])


def from_scipy(rotation, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A scipy Rotation -> wxyz quaternions, reshaped to shape + (4,) when given."""
    q = np.atleast_2d(rotation.as_quat())[:, [3, 0, 1, 2]]
    return q.reshape((shape or (q.shape[0],)) + (4,))


def yaw_quaternion(angle: Array) -> Array:
    """Rotation by `angle` radians about +Y."""
    half = angle / 2
    if _is_torch(angle):
        torch = _torch()
        zero = torch.zeros_like(half)
        return torch.stack([torch.cos(half), zero, torch.sin(half), zero], -1)
    half = np.asarray(half, dtype=np.float64)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, np.sin(half), zero], -1)
