"""A Drucker-Prager layer spreading on a smooth floor: the frictional strength of the SPH skeleton in
*extension* (the column collapse's kinematics) against the shallow-flow dam break of Savage &
Hutter (1989), whose earth pressure coefficient is the active one (issue 13's diagnosis;
docs/sph_plasticity.md, "Truth tests in flow"). SI units; stress tension positive.

Set-up: a layer [0, Lr] x [0, H] of cohesionless soil (the column collapse's bars: 2650 kg/m^3,
E = 0.84 MPa, nu = 0.3, psi = 0, phi as given) against a free-slip wall at x = 0, on a free-slip
(smooth) floor that runs on beyond x = Lr; it starts in the active state (s_yy = -rho g (H - y),
s_xx = K_a s_yy, s_zz = (s_xx + s_yy) / 2) and is released at t = 0 (no gate), undamped; alpha =
0.1, dt = 0.2 h / c_p.

Truth: in a shallow layer spreading with its base free of shear, the skeleton is in plastic
extension, d_zz = 0; for psi = 0 plastic flow s_zz = 0, so the cone is the in-plane Mohr-Coulomb
criterion with sin(phi_ps) = 3 alpha_phi, and s_xx = K_a s_yy with K_a = (1 - 3 alpha_phi) /
(1 + 3 alpha_phi) (0.501 at phi = 19.8 deg, 0.351 at 30 deg). Depth-averaged, the momentum is the
shallow-water equation with g replaced by K_a g, and the release is Ritter's dam break:
h / H = (2 - xi / c0)^2 / 9 for -c0 < xi < 2 c0, xi = (x - Lr) / t, c0 = sqrt(K_a g H). The
profile's K is fitted (least squares over 0.15 H < h < 0.85 H, where the layer is shallow and
not the thin front) and compared with K_a. A fluid (no strength) has K = 1, the elastic at-rest
state K0 = nu / (1 - nu) = 0.43.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from sph.config import SPHConfig
from sph.kinds import FREE_SLIP, SOIL, WALL
from sph.materials import DruckerPrager
from sph.particles import Particles, lattice
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams

G = 9.81
RHO = 2650.0
POROSITY = 0.4          # only to express the bulk density as (1 - n) rho_s (dry run)
LAYERS = 3


def active_coefficient(phi_deg: float) -> float:
    """K_a = (1 - 3 alpha_phi) / (1 + 3 alpha_phi) of the psi = 0 cone in plane-strain flow."""
    t = math.tan(math.radians(phi_deg))
    s = 3.0 * t / math.sqrt(9.0 + 12.0 * t * t)
    return (1.0 - s) / (1.0 + s)


def ritter_height(xi, c0, H):
    """Ritter's dam-break depth at xi = (x - Lr) / t for the wave speed c0 (shallow flow)."""
    xi = np.asarray(xi, dtype=float)
    h = H * (2.0 - xi / c0) ** 2 / 9.0
    return np.where(xi <= -c0, H, np.where(xi >= 2.0 * c0, 0.0, h))


def fit_k(x_centres, heights, t, Lr, H, lo=0.15, hi=0.85):
    """K whose Ritter profile (c0 = sqrt(K g H)) fits the measured heights best (least squares
    over lo H < h < hi H; grid of 0.001 on [0.05, 1.5])."""
    xi = (np.asarray(x_centres) - Lr) / t
    sel = (heights > lo * H) & (heights < hi * H)
    if sel.sum() < 5:
        return float("nan")
    ks = np.arange(0.05, 1.5, 0.001)
    err = [float(np.sum((ritter_height(xi[sel], math.sqrt(k * G * H), H) - heights[sel]) ** 2)) for k in ks]
    return float(ks[int(np.argmin(err))])


@dataclass
class SpreadResult:
    phi_deg: float
    resolution: int
    K_a: float
    times: list
    K_fit: list                   # fitted K per snapshot
    front: list                   # front position beyond x = Lr per snapshot [m]
    wall_s: float
    profiles: list = field(repr=False, default=None)


