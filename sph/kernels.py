"""Cubic spline kernel, value and gradient, 2D and 3D (paper eq. 18; Monaghan & Lattanzio 1985).

    s = r/h,  W = a_d (2/3 - s^2 + s^3/2)   for 0 <= s < 1
              W = a_d (2 - s)^3 / 6          for 1 <= s < 2,  0 beyond,
    a_d = 15 / (7 pi h^2) in 2D,  3 / (2 pi h^3) in 3D.   Support radius 2h.

The gradient with respect to x_i of W(|x_i - x_j|) is ``x_ij / r * dW/dr``; it is exactly
zero at r = 0 and at r >= 2h, so pairs beyond the support contribute exactly nothing.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

SUPPORT = 2.0  # support radius in units of h


@njit(cache=True, inline="always")
def kernel_factor(h, dim):
    """Normalisation a_d of eq. (18)."""
    if dim == 2:
        return 15.0 / (7.0 * math.pi * h * h)
    return 3.0 / (2.0 * math.pi * h * h * h)


@njit(cache=True, inline="always")
def w_value(r, h, ad):
    """W(r) of eq. (18) for a precomputed normalisation ``ad``."""
    s = r / h
    if s < 1.0:
        return ad * (2.0 / 3.0 - s * s + 0.5 * s * s * s)
    if s < 2.0:
        t = 2.0 - s
        return ad * t * t * t / 6.0
    return 0.0


@njit(cache=True, inline="always")
def w_derivative(r, h, ad):
    """dW/dr of eq. (18) (negative inside the support)."""
    s = r / h
    if s < 1.0:
        return ad / h * (-2.0 * s + 1.5 * s * s)
    if s < 2.0:
        t = 2.0 - s
        return -ad / h * 0.5 * t * t
    return 0.0


@njit(cache=True, inline="always")
def grad_factor(r, h, ad):
    """F(r) = (dW/dr) / r, so that grad_i W_ij = F(r) x_ij (zero at r = 0)."""
    if r <= 0.0:
        return 0.0
    return w_derivative(r, h, ad) / r


def kernel(r, h, dim):
    """Vectorised W(r) for arrays (tests, plots and set-up; not the hot path)."""
    r = np.asarray(r, dtype=np.float64)
    ad = kernel_factor(float(h), int(dim))
    return np.vectorize(lambda q: w_value(q, h, ad))(r)


def kernel_gradient(xij, h):
    """grad_i W for displacement vectors ``xij`` of shape (..., dim)."""
    xij = np.asarray(xij, dtype=np.float64)
    dim = xij.shape[-1]
    ad = kernel_factor(float(h), int(dim))
    r = np.linalg.norm(xij, axis=-1)
    f = np.vectorize(lambda q: grad_factor(q, h, ad))(r)
    return xij * f[..., None]
