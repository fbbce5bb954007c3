"""Batched rotation matrices about the coordinate axes (complex input allowed)."""

from __future__ import annotations

import numpy as np

__all__ = ["rot_x", "rot_y", "rot_z"]


def _rotation(a: np.ndarray, i: int, j: int, k: int) -> np.ndarray:
    """Rotations by angles ``a (B,)`` about axis ``k``; ``(i, j, k)`` a cyclic permutation."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3), dtype=c.dtype)
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rotation matrices about x for a batch of angles ``(B,) -> (B, 3, 3)``."""
    return _rotation(a, 1, 2, 0)


def rot_y(a: np.ndarray) -> np.ndarray:
    """Rotation matrices about y for a batch of angles ``(B,) -> (B, 3, 3)``."""
    return _rotation(a, 2, 0, 1)


def rot_z(a: np.ndarray) -> np.ndarray:
    """Rotation matrices about z for a batch of angles ``(B,) -> (B, 3, 3)``."""
    return _rotation(a, 0, 1, 2)