def run_spreading(phi=19.8, resolution=10, H=0.1, Lr=0.6, run_len=1.2, times=(0.35, 0.5), correction="none",
                  alpha=0.1, log=None) -> SpreadResult:
    """The release (module docstring); ``resolution`` = H / dx; profiles at ``times`` [s]."""
    if not (isinstance(resolution, int) and resolution >= 4):
        raise ValueError(f"parameter 'resolution' (H/dx) must be an integer >= 4 (got {resolution!r})")
    if not (times and all(t > 0 for t in times) and list(times) == sorted(times)):
        raise ValueError(f"parameter 'times' must be increasing positive times [s] (got {times!r})")
    log = log or (lambda *_: None)
    t0 = time.perf_counter()
    dx = H / resolution
    t = LAYERS * dx
    soil = lattice(np.zeros(2), np.array([Lr, H]), dx)
    fl = Lr + run_len
    floor = lattice(np.array([-t, -t]), np.array([fl, 0.0]), dx)
    left = lattice(np.array([-t, 0.0]), np.array([0.0, H + 2 * dx]), dx)
    x = np.vstack([soil, floor, left])
    ns, nf = len(soil), len(floor)
    kind = np.r_[np.full(ns, SOIL), np.full(len(x) - ns, WALL)].astype(np.int8)
    normal = np.zeros_like(x)
    normal[ns:ns + nf] = (0.0, -1.0)
    normal[ns + nf:] = (-1.0, 0.0)
    slip = np.full(len(x), -1, dtype=np.int8)
    slip[ns:] = FREE_SLIP
    rho = np.full(len(x), RHO)
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=rho * dx * dx, kind=kind, rho0=rho.copy(), normal=normal,
                  porosity=np.where(kind == SOIL, POROSITY, 0.0), slip=slip)
    sp = SoilParams(E=0.84e6, nu=0.3, rho_s=RHO / (1 - POROSITY), porosity=POROSITY, k=1e-4, art_eps=0.0,
                    alpha=alpha, beta=0.0)
    mat = DruckerPrager.from_params(sp, c=0.0, phi=phi)
    ka = active_coefficient(phi)
    k = kind == SOIL
    syy = -RHO * G * (H - P.x[k, 1])
    P.stress[k, 0] = ka * syy
    P.stress[k, 1] = syy
    P.stress[k, 3] = 0.5 * (1.0 + ka) * syy
    cp = sp.c_p
    dt = 0.2 * 1.3 * dx / cp
    cfg = SPHConfig(dim=2, dx=dx, dt=dt, domain_lo=(-(LAYERS + 1) * dx, -(LAYERS + 1) * dx),
                    domain_hi=(fl + (LAYERS + 1) * dx, 1.5 * H), h_factor=1.3, correction=correction,
                    gravity=(0.0, -G), density_reinit_every=0, eig_min=0.5)
    sim = Simulation(P, cfg, rate_functions=[SoilRates(sp, material=mat, coupling=False)], wave_speed=cp,
                     log=lambda *_: None)
    mat.return_map(sim.particles, SOIL)
    ks, fronts, profs, ts = [], [], [], []
    for tt in times:
        sim.run(max(0, int(round((tt - sim.t) / dt))))
        Q = sim.particles
        xs = Q.x[Q.kind == SOIL]
        b = np.floor(xs[:, 0] / dx).astype(int)
        hh = np.zeros(b.max() + 1)
        np.maximum.at(hh, b, xs[:, 1] + 0.5 * dx)
        xc = (np.arange(hh.size) + 0.5) * dx
        kf = fit_k(xc, hh, sim.t, Lr, H)
        ts.append(sim.t)
        ks.append(kf)
        fronts.append(float(xs[:, 0].max()) - Lr)
        profs.append((xc, hh))
        log(f"[spread] phi {phi:g} H/{resolution} {correction}: t {sim.t:.3f} s fitted K {kf:.3f} (K_a {ka:.3f}), "
            f"front {fronts[-1]:.3f} m beyond Lr (Ritter with K_a {2 * math.sqrt(ka * G * H) * sim.t:.3f} m)")
    return SpreadResult(phi_deg=float(phi), resolution=resolution, K_a=ka, times=ts, K_fit=ks, front=fronts,
                        wall_s=time.perf_counter() - t0, profiles=profs)
