"""Soil columns in SPH (issue 5): dry elastic column, saturated column, Terzaghi consolidation.

Every case runs with the correction switch ``none`` (model ``sph_uncorrected``) and ``both``
(model ``sph_corrected``). Geometry: a column of width W and height H on a fixed base (no-slip)
between roller sides (free-slip), three layers of wall particles (kernel support 2h = 2.6 dx).
Fields are measured per particle at its initial position y0 after the geostatic procedure of
``sph.geostatic`` has converged (its measure is reported as ``settle_measure``).

References (formulas.md, "Analytical references"), tension positive:

- dry column: syy = -rho_bar g (H - y0), sxx = K0 syy, K0 = nu / (1 - nu), rho_bar = (1 - n) rho_s;
- saturated column, water table at the soil top (h_w = H): p = rho_w g (H - y0),
  syy' = -(1 - n)(rho_s - rho_w) g (H - y0);
- Terzaghi: series solution, U(T_v) and u(z, t), with the two-layer model's consolidation
  coefficient c_v = k / (n gamma_w (1/K_f + 1/M)) (``run_terzaghi``; textbook k M / gamma_w reported).

H is the top of the top particle's volume (N rows of spacing dx carry rho_bar g H per unit area).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from sph import physics
from sph.config import SPHConfig
from sph.geostatic import GeostaticReport, settle
from sph.particles import SOIL, WALL, WATER, Particles, lattice
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams

from .tank import box_walls

MODEL_NAMES = {"none": "sph_uncorrected", "both": "sph_corrected", "shepard": "sph_shepard",
               "gradient": "sph_gradient"}
RHO_W = 1000.0
G = 9.81


def soil_column(H, W, dx, params: SoilParams, layers=3, saturated=False, rho_w=RHO_W, top_extra=None):
    """Particles of a soil column [0, W] x [0, H] (plus pore water if ``saturated``) in a box of walls.

    Wall particles get the density scale of the layer that needs it (pore water: n rho_w,
    otherwise rho_bar_s); the skeleton only uses their volume m / rho (soil.py). The side walls
    reach ``top_extra`` (default 2 dx) above the soil top; a column loaded at its top needs 0
    (``run_terzaghi``: wall particles above the surface take the surface stress and press on it).
    """
    lo = np.zeros(2)
    hi = np.array([W, H])
    soil = lattice(lo, hi, dx)
    walls, normals = box_walls(lo, hi, dx, layers, open_top=True,
                               top_extra=2 * dx if top_extra is None else top_extra)
    n = params.porosity
    rho_wall = n * rho_w if saturated else params.rho_bar
    parts_x = [soil]
    kinds = [np.full(len(soil), SOIL)]
    rho = [np.full(len(soil), params.rho_bar)]
    por = [np.full(len(soil), n)]
    nrm = [np.zeros_like(soil)]
    if saturated:
        parts_x.append(soil.copy())
        kinds.append(np.full(len(soil), WATER))
        rho.append(np.full(len(soil), n * rho_w))
        por.append(np.full(len(soil), n))
        nrm.append(np.zeros_like(soil))
    parts_x.append(walls)
    kinds.append(np.full(len(walls), WALL))
    rho.append(np.full(len(walls), rho_wall))
    por.append(np.zeros(len(walls)))
    nrm.append(normals)
    x = np.vstack(parts_x)
    rho = np.concatenate(rho)
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=rho * dx * dx, kind=np.concatenate(kinds).astype(np.int8),
                  rho0=rho.copy(), normal=np.vstack(nrm), porosity=np.concatenate(por))
    dlo = (-(layers + 1) * dx, -(layers + 1) * dx)
    dhi = (W + (layers + 1) * dx, 1.5 * H + 4 * dx)
    return P, dlo, dhi


def periodic_soil_column(H, W, dx, params: SoilParams, layers=3, rho_w=RHO_W):
    """Saturated column [0, W] x [0, H], periodic in x (no side walls), on ``layers`` rows of base wall.

    Laterally periodic, the column is in the oedometric (1D) state without wall particles at its
    sides; used by ``run_terzaghi(lateral="periodic")``. Returns particles and the domain (lo, hi):
    the x extent must be exactly [0, W] with ``SPHConfig(periodic=(True, False))``.
    """
    n = params.porosity
    soil = lattice(np.zeros(2), np.array([W, H]), dx)
    walls = lattice(np.array([0.0, -layers * dx]), np.array([W, 0.0]), dx)
    x = np.vstack([soil, soil, walls])
    kind = np.concatenate([np.full(len(soil), SOIL), np.full(len(soil), WATER), np.full(len(walls), WALL)])
    rho = np.concatenate([np.full(len(soil), params.rho_bar), np.full(len(soil) + len(walls), n * rho_w)])
    normal = np.zeros_like(x)
    normal[kind == WALL, 1] = -1.0
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=rho * dx * dx, kind=kind.astype(np.int8), rho0=rho.copy(),
                  normal=normal, porosity=np.concatenate([np.full(2 * len(soil), n), np.zeros(len(walls))]))
    return P, (0.0, -(layers + 1) * dx), (W, 1.5 * H + 4 * dx)


@dataclass
class ColumnResult:
    case: str
    correction: str
    E: float
    dx: float
    H: float
    n_soil: int
    n_water: int
    n_wall: int
    syy_rms_rel_err: float        # effective syy vs reference at y0, RMS / base value
    syy_bottom_rel_err: float     # same, bottom three rows
    syy_max_rel_err: float
    k0_rel_err: float             # mean sxx/syy (depth > H/4) vs K0, relative
    p_rms_rel_err: float          # saturated only (nan otherwise)
    settle_measure: float         # final KE / W_g of the geostatic procedure
    stress_rate: float
    converged: bool
    mass_change_soil: float
    mass_change_water: float
    drag_sum: float               # |F_drag,water + F_drag,soil| / (|F_drag,water| + tiny)
    settlement_rel_err: float     # top settlement vs rho g H^2 / (2M), relative (dry)
    steps: int
    wall_s: float
    geostatic: GeostaticReport = field(repr=False, default=None)
    profile: dict = field(repr=False, default=None)
    sim: object = field(repr=False, default=None)
    rates: object = field(repr=False, default=None)


def run_column(E=10e6, resolution=40, correction="both", saturated=False, H=0.2, width=None,
               nu=0.25, porosity=0.4, rho_s=2644.0, k=None, ramp_periods=2.0, max_periods=30.0,
               tol_ke=1e-6, tol_stress=2e-4, art_eps=0.3, alpha=1.0, h_factor=1.3, c0_factor=None,
               case=None, log=None) -> ColumnResult:
    dx = H / resolution
    if k is None:
        k = 1e-2 if saturated else 1e-4   # saturated: consolidation time H^2/c_v ~ 5 ms at E = 10 MPa
    W = width if width is not None else max(H / 4, 8 * dx)
    sp = SoilParams(E=E, nu=nu, rho_s=rho_s, porosity=porosity, k=k, art_eps=art_eps, alpha=alpha)
    P, lo, hi = soil_column(H, W, dx, sp, saturated=saturated)
    cp = sp.c_p
    T1 = 4 * H / cp
    h = h_factor * dx
    c0 = 20.0
    if saturated:
        # water sound speed: >= 10 x sqrt(2 g H) and at least c_p, so the water is the stiffer phase
        c0 = max(10 * math.sqrt(2 * G * H), cp) if c0_factor is None else c0_factor * math.sqrt(2 * G * H)
    rates = SoilRates(sp)
    cfg0 = SPHConfig(dim=2, dx=dx, dt=1.0, domain_lo=lo, domain_hi=hi, h_factor=h_factor, c0=c0,
                     rho_water=RHO_W, correction=correction, alpha=0.02, gravity=(0.0, -G))
    c_sig = rates.wave_speed(cfg0, with_water=saturated)
    dt = 0.2 * h / c_sig
    # a damping that is near-critical for the slowest mode of the coupled column
    T_slow = 4 * H / min(cp, c0 / math.sqrt(porosity)) if saturated else T1
    # Saturated: the pore water starts hydrostatic (eq. 8 inverted, as the hydrostatic tank) and
    # gravity is applied at once (a ramp would leave the pre-compressed water unbalanced).
    t_ramp = 0.0 if saturated else ramp_periods * T_slow
    # Saturated: no Shepard density re-initialisation of the pore water. Each filter pass moves
    # water mass at the free surface; with the drag the water can only relax by slow seepage,
    # so a filter every 20 steps pumped a steady upward flow (KE/W_g stuck at 2e-5, p 1.3% high).
    cfg = cfg0.replace(dt=dt, gravity_ramp_time=t_ramp, wall_slip="free_slip" if saturated else "no_slip",
                       density_reinit_every=0 if saturated else cfg0.density_reinit_every)
    if saturated:
        from sph.eos import tait_density
        wmask = P.kind == WATER
        P.rho[wmask] = [tait_density(porosity * RHO_W * G * (H - yy), porosity * RHO_W, cfg.p0)
                        for yy in P.x[wmask, 1]]
    fns = [physics.water_rates, rates] if saturated else [rates]
    sim = Simulation(P, cfg, rate_functions=fns, wave_speed=c_sig, log=log or (lambda *_: None))
    m_soil0 = P.m[P.kind == SOIL].sum()
    m_water0 = P.m[P.kind == WATER].sum()
    t0 = time.perf_counter()
    c_d = math.pi * min(cp, c0 / math.sqrt(porosity) if saturated else cp) / H
    rep = settle(sim, damping=c_d, ref_stress=sp.rho_bar * G * H, tol_ke=tol_ke, tol_stress=tol_stress,
                 check_every=max(20, int(round(0.25 * T_slow / dt))), min_time=t_ramp + 2 * T_slow,
                 max_time=max_periods * T_slow, layer=SOIL, log=log)
    wall_s = time.perf_counter() - t0
    P = sim.particles
    soil = P.kind == SOIL
    water = P.kind == WATER
    y0 = P.x0[soil, 1]
    s = P.stress[soil]
    if saturated:
        gam = (1 - porosity) * (rho_s - RHO_W) * G
    else:
        gam = sp.rho_bar * G
    ref = -gam * (H - y0)
    base = gam * H
    err = s[:, 1] - ref
    bottom = y0 < 3 * dx
    deep = y0 < 0.75 * H
    k0 = float(np.mean(s[deep, 0] / s[deep, 1]))
    p_err = float("nan")
    if saturated:
        pf = rates.pore_pressure[soil]
        p_ref = RHO_W * G * (H - y0)
        p_err = float(np.sqrt(np.mean((pf - p_ref) ** 2)) / (RHO_W * G * H))
    fw, fs = (np.zeros(2), np.zeros(2))
    drag_sum = 0.0
    if saturated:
        from sph.coupling import drag_force_totals
        fw, fs = drag_force_totals(P, rates.drag)
        drag_sum = float(np.linalg.norm(fw + fs) / (np.linalg.norm(fw) + 1e-300))
    top = y0 > H - dx
    settle_num = -float(np.mean(P.x[soil][top, 1] - y0[top]))
    settle_ref = gam * H ** 2 / (2 * sp.M) if not saturated else float("nan")
    # profile along the column (row means) for plots
    rows = np.round(y0 / dx - 0.5).astype(int)
    prof_y = (np.arange(rows.max() + 1) + 0.5) * dx
    prof = {"y0": prof_y, "syy": np.array([s[rows == r, 1].mean() for r in range(rows.max() + 1)]),
            "sxx": np.array([s[rows == r, 0].mean() for r in range(rows.max() + 1)]),
            "syy_ref": -gam * (H - prof_y)}
    return ColumnResult(
        case=case or ("sph_column_saturated" if saturated else "sph_column_dry"), correction=correction, E=E,
        dx=dx, H=H, n_soil=int(soil.sum()), n_water=int(water.sum()), n_wall=int((P.kind == WALL).sum()),
        syy_rms_rel_err=float(np.sqrt(np.mean(err ** 2)) / base),
        syy_bottom_rel_err=float(np.sqrt(np.mean(err[bottom] ** 2)) / base),
        syy_max_rel_err=float(np.max(np.abs(err)) / base),
        k0_rel_err=abs(k0 / sp.K0 - 1.0), p_rms_rel_err=p_err, settle_measure=rep.ke_ratio,
        stress_rate=rep.stress_rate, converged=rep.converged,
        mass_change_soil=float(P.m[soil].sum() - m_soil0), mass_change_water=float(P.m[water].sum() - m_water0),
        drag_sum=drag_sum, settlement_rel_err=(settle_num / settle_ref - 1.0) if not saturated else float("nan"),
        steps=rep.steps, wall_s=wall_s, geostatic=rep, profile=prof, sim=sim, rates=rates)


# ------------------------------------------------------------------------------ Terzaghi
def terzaghi_U(Tv, terms=200):
    """Degree of consolidation U(T_v) = 1 - sum 2/M^2 exp(-M^2 T_v), M = pi (2m + 1) / 2."""
    m = np.arange(terms)
    M = np.pi * (2 * m + 1) / 2
    return 1.0 - float(np.sum(2.0 / M ** 2 * np.exp(-M ** 2 * Tv)))


def terzaghi_u(z, Tv, u0, H_dr, terms=200):
    """Excess pore pressure u(z, t) = sum 2 u0 / M sin(M z / H_dr) exp(-M^2 T_v); z from the drained face."""
    m = np.arange(terms)
    M = np.pi * (2 * m + 1) / 2
    z = np.atleast_1d(np.asarray(z, float))
    return (2 * u0 / M[None, :] * np.sin(M[None, :] * z[:, None] / H_dr) * np.exp(-M[None, :] ** 2 * Tv)).sum(axis=1)


def ramp_scale(t, t_load):
    return physics.gravity_scale(t, t_load) if t > 0 else 0.0


def ramped_reference(t, t_load, c_v, H, u0, z, n_quad=400):
    """(U, u(z)) for the load q s(t) ramped smoothly over t_load (superposition of the
    instantaneous-load series, exact for the linear consolidation equation)."""
    if t_load <= 0:
        Tv = c_v * t / H ** 2
        return terzaghi_U(Tv), terzaghi_u(z, Tv, u0, H)
    tau = np.linspace(0.0, min(t, t_load), n_quad + 1)
    s = np.array([ramp_scale(x, t_load) for x in tau])
    ds = np.diff(s)
    tm = 0.5 * (tau[1:] + tau[:-1])
    U = sum(d * terzaghi_U(c_v * (t - x) / H ** 2) for d, x in zip(ds, tm))
    u = sum(d * terzaghi_u(z, c_v * (t - x) / H ** 2, u0, H) for d, x in zip(ds, tm))
    return float(U), u


class TopLoad:
    """Surcharge q(t) on the soil's top row, a traction -q per unit width, ramped smoothly over t_load."""

    def __init__(self, sim_ref, top_by_id, q, t_load, dx):
        self.sim_ref, self.top_by_id, self.q, self.t_load, self.dx = sim_ref, top_by_id, q, t_load, dx

    def __call__(self, P, dv):
        t = self.sim_ref[0].t
        s = physics.gravity_scale(t, self.t_load)
        mask = self.top_by_id[P.ids]
        dv[mask, 1] -= s * self.q * self.dx / P.m[mask]


