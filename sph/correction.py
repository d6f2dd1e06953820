"""The normalized correction (paper section 2): Shepard normalisation and gradient correction.

- Shepard normalisation, eq. (20): <f>_i = sum_j V_j f_j W_ij / sum_j V_j W_ij, exact for a
  constant field everywhere (Shepard 1968).
- Kernel gradient correction, the multi-dimensional form of eq. (21) (Randles & Libersky 1996;
  Bonet & Lok 1999; Chen et al. 1999):

      A_i = sum_j V_j grad_i W_ij (x) (x_j - x_i),   L_i = A_i^-1,   grad~ W_ij = L_i grad_i W_ij,

  so that sum_j V_j (f_j - f_i) grad~ W_ij is exact for every linear f, at free surfaces and
  walls too. Where A_i is near singular (det A_i < det_min: isolated particles, a few
  neighbours on a line) L_i falls back to the identity and the fallback is counted.

The switch ``correction`` is one of ``none | shepard | gradient | both`` (``both`` is the
paper's corrected model).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import grad_factor, kernel_factor, w_value
from .neighbours import displacement

CORRECTIONS = ("none", "shepard", "gradient", "both")


def correction_flags(name: str) -> tuple[bool, bool]:
    """(use_shepard, use_gradient) for a correction name; raises on an unknown name."""
    if name not in CORRECTIONS:
        raise ValueError(f"parameter 'correction' must be one of {', '.join(CORRECTIONS)} (got {name!r})")
    return name in ("shepard", "both"), name in ("gradient", "both")


@njit(cache=True, inline="always")
def invert_correction_matrix(A, dim, det_min, L):
    """L = A^-1 for a 2x2 or 3x3 matrix; identity (returns False) if det(A) < det_min."""
    if dim == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        if not (det > det_min):
            L[:, :] = 0.0
            L[0, 0] = 1.0
            L[1, 1] = 1.0
            return False
        L[0, 0] = A[1, 1] / det
        L[0, 1] = -A[0, 1] / det
        L[1, 0] = -A[1, 0] / det
        L[1, 1] = A[0, 0] / det
        return True
    det = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
           - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
           + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
    if not (det > det_min):
        L[:, :] = 0.0
        for a in range(3):
            L[a, a] = 1.0
        return False
    L[0, 0] = (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) / det
    L[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) / det
    L[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) / det
    L[1, 0] = (A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]) / det
    L[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) / det
    L[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) / det
    L[2, 0] = (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]) / det
    L[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) / det
    L[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) / det
    return True


@njit(parallel=True, cache=True)
def correction_matrices(x, m, rho, kind, start, index, h, box, periodic,
                        layer, neighbour_kinds, det_min, L, regular):
    """L_i for every particle of kind ``layer`` from neighbours whose kind is in the mask."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    for i in prange(n):
        if kind[i] != layer:
            continue
        A = np.zeros((dim, dim))
        d = np.empty(dim)
        for p in range(start[i], start[i + 1]):
            j = index[p]
            if not neighbour_kinds[kind[j]]:
                continue
            r = np.sqrt(displacement(x, i, j, box, periodic, d))
            f = grad_factor(r, h, ad) * m[j] / rho[j]
            for a in range(dim):
                for b in range(dim):
                    A[a, b] -= f * d[a] * d[b]   # grad W = f d, (x_j - x_i) = -d
        regular[i] = invert_correction_matrix(A, dim, det_min, L[i])


@njit(parallel=True, cache=True)
def shepard_density(x, m, rho, kind, start, index, h, box, periodic, layer, neighbour_kinds, out):
    """Shepard-filtered density rho_i = sum_j m_j W_ij / sum_j V_j W_ij (eq. 20 on rho)."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    w0 = w_value(0.0, h, ad)
    for i in prange(n):
        if kind[i] != layer:
            out[i] = rho[i]
            continue
        num = m[i] * w0
        den = m[i] / rho[i] * w0
        d = np.empty(dim)
        for p in range(start[i], start[i + 1]):
            j = index[p]
            if not neighbour_kinds[kind[j]]:
                continue
            w = w_value(np.sqrt(displacement(x, i, j, box, periodic, d)), h, ad)
            num += m[j] * w
            den += m[j] / rho[j] * w
        out[i] = num / den


@njit(parallel=True, cache=True)
def sph_gradient(x, vol, f, start, index, h, box, periodic, L, use_correction, out):
    """SPH gradient of a scalar field: sum_j V_j (f_j - f_i) grad~ W_ij (tests and sampling)."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    for i in prange(n):
        g = np.zeros(dim)
        d = np.empty(dim)
        for p in range(start[i], start[i + 1]):
            j = index[p]
            r = np.sqrt(displacement(x, i, j, box, periodic, d))
            c = grad_factor(r, h, ad) * vol[j] * (f[j] - f[i])
            for a in range(dim):
                g[a] += c * d[a]
        if use_correction:
            for a in range(dim):
                s = 0.0
                for b in range(dim):
                    s += L[i, a, b] * g[b]
                out[i, a] = s
        else:
            out[i, :] = g


@njit(parallel=True, cache=True)
def shepard_interpolate(x, vol, f, start, index, h, box, periodic, normalise, out):
    """<f>_i = sum_j V_j f_j W_ij (self included), divided by sum_j V_j W_ij if ``normalise``."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    w0 = w_value(0.0, h, ad)
    for i in prange(n):
        num = vol[i] * f[i] * w0
        den = vol[i] * w0
        d = np.empty(dim)
        for p in range(start[i], start[i + 1]):
            j = index[p]
            w = w_value(np.sqrt(displacement(x, i, j, box, periodic, d)), h, ad)
            num += vol[j] * f[j] * w
            den += vol[j] * w
        out[i] = num / den if normalise else num
