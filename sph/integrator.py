"""Second-order Runge-Kutta (midpoint predictor-corrector) and the CFL limits.

    y_half = y_n + dt/2 f(y_n),   y_{n+1} = y_n + dt f(y_half),   y = (x, v, rho, stress).

Positions move with the velocity of the same stage; wall particles never move. The time step
is the case's own: it is checked, never adapted, so a run is reproducible step by step.
"""
from __future__ import annotations

import math

from numba import njit, prange

from .particles import WALL


class SimulationError(RuntimeError):
    """A run stopped because it became unphysical; the message says at which step and why."""


class CFLViolation(SimulationError):
    pass


@njit(parallel=True, cache=True)
def save_state(x, v, rho, stress, x_n, v_n, rho_n, stress_n):
    for i in prange(x.shape[0]):
        x_n[i] = x[i]
        v_n[i] = v[i]
        rho_n[i] = rho[i]
        stress_n[i] = stress[i]


@njit(parallel=True, cache=True)
def advance(x_n, v_n, rho_n, stress_n, v_stage, dv, drho, dstress, kind, dt, x, v, rho, stress):
    """y = y_n + dt * f(stage): positions with the stage velocity, walls fixed."""
    for i in prange(x.shape[0]):
        if kind[i] == WALL:
            continue
        for a in range(x.shape[1]):
            x[i, a] = x_n[i, a] + dt * v_stage[i, a]
        for a in range(x.shape[1]):
            v[i, a] = v_n[i, a] + dt * dv[i, a]
        rho[i] = rho_n[i] + dt * drho[i]
        for c in range(4):
            stress[i, c] = stress_n[i, c] + dt * dstress[i, c]


@njit(cache=True)
def max_norm(a, kind):
    """Largest |a_i| over non-wall particles (NaN propagates)."""
    best = 0.0
    for i in range(a.shape[0]):
        if kind[i] == WALL:
            continue
        s = 0.0
        for c in range(a.shape[1]):
            s += a[i, c] * a[i, c]
        if not (s <= best):   # catches NaN too
            best = s
    return math.sqrt(best)


@njit(cache=True)
def count_nonfinite(x, v, rho):
    bad = 0
    for i in range(x.shape[0]):
        ok = math.isfinite(rho[i])
        for a in range(x.shape[1]):
            ok = ok and math.isfinite(x[i, a]) and math.isfinite(v[i, a])
        if not ok:
            bad += 1
    return bad


def cfl_limits(h, c_max, v_max, a_max, nu_max, cfg):
    """The three time-step limits (Monaghan 1992; Morris et al. 1997), in seconds."""
    lim = {"acoustic": cfg.cfl_acoustic * h / (c_max + v_max)}
    if nu_max > 0:
        lim["viscous"] = cfg.cfl_viscous * h * h / nu_max
    if a_max > 0:
        lim["force"] = cfg.cfl_force * math.sqrt(h / a_max)
    return lim


def check_cfl(dt, limits, step, where):
    for name, lim in limits.items():
        if not (dt <= lim * (1 + 1e-12)):
            raise CFLViolation(
                f"{where}: time step dt = {dt:.4g} s exceeds the {name} CFL limit {lim:.4g} s at step {step} "
                f"(limits: " + ", ".join(f"{k} {v:.4g} s" for k, v in limits.items()) + ")")