@dataclass
class TerzaghiResult:
    correction: str
    dx: float
    H: float
    c_v: float
    c_v_textbook: float
    u0: float
    Tv: list
    U_sph: list
    U_ref: list
    p_mid_sph: list
    p_mid_ref: list
    U_max_abs_err: float
    p_mid_max_rel_err: float
    load_mid: list                # -(sigma'_yy - p) / q at mid-depth: the load the column carries there
    load_mid_max_rel_err: float
    lateral: str
    mass_change_soil: float
    mass_change_water: float
    drag_sum: float
    steps: int
    wall_s: float


def run_terzaghi(resolution=20, correction="both", H=0.2, E=0.1e6, nu=0.25, porosity=0.4, rho_s=2644.0,
                 q=500.0, Kf_over_M=50.0, waves_per_tenth=5.0, ramp_waves=3.0, Tv_out=(0.1, 0.3, 0.5),
                 lateral="walls", log=None) -> TerzaghiResult:
    """Loaded saturated column draining at the top (free water surface), impermeable fixed base, no gravity.

    Model consolidation coefficient. Pore water of partial density n rho_w with fixed n: its
    continuity (eq. 6) sees only the water's own velocity divergence, so with Darcy's
    n (v_w - v_s) = -(k / gamma_w) dp/dz (eqs. 16-17 at equilibrium) the 1D balance gives

        dp/dt = c_v d2p/dz2,   c_v = k / (n gamma_w (1/K_f + 1/M)),   K_f = rho_w c0^2 / n,

    and an undrained initial excess u0 = q K_f / (K_f + M). This differs from the textbook
    c_v = k M / gamma_w by the factor 1/n (and the fluid compressibility): in Biot's mixture the
    water continuity carries the pore-volume change of the skeleton, the paper's two-layer
    form does not. The reference is the series solution with the model's c_v and u0; the
    textbook value is reported alongside.

    Loading: q is ramped smoothly over ``ramp_waves`` periods of the undrained column
    (4 H / c_mix), so hardly any stress wave is excited; the reference is the series solution
    superposed over the same ramp (exact for the linear equation). T_v is counted from the
    ramp's centroid, t_load / 2, so T_v = 0.1 means t = t_load/2 + 0.1 H^2 / c_v.

    Sides: ``lateral="walls"`` (make verify) roller walls, three layers; ``"periodic"`` periodic
    in x, base wall only (no side-wall discretisation error; a diagnostic). ``load_mid`` is the
    load carried at mid-depth, -(sigma'_yy - p)/q (1 in the continuum), which separates a wrong
    u0 (load path) from a wrong c_v or drainage length.

    Side walls end at the soil top (``top_extra=0``). Wall particles above the surface take the
    Shepard average of the top rows' stress (soil_boundary.py), about -q under the surcharge, and
    press on the top row next to the walls like loaded soil: with walls 2 dx above H they carried
    -2.8 N/m of the 40 N/m load downward (dx = H/20, measured from the pair forces), the column
    carried 1.04 q (sigma'_yy - p at depth -519 Pa for q = 500 Pa), u0 and p_mid were 4% high
    (fit of the whole p(y, t) history: u0 x 1.040, drainage face at H + 0.02 dx, c_v x 0.996).
    The series solution and its ramp superposition agree with a Crank-Nicolson solution of
    dp/dt = c_v p_zz + u0/q dq/dt to 4e-7 (p_mid) and 1e-5 (U).
    """
    dx = H / resolution
    W = max(H / 4, 8 * dx)
    M = SoilParams(E=E, nu=nu).M
    rho_w = RHO_W
    c0 = math.sqrt(Kf_over_M * M * porosity / rho_w)
    Kf = rho_w * c0 ** 2 / porosity
    rho_mix = (1 - porosity) * rho_s + porosity * rho_w
    c_mix = math.sqrt((M + Kf) / rho_mix)
    T_wave = 4 * H / c_mix
    t_tenth = waves_per_tenth * T_wave                  # time of T_v = 0.1
    c_v = 0.1 * H ** 2 / t_tenth
    gw = rho_w * 9.81
    k = c_v * porosity * gw * (1 / Kf + 1 / M)
    sp = SoilParams(E=E, nu=nu, rho_s=rho_s, porosity=porosity, k=k, alpha=1.0)
    if lateral == "walls":
        P, lo, hi = soil_column(H, W, dx, sp, saturated=True, top_extra=0.0)
    elif lateral == "periodic":
        P, lo, hi = periodic_soil_column(H, W, dx, sp)
    else:
        raise ValueError(f"parameter 'lateral' must be 'walls' or 'periodic' (got {lateral!r})")
    rates = SoilRates(sp)
    cfg = SPHConfig(dim=2, dx=dx, dt=1.0, domain_lo=lo, domain_hi=hi, c0=c0, rho_water=rho_w,
                    correction=correction, alpha=0.02, gravity=(0.0, 0.0), wall_slip="free_slip",
                    density_reinit_every=0, periodic=(lateral == "periodic", False))
    c_sig = rates.wave_speed(cfg, with_water=True)
    cfg = cfg.replace(dt=0.2 * cfg.h / c_sig)
    top_by_id = np.zeros(P.n, bool)
    top_by_id[P.ids[(P.kind == SOIL) & (P.x[:, 1] > H - dx)]] = True
    sim_ref = [None]
    t_load = ramp_waves * T_wave
    rates.load = TopLoad(sim_ref, top_by_id, q, t_load, dx)
    sim = Simulation(P, cfg, rate_functions=[physics.water_rates, rates], wave_speed=c_sig,
                     log=log or (lambda *_: None))
    sim_ref[0] = sim
    u0 = q * Kf / (Kf + M)
    t0 = 0.5 * t_load
    m_s0, m_w0 = P.m[P.kind == SOIL].sum(), P.m[P.kind == WATER].sum()
    Us, Ur, ps, pr, load = [], [], [], [], []
    dsum = 0.0
    wall0 = time.perf_counter()
    from sph.coupling import drag_force_totals
    for Tv in Tv_out:
        t_target = t0 + Tv * H ** 2 / c_v
        n_steps = int(round((t_target - sim.t) / cfg.dt))
        sim.run(max(n_steps, 0))
        P = sim.particles
        soil = P.kind == SOIL
        y0 = P.x0[soil, 1]
        pf = rates.pore_pressure[soil]
        Tv_now = (sim.t - t0) * c_v / H ** 2
        U_ref, u_ref = ramped_reference(sim.t, t_load, c_v, H, u0, np.array([H / 2]))
        Us.append(1.0 - float(np.mean(pf)) / u0)
        Ur.append(U_ref)
        mid = np.abs(y0 - H / 2) < 0.75 * dx
        ps.append(float(np.mean(pf[mid])))
        load.append(-float(np.mean(P.stress[soil, 1][mid] - pf[mid])) / q)
        pr.append(float(u_ref[0]))
        fw, fs = drag_force_totals(P, rates.drag)
        dsum = max(dsum, float(np.linalg.norm(fw + fs) / (np.linalg.norm(fw) + 1e-300)))
        if log:
            log(f"T_v = {Tv_now:.3f}: U = {Us[-1]:.4f} (ref {Ur[-1]:.4f}), p_mid = {ps[-1]:.2f} (ref {pr[-1]:.2f}) Pa, "
                f"load at mid-depth {load[-1]:.4f} q")
    P = sim.particles
    return TerzaghiResult(
        correction=correction, dx=dx, H=H, c_v=c_v, c_v_textbook=k * M / gw, u0=u0, Tv=list(Tv_out),
        U_sph=Us, U_ref=Ur, p_mid_sph=ps, p_mid_ref=pr,
        U_max_abs_err=float(np.max(np.abs(np.array(Us) - np.array(Ur)))),
        p_mid_max_rel_err=float(np.max(np.abs(np.array(ps) - np.array(pr)) / np.abs(np.array(pr)))),
        load_mid=load, load_mid_max_rel_err=float(np.max(np.abs(np.array(load) - 1.0))), lateral=lateral,
        mass_change_soil=float(P.m[P.kind == SOIL].sum() - m_s0),
        mass_change_water=float(P.m[P.kind == WATER].sum() - m_w0), drag_sum=dsum,
        steps=sim.step_count, wall_s=time.perf_counter() - wall0)


