"""Small-vector helpers for the hot loops: vectors as three scalars (z = 0 in 2D).

Numba keeps scalars in registers, whereas a tiny ``np.empty(dim)`` per particle costs a heap
allocation and a loop it cannot unroll; in the 3D dam break this made the force passes about
twice as slow.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def load3(a, i, dim):
    """Row i of an (N, dim) array as three scalars (z = 0 in 2D)."""
    if dim == 3:
        return a[i, 0], a[i, 1], a[i, 2]
    return a[i, 0], a[i, 1], 0.0


@njit(cache=True, inline="always")
def pair_vector(x, i, j, box, periodic, dim):
    """x_i - x_j with the minimum image on periodic axes, and its squared length."""
    dx = x[i, 0] - x[j, 0]
    dy = x[i, 1] - x[j, 1]
    dz = x[i, 2] - x[j, 2] if dim == 3 else 0.0
    if periodic[0]:
        dx -= box[0] * np.floor(dx / box[0] + 0.5)
    if periodic[1]:
        dy -= box[1] * np.floor(dy / box[1] + 0.5)
    if dim == 3 and periodic[2]:
        dz -= box[2] * np.floor(dz / box[2] + 0.5)
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def matvec(L, i, dim, dx, dy, dz):
    """L_i . d for an (N, dim, dim) array of matrices."""
    if dim == 3:
        return (L[i, 0, 0] * dx + L[i, 0, 1] * dy + L[i, 0, 2] * dz,
                L[i, 1, 0] * dx + L[i, 1, 1] * dy + L[i, 1, 2] * dz,
                L[i, 2, 0] * dx + L[i, 2, 1] * dy + L[i, 2, 2] * dz)
    return L[i, 0, 0] * dx + L[i, 0, 1] * dy, L[i, 1, 0] * dx + L[i, 1, 1] * dy, 0.0
