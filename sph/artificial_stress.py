"""Artificial stress against the tensile instability (Monaghan 2000, JCP 159:290;
Gray, Monaghan & Swift 2001, CMAME 190:6641).

Each particle's stress is rotated to its principal axes (closed-form 2D eigen-decomposition,
tan 2theta = 2 s_xy / (s_xx - s_yy)); a principal stress in tension (s' > 0, tension positive)
gives R'_aa = -eps s'_aa / rho^2, a compressive one gives 0; R is rotated back:

    R_xx = c^2 R'_xx + s^2 R'_yy,  R_yy = s^2 R'_xx + c^2 R'_yy,  R_xy = s c (R'_xx - R'_yy).

In the momentum sum the pair term is f_ij^n (R_i + R_j) . grad W_ij with
f_ij = W(r_ij) / W(dp), dp the initial spacing. Gray et al. use eps = 0.3, n = 4.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def principal_2d(sxx, syy, sxy):
    """(s1, s2, cos theta, sin theta) of the in-plane stress (s1 along theta, s2 normal to it)."""
    theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    c = math.cos(theta)
    s = math.sin(theta)
    s1 = c * c * sxx + 2.0 * s * c * sxy + s * s * syy
    s2 = s * s * sxx - 2.0 * s * c * sxy + c * c * syy
    return s1, s2, c, s


@njit(parallel=True, cache=True)
def artificial_stress(sig, rho, kind, layer, eps, R):
    """R (xx, yy, xy) for particles of ``layer`` from their in-plane stress ``sig``; 0 elsewhere."""
    for i in prange(sig.shape[0]):
        R[i, 0] = 0.0
        R[i, 1] = 0.0
        R[i, 2] = 0.0
        if kind[i] != layer or eps == 0.0:
            continue
        s1, s2, c, s = principal_2d(sig[i, 0], sig[i, 1], sig[i, 2])
        ir2 = 1.0 / (rho[i] * rho[i])
        r1 = -eps * s1 * ir2 if s1 > 0.0 else 0.0
        r2 = -eps * s2 * ir2 if s2 > 0.0 else 0.0
        R[i, 0] = c * c * r1 + s * s * r2
        R[i, 1] = s * s * r1 + c * c * r2
        R[i, 2] = s * c * (r1 - r2)


def artificial_stress_numpy(sig, rho, eps):
    """Reference implementation through numpy's eigh (tests)."""
    out = np.zeros((len(sig), 3))
    for i, (sxx, syy, sxy) in enumerate(np.asarray(sig)[:, :3]):
        w, V = np.linalg.eigh(np.array([[sxx, sxy], [sxy, syy]]))
        r = np.where(w > 0, -eps * w / rho[i] ** 2, 0.0)
        Rm = V @ np.diag(r) @ V.T
        out[i] = (Rm[0, 0], Rm[1, 1], Rm[0, 1])
    return out
