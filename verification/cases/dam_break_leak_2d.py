"""Minimal reproduction (2D, ~13 s): gradient-corrected SPH lets water sink through the fixed floor.

Dam break L = 0.1 m, H = 0.2 m, dx = L/RES, dt = 1e-4 s, 3000 steps. Prints the lowest water-particle
centre in units of dx every 500 steps (the floor face is z = 0, wall layers at -dx/2, -3dx/2, -5dx/2).
Usage: python -m verification.cases.dam_break_leak_2d [RES] [none|shepard|gradient|both ...];
env MC = momentum_correction, WS = wall_slip. Measured (RES 10): none -0.17, shepard +0.23,
gradient -0.53 then force-CFL stop, both -2.53 dx."""
import sys, math, numba
numba.set_num_threads(1)
import numpy as np
from sph.config import SPHConfig
from sph.eos import tait_density
from sph.particles import WALL, WATER, Particles, lattice
from sph.simulation import Simulation

res = int(sys.argv[1]) if len(sys.argv) > 1 else 10
L, H, length, rho0, g = 0.1, 0.2, 0.6, 1000.0, 9.81
dx = L / res; t = 3 * dx
c0 = min(10 * math.sqrt(2 * g * H), 0.25 * 1.3 * dx / 1e-4 - 2 * math.sqrt(2 * g * H))
water = lattice([0, 0], [L, H], dx)
pts = lattice([-t, -t], [length + t, H + 2 * dx], dx)
keep = ~((pts[:, 0] > 0) & (pts[:, 0] < length) & (pts[:, 1] > 0)) & ~((pts[:, 0] > length) & (pts[:, 1] > 0.5 * H))
walls = pts[keep]
normal = np.where((walls[:, 1] < 0)[:, None], [0.0, -1.0], np.where((walls[:, 0] < 0)[:, None], [-1.0, 0.0], [1.0, 0.0]))
p0 = rho0 * c0 ** 2 / 7
rho_w = np.array([tait_density(rho0 * g * (H - z), rho0, p0) for z in water[:, 1]])
x = np.vstack([water, walls]); nw, nb = len(water), len(walls)
for corr in sys.argv[2:] or ["none", "shepard", "gradient", "both"]:
    P = Particles(x=x.copy(), v=np.zeros_like(x), rho=np.r_[rho_w, np.full(nb, rho0)], m=np.full(nw + nb, rho0 * dx * dx),
                  kind=np.r_[np.full(nw, WATER), np.full(nb, WALL)].astype(np.int8), rho0=np.full(nw + nb, rho0),
                  normal=np.vstack([np.zeros_like(water), normal]))
    cfg = SPHConfig(dim=2, dx=dx, dt=1e-4, domain_lo=(-t - dx, -t - dx), domain_hi=(length + t + dx, 2.5 * H), c0=c0,
                    viscosity=1e-3, alpha=0.02, correction=corr, gravity=(0.0, -g), momentum_correction=__import__("os").environ.get("MC", "compatible"), wall_slip=__import__("os").environ.get("WS", "no_slip"))
    sim = Simulation(P, cfg, log=lambda *a: None)
    worst = []
    try:
        for k in range(6):
            sim.run(500)
            w = sim.particles.kind == WATER
            worst.append(sim.particles.x[w, 1].min() / dx)
        msg = "ok"
    except Exception as e:
        msg = f"stopped: {e}"[:160]
    print(f"{corr:9s} min z/dx at steps 500..3000: " + " ".join(f"{v:6.2f}" for v in worst), msg, flush=True)
