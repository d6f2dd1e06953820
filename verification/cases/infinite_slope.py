"""Infinite slope of cohesionless Drucker-Prager soil in SPH: does the skeleton hold, and carry, the
frictional strength it should in flow? (issue 13, the truth behind the column-collapse diagnosis;
docs/sph_plasticity.md). SI units; stress tension positive, stored (xx, yy, xy, zz).

Set-up: a layer [0, W] x [0, H] of soil, periodic in x (``SPHConfig(periodic=(True, False))``, no
side walls), on three rows of rough (no-slip) wall particles, gravity tilted by theta,
g = g (sin theta, -cos theta): x runs down the slope, y normal to it. The material is the column
collapse's (Bui et al. 2008 bars: 2650 kg/m^3, E = 0.84 MPa, nu = 0.3, c = 0, psi = 0, phi as
given), artificial viscosity alpha = 0.1 (p-wave speed), no artificial stress, dt = 0.2 h / c_p.

Exact truths (derived in docs/sph_plasticity.md, "Truth tests in flow"):

- equilibrium of an infinite slope (fields depend on y only): s_yy = -rho g cos(theta) (H - y),
  s_xy = rho g sin(theta) (H - y), whatever the material: the ratio on planes parallel to the
  slope is tau / sigma_n = tan(theta) at every depth;
- steady plastic flow of the psi = 0 cone in this 1D kinematics (d_xx = d_zz = 0, only d_xy, and
  stress not changing): the plastic strain rate is deviatoric and parallel to s (g = sqrt(J2)), so
  s_xx = s_yy = s_zz = 0: the normal stresses are equal, sqrt(J2) = |s_xy|, and f = 0 gives
  |s_xy| / -s_yy = 3 alpha_phi = 3 tan(phi) / sqrt(9 + 12 tan^2 phi) (= sin of the plane-strain
  friction angle of the cone; 0.3324 at phi = 19.8 deg, 0.4804 at 30 deg). The layer can flow
  steadily only at tan(theta_c) = 3 alpha_phi (theta_c = 18.39 and 25.66 deg);
- a layer flowing on a rough base at tan(theta) > 3 alpha_phi: every plane carries at most
  3 alpha_phi sigma_n, so the layer's centre of mass accelerates at
  a = g cos(theta) (tan(theta) - mu_b), mu_b = 3 alpha_phi the basal friction it mobilises (a
  rate-independent law: no other resistance than the artificial viscosity, which only adds to
  mu_b). ``effective_friction`` = tan(theta) - a / (g cos theta) from the measured acceleration.

Initial state: the exact equilibrium stress above with equal normal stresses
(``init="isotropic"``: inside the cone for theta < theta_c, for theta > theta_c the first return
caps s_xy at the cone) or with s_xx = s_zz = K0 s_yy, K0 = nu / (1 - nu) (``init="k0"``: the
elastic at-rest state, on or beyond the cone, as the column behind its gate); gravity at once,
undamped.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from sph.config import SPHConfig
from sph.kinds import NO_SLIP, SOIL, WALL
from sph.materials import DruckerPrager
from sph.particles import Particles, lattice
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams

G = 9.81
RHO = 2650.0
POROSITY = 0.4          # only to express the bulk density as (1 - n) rho_s (dry run)
E, NU = 0.84e6, 0.3
LAYERS = 3
H_FACTOR = 1.3


def flow_friction(phi_deg: float) -> float:
    """3 alpha_phi: tau / sigma_n of steady psi = 0 plastic simple shear (module docstring)."""
    t = math.tan(math.radians(phi_deg))
    return 3.0 * t / math.sqrt(9.0 + 12.0 * t * t)


def critical_angle(phi_deg: float) -> float:
    """theta_c [deg] with tan(theta_c) = 3 alpha_phi."""
    return math.degrees(math.atan(flow_friction(phi_deg)))


def slope_particles(H, W, dx, layers=LAYERS):
    """Soil [0, W] x [0, H] on ``layers`` rows of no-slip base wall [0, W] x [-layers dx, 0]."""
    soil = lattice(np.zeros(2), np.array([W, H]), dx)
    wall = lattice(np.array([0.0, -layers * dx]), np.array([W, 0.0]), dx)
    x = np.vstack([soil, wall])
    kind = np.r_[np.full(len(soil), SOIL), np.full(len(wall), WALL)].astype(np.int8)
    normal = np.zeros_like(x)
    normal[kind == WALL, 1] = -1.0
    slip = np.where(kind == WALL, NO_SLIP, -1).astype(np.int8)
    rho = np.full(len(x), RHO)
    return Particles(x=x, v=np.zeros_like(x), rho=rho, m=rho * dx * dx, kind=kind, rho0=rho.copy(), normal=normal,
                     porosity=np.where(kind == SOIL, POROSITY, 0.0), slip=slip)


@dataclass
class SlopeResult:
    theta_deg: float
    phi_deg: float
    resolution: int
    correction: str
    init: str
    flow_friction: float             # 3 alpha_phi (the truth)
    accel: float                     # fitted centre-of-mass acceleration down the slope [m/s^2]
    accel_exact: float               # g cos(theta) (tan(theta) - 3 alpha_phi) if flowing, else 0
    effective_friction: float        # tan(theta) - accel / (g cos theta)
    v_end: float                     # mean soil velocity down the slope at the end [m/s]
    u_end_max_dx: float              # largest soil displacement at the end [dx]
    interior_ratio: float            # sum s_xy / sum -s_yy over 0.2 H < y < 0.8 H at the end
    interior_szz_dev: float          # median (s_zz - p) / sqrt(J2) there (0 in steady flow)
    interior_sxx_syy: float          # median (s_xx - s_yy) / sqrt(J2) there (0 in steady flow)
    steps: int
    wall_s: float
    history: dict = field(repr=False, default=None)


def run_infinite_slope(theta_deg, phi=19.8, psi=0.0, resolution=10, H=0.1, width_dx=12, correction="none",
                       t_end=0.3, fit_from=0.1, init="isotropic", alpha=0.1, beta=0.0, e_modulus=E, nu=NU, cfl=0.2,
                       record_every=0.005, v0=0.0, log=None) -> SlopeResult:
    """One infinite-slope run (module docstring); ``resolution`` = H / dx, width ``width_dx`` dx
    (periodic), the acceleration fitted (least squares on the mean velocity) over
    [fit_from, t_end] s. ``v0`` [m/s]: an initial velocity down the slope (a layer sliding on the
    rough base: at theta = 0 it decelerates at g 3 alpha_phi until it stops)."""
    if not (isinstance(theta_deg, (int, float)) and 0.0 <= theta_deg < 60.0):
        raise ValueError(f"parameter 'theta_deg' must be a number in [0, 60) degrees (got {theta_deg!r})")
    if init not in ("isotropic", "k0"):
        raise ValueError(f"parameter 'init' must be 'isotropic' or 'k0' (got {init!r})")
    if not (isinstance(resolution, int) and resolution >= 1):
        raise ValueError(f"parameter 'resolution' (H/dx) must be an integer >= 1 (got {resolution!r})")
    if not (isinstance(v0, (int, float)) and math.isfinite(v0) and v0 >= 0.0):
        raise ValueError(f"parameter 'v0' must be a finite number >= 0 m/s (got {v0!r})")
    if not (0.0 <= fit_from < t_end):
        raise ValueError(f"parameters 'fit_from', 't_end' must satisfy 0 <= fit_from < t_end (got {fit_from}, {t_end})")
    log = log or (lambda *_: None)
    t0 = time.perf_counter()
    dx = H / resolution
    W = width_dx * dx
    sp = SoilParams(E=e_modulus, nu=nu, rho_s=RHO / (1 - POROSITY), porosity=POROSITY, k=1e-4, art_eps=0.0,
                    alpha=alpha, beta=beta)
    mat = DruckerPrager.from_params(sp, c=0.0, phi=phi, psi=psi)
    rates = SoilRates(sp, material=mat, coupling=False)
    P = slope_particles(H, W, dx)
    th = math.radians(theta_deg)
    gvec = (G * math.sin(th), -G * math.cos(th))
    soil = P.kind == SOIL
    depth = H - P.x[soil, 1]
    syy = -RHO * G * math.cos(th) * depth
    k_side = 1.0 if init == "isotropic" else nu / (1.0 - nu)
    P.stress[soil, 0] = k_side * syy
    P.stress[soil, 1] = syy
    P.stress[soil, 2] = RHO * G * math.sin(th) * depth
    P.stress[soil, 3] = k_side * syy
    P.v[soil, 0] = v0
    cp = sp.c_p
    dt = cfl * H_FACTOR * dx / cp
    cfg = SPHConfig(dim=2, dx=dx, dt=dt, domain_lo=(0.0, -(LAYERS + 1) * dx), domain_hi=(W, 1.5 * H + 4 * dx),
                    h_factor=H_FACTOR, correction=correction, gravity=gvec, periodic=(True, False),
                    density_reinit_every=0, eig_min=0.5)
    sim = Simulation(P, cfg, rate_functions=[rates], wave_speed=cp, log=lambda *_: None)
    Q = sim.particles
    Q.add_field("plastic_strain", 1, 0.0) if not Q.has_field("plastic_strain") else None
    mat.return_map(Q, SOIL)                      # the initial state onto (or inside) the cone
    every = max(1, int(round(record_every / dt)))
    n_rec = int(math.ceil(t_end / dt / every))
    ts, vs, ratio_hist = [0.0], [float(v0)], []
    for _ in range(n_rec):
        sim.run(every)
        k = Q.kind == SOIL
        ts.append(sim.t)
        vs.append(float(np.mean(Q.v[k, 0])))
        y = Q.x[k, 1]
        mid = (y > 0.2 * H) & (y < 0.8 * H)
        s = Q.stress[k][mid]
        ratio_hist.append(float(np.sum(s[:, 2]) / max(float(np.sum(-s[:, 1])), 1e-300)) if mid.any() else math.nan)
    ts = np.array(ts)
    vs = np.array(vs)
    use = ts >= fit_from - 1e-12
    accel = float(np.polyfit(ts[use], vs[use], 1)[0])
    mu = flow_friction(phi)
    k = Q.kind == SOIL
    y = Q.x[k, 1]
    mid = (y > 0.2 * H) & (y < 0.8 * H)
    # the interior (0.2 H < y < 0.8 H; none in a layer of one or two rows: NaN measures)
    s = Q.stress[k][mid] if mid.any() else np.full((1, 4), math.nan)
    i1 = s[:, 0] + s[:, 1] + s[:, 3]
    p = i1 / 3.0
    q = np.sqrt(0.5 * ((s[:, 0] - p) ** 2 + (s[:, 1] - p) ** 2 + (s[:, 3] - p) ** 2) + s[:, 2] ** 2)
    qs = np.maximum(q, 1e-300)
    # positions are wrapped into [0, W): the displacement is the mean velocity's time integral
    u_max = float(np.trapezoid(np.abs(vs), ts)) if hasattr(np, "trapezoid") else float(np.trapz(np.abs(vs), ts))
    res = SlopeResult(
        theta_deg=float(theta_deg), phi_deg=float(phi), resolution=resolution, correction=correction, init=init,
        flow_friction=mu, accel=accel, accel_exact=(G * math.cos(th) * (math.tan(th) - mu)
                                                         if (math.tan(th) > mu or v0 > 0) else 0.0),
        effective_friction=math.tan(th) - accel / (G * math.cos(th)), v_end=float(vs[-1]), u_end_max_dx=u_max / dx,
        interior_ratio=float(np.sum(s[:, 2]) / np.sum(-s[:, 1])),
        interior_szz_dev=float(np.median((s[:, 3] - p) / qs)),
        interior_sxx_syy=float(np.median((s[:, 0] - s[:, 1]) / qs)),
        steps=sim.step_count, wall_s=time.perf_counter() - t0,
        history={"t": ts, "v": vs, "interior_ratio": np.array(ratio_hist)})
    log(f"[slope] theta {theta_deg:g} deg, phi {phi:g}, H/{resolution}, {correction}, {init}: accel {accel:.4f} "
        f"m/s^2 (exact {res.accel_exact:.4f}), effective friction {res.effective_friction:.4f} (3 alpha_phi "
        f"{mu:.4f}), v_end {res.v_end:.4f} m/s, interior tau/sigma_n {res.interior_ratio:.4f}, "
        f"(szz-p)/q {res.interior_szz_dev:+.3f}, (sxx-syy)/q {res.interior_sxx_syy:+.3f}; {res.wall_s:.1f} s")
    return res