# ------------------------------------------------------------------------------ make verify
def column_rows(r: ColumnResult) -> list[dict]:
    from verification.results import metric_row
    m = MODEL_NAMES[r.correction]
    rows = [metric_row(r.case, m, "settle_measure", r.settle_measure, "-"),
            metric_row(r.case, m, "settled", float(r.converged), "-"),
            metric_row(r.case, m, "mass_change_soil", r.mass_change_soil, "kg/m"),
            metric_row(r.case, m, "k0_rel_err", r.k0_rel_err, "-", "sxx/syy"),
            metric_row(r.case, m, "syy_max_rel_err", r.syy_max_rel_err, "-", "syy"),
            metric_row(r.case, m, "n_particles", r.n_soil + r.n_water + r.n_wall, "-"),
            metric_row(r.case, m, "wall_s", r.wall_s, "s")]
    if r.case == "sph_column_saturated":
        rows += [metric_row(r.case, m, "p_rms_rel_err", r.p_rms_rel_err, "-", "p"),
                 metric_row(r.case, m, "syy_eff_rms_rel_err", r.syy_rms_rel_err, "-", "syy_eff"),
                 metric_row(r.case, m, "syy_eff_bottom_rel_err", r.syy_bottom_rel_err, "-", "syy_eff"),
                 metric_row(r.case, m, "mass_change_water", r.mass_change_water, "kg/m"),
                 metric_row(r.case, m, "drag_sum_rel", r.drag_sum, "-")]
    else:
        rows += [metric_row(r.case, m, "syy_rms_rel_err", r.syy_rms_rel_err, "-", "syy"),
                 metric_row(r.case, m, "syy_bottom_rel_err", r.syy_bottom_rel_err, "-", "syy"),
                 metric_row(r.case, m, "settlement_rel_err", r.settlement_rel_err, "-", "uy")]
    return rows


