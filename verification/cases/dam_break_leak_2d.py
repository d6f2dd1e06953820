"""2D dam break near the floor: does water stay out of the fixed floor? (~4 s per model at RES 10)

Dam break L = 0.1 m, H = 0.2 m, dx = L/RES, dt = 1e-4 s, 3000 steps, no-slip floor. Reports the
lowest water-particle centre in units of dx every 500 steps (the floor face is z = 0, the wall
layers are at -dx/2, -3dx/2, -5dx/2).

This case found a defect of the gradient-corrected continuity equation next to no-slip walls:
the off-diagonal terms of L_i turned the wall's tangential velocity jump into a spurious
divergence, the thin tongue went into tension and sank through the floor (before the fix, RES 10:
none -0.17, shepard +0.23, gradient -0.53 then a force-CFL stop, both -2.53 dx). Wall
neighbours now enter continuity with the diagonal of L_i only (sph/water.py); measured after
the fix: none -0.17, shepard +0.23, gradient -0.34, both +0.24 dx. tests/test_dam_break.py
runs it.

Usage: python -m verification.cases.dam_break_leak_2d [RES] [none|shepard|gradient|both ...];
env MC = momentum_correction, WS = wall_slip.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np

from sph.config import SPHConfig
from sph.eos import tait_density
from sph.integrator import SimulationError
from sph.particles import WALL, WATER, Particles, lattice
from sph.simulation import Simulation

L, H, LENGTH, RHO0, G = 0.1, 0.2, 0.6, 1000.0, 9.81


def run_tongue(res=10, correction="both", steps=3000, every=500, momentum_correction="compatible",
               wall_slip="no_slip"):
    """Lowest water centre / dx after every ``every`` steps, and "ok" or the stop message."""
    dx = L / res
    t = 3 * dx
    c0 = min(10 * math.sqrt(2 * G * H), 0.25 * 1.3 * dx / 1e-4 - 2 * math.sqrt(2 * G * H))
    water = lattice([0, 0], [L, H], dx)
    pts = lattice([-t, -t], [LENGTH + t, H + 2 * dx], dx)
    keep = (~((pts[:, 0] > 0) & (pts[:, 0] < LENGTH) & (pts[:, 1] > 0))
            & ~((pts[:, 0] > LENGTH) & (pts[:, 1] > 0.5 * H)))
    walls = pts[keep]
    normal = np.where((walls[:, 1] < 0)[:, None], [0.0, -1.0],
                      np.where((walls[:, 0] < 0)[:, None], [-1.0, 0.0], [1.0, 0.0]))
    p0 = RHO0 * c0 ** 2 / 7
    rho_w = np.array([tait_density(RHO0 * G * (H - z), RHO0, p0) for z in water[:, 1]])
    x = np.vstack([water, walls])
    nw, nb = len(water), len(walls)
    P = Particles(x=x, v=np.zeros_like(x), rho=np.r_[rho_w, np.full(nb, RHO0)],
                  m=np.full(nw + nb, RHO0 * dx * dx),
                  kind=np.r_[np.full(nw, WATER), np.full(nb, WALL)].astype(np.int8),
                  rho0=np.full(nw + nb, RHO0), normal=np.vstack([np.zeros_like(water), normal]))
    cfg = SPHConfig(dim=2, dx=dx, dt=1e-4, domain_lo=(-t - dx, -t - dx), domain_hi=(LENGTH + t + dx, 2.5 * H),
                    c0=c0, viscosity=1e-3, alpha=0.02, correction=correction, gravity=(0.0, -G),
                    momentum_correction=momentum_correction, wall_slip=wall_slip)
    sim = Simulation(P, cfg, log=lambda *a: None)
    lowest = []
    try:
        for _ in range(steps // every):
            sim.run(every)
            w = sim.particles.kind == WATER
            lowest.append(float(sim.particles.x[w, 1].min() / dx))
        return lowest, "ok"
    except SimulationError as e:
        return lowest, f"stopped: {e}"[:160]


def main(argv):
    import numba
    numba.set_num_threads(1)
    res = int(argv[0]) if argv else 10
    for corr in argv[1:] or ["none", "shepard", "gradient", "both"]:
        lowest, msg = run_tongue(res, corr, momentum_correction=os.environ.get("MC", "compatible"),
                                 wall_slip=os.environ.get("WS", "no_slip"))
        print(f"{corr:9s} min z/dx at steps 500..3000: " + " ".join(f"{v:6.2f}" for v in lowest), msg, flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
