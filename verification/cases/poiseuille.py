"""Plane Poiseuille flow in 2D (Morris, Fox & Zhu 1997): checks eqs. (9)-(10) and no-slip walls.

Water between fixed plates y = 0 and y = L, periodic in x, driven by a body force F:

    u(y) = F / (2 nu) y (L - y),   u_max = F L^2 / (8 nu)   (steady state).

Morris et al.'s set-up: L = 1 mm, nu = 1e-6 m^2/s, F = 1e-4 m/s^2, u_max = 1.25e-5 m/s. The
slowest transient decays like exp(-pi^2 nu t / L^2), so t = 1.5 s is steady to 1e-6.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from sph.config import SPHConfig
from sph.particles import WALL, WATER, Particles, lattice
from sph.simulation import Simulation


@dataclass
class PoiseuilleResult:
    correction: str
    resolution: int
    max_rel_err: float   # max |u_sph - u| / u_max over the particles
    rms_rel_err: float
    wall_s: float
    steps: int


def poiseuille_particles(L, dx, width_cells, rho0, layers=3):
    width = width_cells * dx
    water = lattice([0.0, 0.0], [width, L], dx)
    lower = lattice([0.0, -layers * dx], [width, 0.0], dx)
    upper = lattice([0.0, L], [width, L + layers * dx], dx)
    walls = np.vstack([lower, upper])
    normal = np.vstack([np.tile([0.0, -1.0], (len(lower), 1)), np.tile([0.0, 1.0], (len(upper), 1))])
    x = np.vstack([water, walls])
    kind = np.r_[np.full(len(water), WATER), np.full(len(walls), WALL)].astype(np.int8)
    n = len(x)
    P = Particles(x=x, v=np.zeros_like(x), rho=np.full(n, rho0), m=np.full(n, rho0 * dx * dx), kind=kind,
                  rho0=np.full(n, rho0), normal=np.vstack([np.zeros_like(water), normal]))
    return P, width


def run_poiseuille(resolution=20, correction="both", L=1e-3, nu=1e-6, F=1e-4, t_end=1.5,
                   log=None) -> PoiseuilleResult:
    rho0 = 1000.0
    dx = L / resolution
    P, width = poiseuille_particles(L, dx, 12, rho0)
    umax = F * L * L / (8 * nu)
    c0 = 80 * umax   # Mach 0.0125: density varies by < 2e-4
    h = 1.3 * dx
    dt = 0.1 * h * h / nu
    cfg = SPHConfig(dim=2, dx=dx, dt=dt, domain_lo=(0.0, -4 * dx), domain_hi=(width, L + 4 * dx),
                    periodic=(True, False), c0=c0, rho_water=rho0, viscosity=nu * rho0, gravity=(F, 0.0),
                    alpha=0.0, correction=correction)
    sim = Simulation(P, cfg, log=log or (lambda *_: None))
    steps = int(math.ceil(t_end / dt))
    t0 = time.perf_counter()
    sim.run(steps, progress=log is not None, label=f"poiseuille {correction}")
    wall_s = time.perf_counter() - t0
    P = sim.particles
    f = P.kind == WATER
    y = P.x[f, 1]
    u_exact = F / (2 * nu) * y * (L - y)
    err = (P.v[f, 0] - u_exact) / umax
    return PoiseuilleResult(correction, resolution, float(np.abs(err).max()), float(np.sqrt(np.mean(err ** 2))),
                            wall_s, steps)