def terzaghi_rows(r: TerzaghiResult) -> list[dict]:
    from verification.results import metric_row
    m = MODEL_NAMES[r.correction]
    rows = [metric_row("sph_terzaghi", m, "U_max_abs_err", r.U_max_abs_err, "-", "U"),
            metric_row("sph_terzaghi", m, "p_mid_max_rel_err", r.p_mid_max_rel_err, "-", "p"),
            metric_row("sph_terzaghi", m, "load_mid_max_rel_err", r.load_mid_max_rel_err, "-", "load"),
            metric_row("sph_terzaghi", m, "c_v_model", r.c_v, "m2/s"),
            metric_row("sph_terzaghi", m, "c_v_textbook", r.c_v_textbook, "m2/s"),
            metric_row("sph_terzaghi", m, "mass_change_water", r.mass_change_water, "kg/m"),
            metric_row("sph_terzaghi", m, "drag_sum_rel", r.drag_sum, "-"),
            metric_row("sph_terzaghi", m, "wall_s", r.wall_s, "s")]
    for tv, us, ur, ps, pr in zip(r.Tv, r.U_sph, r.U_ref, r.p_mid_sph, r.p_mid_ref):
        rows += [metric_row("sph_terzaghi", m, f"U_at_Tv_{tv:g}", us, "-", "U"),
                 metric_row("sph_terzaghi", m, f"U_ref_at_Tv_{tv:g}", ur, "-", "U"),
                 metric_row("sph_terzaghi", m, f"p_mid_rel_err_at_Tv_{tv:g}", (ps - pr) / pr, "-", "p")]
    return rows


