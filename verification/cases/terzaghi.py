"""SPH Terzaghi consolidation (issue 5): a loaded saturated column draining at the top.

The reference is the series solution (``fem_reference.terzaghi``, the same formulas the FEM
check uses) with the two-layer model's consolidation coefficient
c_v = k / (n gamma_w (1/K_f + 1/M)) (derived in ``run_terzaghi``; textbook k M / gamma_w reported),
superposed over the smooth load ramp.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from fem_reference.terzaghi import series_degree as terzaghi_U
from fem_reference.terzaghi import series_pressure
from sph import physics
from sph.config import SPHConfig
from sph.particles import SOIL, WATER
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams

from .columns import MODEL_NAMES, RHO_W, periodic_soil_column, soil_column


def terzaghi_u(z, Tv, u0, H_dr, terms=200):
    """Excess pore pressure u(z, t) of the series solution; z from the drained face."""
    return series_pressure(np.atleast_1d(np.asarray(z, float)), Tv, q=u0, H_dr=H_dr, terms=terms)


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
