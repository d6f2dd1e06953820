"""Tait equation of state, artificial compressibility (paper eq. 8; Monaghan 1994).

    p = p0 [ (rho / rho0)^7 - 1 ],   p0 = rho0 c0^2 / 7,

so the sound speed at rest is c0. For a pore-water layer of partial density n rho_f the same
law is applied to the ratio rho_bar / rho_bar_0, which is what eq. (8) writes.
"""
from __future__ import annotations

from numba import njit, prange

GAMMA = 7.0


@njit(cache=True, inline="always")
def tait_pressure(rho, rho0, p0):
    """Pressure of eq. (8); compression positive."""
    r = rho / rho0
    r2 = r * r
    return p0 * (r2 * r2 * r2 * r - 1.0)   # (rho/rho0)^7 by multiplication: pow is slow


@njit(cache=True, inline="always")
def tait_density(p, rho0, p0):
    """Inverse of eq. (8); pressures below -p0 (cavitation) are clamped to a tiny density."""
    ratio = p / p0 + 1.0
    if ratio < 1e-6:
        ratio = 1e-6
    return rho0 * ratio ** (1.0 / GAMMA)


@njit(cache=True, inline="always")
def tait_sound_speed(rho, rho0, c0):
    """c = c0 (rho / rho0)^3, from c^2 = dp/drho."""
    r = rho / rho0
    return c0 * r * r * r


@njit(parallel=True, cache=True)
def pressure_from_density(rho, rho0, p0, c0, kind, water_kind, p, c):
    """p_i = eq. (8) and the sound speed c_i for particles of ``water_kind`` (others untouched)."""
    for i in prange(rho.shape[0]):
        if kind[i] == water_kind:
            p[i] = tait_pressure(rho[i], rho0[i], p0)
            c[i] = tait_sound_speed(rho[i], rho0[i], c0)