def run_all(quick: bool = False, out_dir=None, log=print) -> list[dict]:
    """All column cases, corrected and uncorrected: dx = H/40 (H/20 for Terzaghi), or H/20 (H/10) quick."""
    res = 20 if quick else 40
    rows = []
    for corr in ("none", "both"):
        for case, E in (("sph_column_dry", 10e6), ("sph_column_dry_soft", 0.1e6)):
            r = run_column(E=E, resolution=res, correction=corr, case=case)
            log(f"[columns] {case} {MODEL_NAMES[corr]}: syy RMS {r.syy_rms_rel_err:.4f}, bottom "
                f"{r.syy_bottom_rel_err:.4f}, K0 {r.k0_rel_err:.4f}, settled {r.converged} "
                f"(KE/W_g {r.settle_measure:.2g}), {r.wall_s:.0f} s")
            rows += column_rows(r)
        r = run_column(E=10e6, resolution=res, correction=corr, saturated=True)
        log(f"[columns] sph_column_saturated {MODEL_NAMES[corr]} (dx = H/{round(r.H / r.dx)}): p RMS "
            f"{r.p_rms_rel_err:.4f}, syy' RMS {r.syy_rms_rel_err:.4f}, settled {r.converged}, {r.wall_s:.0f} s")
        rows += column_rows(r)
        t = run_terzaghi(resolution=10 if quick else 20, correction=corr)
        log(f"[columns] sph_terzaghi {MODEL_NAMES[corr]}: U err {t.U_max_abs_err:.4f}, p_mid err "
            f"{t.p_mid_max_rel_err:.4f}, load at mid-depth err {t.load_mid_max_rel_err:.4f}, {t.wall_s:.0f} s")
        rows += terzaghi_rows(t)
    return rows
