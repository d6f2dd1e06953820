"""SPH seepage cases of issue 12: the rectangular dam between two reservoirs (Dupuit-Charny).

A soil block [0, L] x [0, H_s] (H_s = H1 + 2 dx: the crest above the upstream level, the FEM
``rectangular_dam(height >= h1)`` geometry) on an impermeable base, between a free-water
reservoir at H1 (left) and one at H2 < H1 (right), in a box of walls. The reservoirs are held
by the regions of ``sph/flow_regions.py``: an ``InflowRegion`` on the outer part of the
upstream reservoir (adds water where its mass fell below that of a reservoir at rest at H1), an
``OutflowRegion`` on the outer part of the downstream one (removes the water beyond a reservoir
at H2, highest first: the seepage face's outflow falls into it). Discharge = the rates of the
added and the removed mass over the last ``window_fraction`` of the run (least squares), over
rho_w; steady when the two agree within 2%. Reference: q = k (H1^2 - H2^2) / (2 L) (exact for
the discharge, Charny 1951; ``seepage_fem.dupuit_discharge``).

Model. Free water and pore water are one water layer (sph/pore_water.py, Biot preset: eq. 8 on
the intrinsic density rho_bar / n, the interaction force p_f grad n). Its porosity is sampled
from the skeleton by ``seepage_interface.InterfacePorosity`` (1 in free water, n inside the soil,
continuous across the soil surface; the Shepard sampler of pore_water.py jumps from 1 to n at
2h from the soil). Every water particle has the mass n rho_w dx^2: pore water sits on the soil
lattice (spacing dx, rho_bar = n rho_w), free water on a lattice of spacing s = sqrt(n) dx
(rho_bar = rho_w), so a particle entering the soil keeps a soil-lattice spacing.
The water's continuity is the exact rate of its kernel sum (``seepage_interface.WaterContinuity``:
the corrected form drifts from the particles' mass per volume, and the corrected dam hid water in
its soil), and the drag across the transition uses n_s n_w (``seepage_interface.TransitionDrag``: with
n_s^2 a soil face had less than the soil's resistance); ``seepage_model``, docs/sph_seepage.md.

Initial state (to shorten the run, not a result): pore water below Dupuit's parabola
h(x)^2 = H1^2 - (H1^2 - H2^2) x / L, hydrostatic below it (eq. 8 inverted, p = rho_w g (h - y)),
dry soil above; the skeleton's geostatic effective stress under that water table
(syy' = -(1 - n) rho_s g (H_s - y) + (1 - n) rho_w g max(h - y, 0), sxx' = szz' = K0 syy').

Time scale and k. Unconfined flow over L with mean saturated thickness H = (H1 + H2)/2 relaxes
over t_s ~ n L^2 / (k H) (seepage_failure.md). The lab dam (L = H1 = 0.3 m, H2 = 0.06 m,
n = 0.4) at k = 0.1 m/s (``seepage_fem.DEFAULT_K``, the large k of issue 12) has t_s = 2.0 s;
the run covers ``t_end_fraction`` t_s from the Dupuit state. Drag stability dt < 2 k / (n g) =
0.05 s is not binding; the acoustic CFL dt = 0.2 h / c is: c = 36.7 m/s, the undrained
mixture's sqrt((M + K_f / n) / rho_mix) (PoreWater.wave_speed) with c0 = 10 sqrt(2 g H1) and a
soft skeleton (E = 1 MPa; the discharge of a steady flow does not depend on E), dt = 1.42e-4 s
at dx = H1 / 15 (``RESOLUTION``), 14,100 steps per t_s; H1 / 30 costs about 8 times more.

Pore water viscosity 1e-3 Pa s (water), not Table 1's 1.0 Pa s (kept only by the paper's static
dikes).
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from dataclasses import dataclass, field

import numpy as np
from types import SimpleNamespace

from sph import physics
from sph.config import SPHConfig
from sph.flow_regions import FlowRegions, InflowRegion, OutflowRegion, hydrostatic_density
from sph.seepage_interface import InterfacePorosity, TransitionDrag, WaterContinuity
from sph.particles import SOIL, WALL, WATER, Particles, lattice
from sph.pore_water import PoreWater
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_boundary import slip_by_orientation
from sph.soil_params import SoilParams

from .columns import MODEL_NAMES
from .graded_water import (face_porosity_profile, graded_layers, graded_water,  # noqa: F401 (re-exported)
                           graded_water_rows, offset_points)
from .tank import box_walls

RHO_W = 1000.0
G = 9.81
DAM = dict(length=0.3, h1=0.3, h2=0.06)      # seepage_fem.DAM: the FEM gate's lab dam
DEFAULT_K = 0.1                               # m/s, seepage_fem.DEFAULT_K
WATER_VISCOSITY = 1e-3                        # Pa s
RESOLUTION = 15           # H1 / dx of make verify (docs/sph_seepage.md: cost; H1/30 behind run_dam(dx=...))
RESOLUTION_QUICK = 10
# Artificial viscosity of the water layer: 0.1 against the pressure noise of the pore water at the
# toes (with 0.02, before the walls followed the water's partial density, toe pore water ran at
# 1 m/s and left through the base; 0.02 has not been re-tried since).
ALPHA_WATER = 0.1


def dupuit_discharge(k, length, h1, h2) -> float:
    """q = k (H1^2 - H2^2) / (2 L), m^2/s per metre (Charny 1951)."""
    return k * (h1 ** 2 - h2 ** 2) / (2 * length)


def dam_time_scale(k, length, h1, h2, porosity=0.4) -> float:
    """t_s = n L^2 / (k H), H = (H1 + H2) / 2 (seepage_failure.md)."""
    return porosity * length ** 2 / (k * 0.5 * (h1 + h2))


@dataclass
class DamSetup:
    P: Particles
    lo: tuple
    hi: tuple
    regions: FlowRegions
    spacing_free: float
    mass: float
    height: float
    reservoir: tuple          # (upstream width, downstream width), m
    counts: dict


def dam_particles(length, h1, h2, dx, params: SoilParams, c0, reservoir=None, layers=3, every=20, graded=False,
                  face_sum=1.0):
    """Particles and flow regions of the rectangular dam (module docstring). ``graded``: the water
    within 3 dx of each soil face (pore water) and the reservoirs (free water) on columns graded
    normal to the face with the sampled porosity (``graded_water``; ``face_sum`` the sampler's,
    ``InterfacePorosity.face_sum``), instead of the two fixed lattices (dx in the soil, s outside,
    (dx + s)/2 apart) whose volumes do not tile the transition (docs/sph_seepage.md)."""
    n = params.porosity
    s = math.sqrt(n) * dx
    m = n * RHO_W * dx * dx
    p0 = RHO_W * c0 ** 2 / 7.0
    Hs = h1 + 2 * dx
    # reservoir widths: whole free-water lattices, at least 10 dx (the regions keep 2h + dx off the soil)
    wr = reservoir if reservoir is not None else max(0.33 * length, 10 * dx)
    n1 = int(math.ceil(wr / s))
    w1 = n1 * s
    w2 = w1
    soil = lattice((0.0, 0.0), (length, Hs), dx)
    hD = np.sqrt(np.maximum(h1 ** 2 - (h1 ** 2 - h2 ** 2) * soil[:, 0] / length, 0.0))
    wet = soil[:, 1] < hD
    pore = soil[wet]
    depth_pore = hD[wet] - pore[:, 1]
    up = lattice((-w1, 0.0), (0.0, math.floor(h1 / s) * s), s)
    down = lattice((length, 0.0), (length + w2, math.floor(h2 / s) * s), s)
    if graded:
        band = 3 * dx
        inner = (pore[:, 0] > band) & (pore[:, 0] < length - band)
        d0 = -(band - 0.5 * dx)
        top = Hs + 2 * dx
        pu, du = graded_water([(0.0, 0.0), (0.0, top)], dx, n, d0, w1, face_sum, side=1.0)
        pd, dd = graded_water([(length, 0.0), (length, top)], dx, n, d0, w2, face_sum, side=-1.0)

        def below(x_):
            return np.sqrt(np.maximum(h1 ** 2 - (h1 ** 2 - h2 ** 2) * np.clip(x_, 0, length) / length, 0.0))

        # each layer's strip top below its level: the points' spacing a is sqrt(n_s / n) dx
        au = np.sqrt(n / face_porosity_profile(dx, n, face_sum)(du)) * dx
        ad = np.sqrt(n / face_porosity_profile(dx, n, face_sum)(dd)) * dx
        pore = np.vstack([pore[inner], pu[(du < 0) & (pu[:, 1] < below(pu[:, 0]))],
                          pd[(dd < 0) & (pd[:, 1] < below(pd[:, 0]))]])
        depth_pore = below(pore[:, 0]) - pore[:, 1]
        up = pu[(du > 0) & (pu[:, 1] + 0.5 * au <= h1 + 1e-12)]
        down = pd[(dd > 0) & (pd[:, 1] + 0.5 * ad <= h2 + 1e-12)]
    walls, normals = box_walls((-w1, 0.0), (length + w2, Hs), dx, layers, open_top=True, top_extra=2 * dx)
    free = np.vstack([up, down])
    rho_free = np.r_[hydrostatic_density(h1 - up[:, 1], RHO_W, p0, G), hydrostatic_density(h2 - down[:, 1], RHO_W, p0, G)]
    rho_pore = n * hydrostatic_density(depth_pore, RHO_W, p0, G)       # Biot: rho_bar = n tait^-1(p_f)
    under_soil = (walls[:, 0] > 0) & (walls[:, 0] < length)
    rho_wall = np.where(under_soil, n * RHO_W, RHO_W)
    x = np.vstack([soil, pore, free, walls])
    kind = np.r_[np.full(len(soil), SOIL), np.full(len(pore) + len(free), WATER), np.full(len(walls), WALL)]
    rho = np.r_[np.full(len(soil), params.rho_bar), rho_pore, rho_free, rho_wall]
    rho0 = np.r_[np.full(len(soil), params.rho_bar), np.full(len(pore), n * RHO_W), np.full(len(free), RHO_W), rho_wall]
    mass = np.r_[np.full(len(soil), params.rho_bar * dx * dx), np.full(len(pore) + len(free), m), rho_wall * dx * dx]
    por = np.r_[np.full(len(soil), n), np.full(len(pore), n), np.ones(len(free)), np.zeros(len(walls))]
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=mass, kind=kind.astype(np.int8), rho0=rho0,
                  normal=np.vstack([np.zeros((len(soil) + len(pore) + len(free), 2)), normals]), porosity=por)
    P.slip[P.kind == WALL] = slip_by_orientation(P.normal[P.kind == WALL])
    # geostatic effective stress under the Dupuit water table (tension positive)
    ys = soil[:, 1]
    syy = -(1 - n) * params.rho_s * G * (Hs - ys) + (1 - n) * RHO_W * G * np.maximum(hD - ys, 0.0)
    st = np.zeros((len(soil), 4))
    st[:, 1] = syy
    st[:, 0] = params.K0 * syy
    st[:, 3] = params.K0 * syy
    P.stress[P.kind == SOIL] = st
    # regions: the outer strips, 2h + dx off the soil faces, columns on the free-water lattice
    gap = int(math.ceil((2 * 1.3 * dx + dx) / s)) * s
    inflow = InflowRegion(-w1, -gap, 0.0, h1, s, m, RHO_W, c0, G)
    outflow = OutflowRegion(length + gap, length + w2, 0.0, h2, s, m, RHO_W, c0, G)
    # Water that got half a spacing into a wall is taken out and counted apart (a numerical leak,
    # reported as leak_mass_rel): at the toes the pore pressure's noise lets a particle into the
    # base now and then, and one that gets through stops the run at the acoustic CFL (both dam runs
    # to 3 t_s did, at 1.3 and 2.5 t_s, without this).
    x_lo, x_hi = -w1 - (layers + 1) * dx, length + w2 + (layers + 1) * dx
    sinks = [OutflowRegion(x_lo, x_hi, -(layers + 1) * dx, 1.0, s, m, y_top=-0.5 * dx, hold_level=False),
             OutflowRegion(x_lo, -w1 - 0.5 * dx, -(layers + 1) * dx, 1.0, s, m, y_top=Hs + 3 * dx, hold_level=False),
             OutflowRegion(length + w2 + 0.5 * dx, x_hi, -(layers + 1) * dx, 1.0, s, m, y_top=Hs + 3 * dx,
                           hold_level=False)]
    regions = FlowRegions([inflow], [outflow], every=every, sinks=sinks)
    lo = (-w1 - (layers + 1) * dx, -(layers + 1) * dx)
    hi = (length + w2 + (layers + 1) * dx, Hs + 0.5 * h1 + 4 * dx)
    counts = {"soil": len(soil), "pore_water": len(pore), "free_water": len(free), "wall": len(walls)}
    return DamSetup(P, lo, hi, regions, s, m, Hs, (w1, w2), counts)


@dataclass
class DamResult:
    correction: str
    dx: float
    k: float
    length: float
    h1: float
    h2: float
    q_dupuit: float
    q_in: float
    q_out: float
    q_sections: list
    discharge_rel_err: float
    steady_rate_mismatch: float
    storage_rate_rel: float    # d(water volume in the soil)/dt over the window / Dupuit q
    leak_mass_rel: float       # water taken out of the walls / water added, over the run
    level_up: float            # mean upstream level over the window from the strip's mass, m
    level_down: float
    time_scale: float
    t_end: float
    window: tuple
    steps: int
    wall_s: float
    n_particles: int
    dt: float
    height: float = 0.0
    snapshot: dict = field(default=None, repr=False)
    history: dict = field(default=None, repr=False)
    sim: object = field(default=None, repr=False)


def initial_water_density(sim, head) -> None:
    """Hydrostatic water under the piezometric level ``head(x)`` with the porosity the run samples:
    rho_bar = n_i tait^-1(rho_w g (head - y)) (Biot, eq. 8 on the intrinsic density), n_i from
    ``InterfacePorosity`` at the initial positions. With the lattice's own porosity (1 or n) a
    water particle within 2h of the soil surface started at an intrinsic density rho_w n_i / n_lattice
    (pressures of +-50 kPa against a hydrostatic 3 kPa; the dam blew up at t = 0.19 s)."""
    P, cfg = sim.particles, sim.config
    nl = sim.neighbour_list()
    # the run's own sampler (its porosity_support), so the initial density matches what it samples
    sampler = next((f for f in sim.rate_functions if isinstance(f, InterfacePorosity)), InterfacePorosity())
    sampler(P, cfg, nl, sim.ws, None, 0.0, sim.stats)
    w = np.flatnonzero(P.kind == WATER)
    g = abs(cfg.gravity[-1])
    depth = head(P.x[w, 0]) - P.x[w, 1]
    P.rho[w] = P.porosity[w] * hydrostatic_density(depth, cfg.rho_water, cfg.p0, g)


def final_snapshot(sim, length, dx, p_soil_by_id) -> dict:
    """Water positions, p_f = ws.p / n (Pa, compression positive) after a fresh evaluation, the
    SPH phreatic line (per soil column of width dx, the top of the pore water (n < 0.7) + dx/2),
    and the window's time-mean p_f at the soil particles (``soil_x``, ``soil_p``)."""
    sim.neighbour_list()
    sim.evaluate_rates(sim.t)
    P = sim.particles
    w = P.kind == WATER
    x = P.x[w].copy()
    pf = sim.ws.p[w] / P.porosity[w]
    in_soil = (x[:, 0] > 0) & (x[:, 0] < length) & (P.porosity[w] < 0.7)
    cols = np.arange(0.5 * dx, length, dx)
    top = []
    for c in cols:
        sel = in_soil & (np.abs(x[:, 0] - c) < 0.5 * dx)
        top.append(x[sel, 1].max() + 0.5 * dx if sel.any() else np.nan)
    soil = P.kind == SOIL
    return {"x": x, "p_f": pf, "in_soil": in_soil, "phreatic": np.column_stack([cols, top]),
            "soil_x": P.x[soil].copy(), "soil_p": p_soil_by_id[P.ids[soil]]}


def section_discharge(P, x_sec, dx, rho_w=RHO_W) -> float:
    """q through the vertical line x = x_sec (m^2/s): sum m_j v_x,j / (rho_w b) over water in the
    band |x - x_sec| < b/2, b = 2 dx (the mass flux rho_bar v_x integrated over the section)."""
    b = 2 * dx
    sel = (P.kind == WATER) & (np.abs(P.x[:, 0] - x_sec) < 0.5 * b)
    return float(np.sum(P.m[sel] * P.v[sel, 0]) / (rho_w * b))


def _level_from_mass(strip, mass):
    """Level at which a reservoir at rest would hold ``mass`` in the strip (bisection)."""
    lo, hi = strip.y_base + 1e-6, strip.level * 1.5
    keep = strip.level
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        strip.level = mid
        if strip.target_mass() < mass:
            lo = mid
        else:
            hi = mid
    strip.level = keep
    return 0.5 * (lo + hi)


def seepage_model(rates: SoilRates, continuity="kernel_sum", wall_continuation=True, interaction=True,
                  transition_drag=True, porosity_support="full") -> list:
    """Rate functions of a seepage run (module docstring, "Model"): the transition's porosity
    and wall densities, the water layer (its continuity in the form ``continuity``, one of
    ``seepage_interface.WATER_CONTINUITY``), the skeleton, the Biot pore water (with the walls'
    continued velocity in the water's continuity where ``wall_continuation``, default: unless the
    continuity is the kernel sum's rate; with the interaction force p_f grad n where
    ``interaction``; the transition's soil fraction centred on the soil's surface line,
    ``porosity_support="full"``, or reaching 1 at the soil's top row, ``"surface"``:
    ``seepage_interface.InterfacePorosity``). docs/sph_seepage.md says which is used and why."""
    wc = WaterContinuity(continuity)
    if wall_continuation is None:
        wall_continuation = continuity != "kernel_sum"
    fns = [InterfacePorosity(porosity_support), physics.water_rates]
    if continuity != "as_correction":
        fns.append(wc)
    fns.append(rates)
    if transition_drag:
        fns.append(TransitionDrag(rates))
    return fns + [PoreWater(rates, model="biot", wall_continuation=wall_continuation, interaction=interaction)]


def _pore_water_of(fns) -> PoreWater:
    return next(f for f in fns if isinstance(f, PoreWater))


@dataclass
class DamRun:
    """A dam run ready to step (``build_dam``): the simulation, its set-up and rate functions."""
    sim: Simulation
    setup: DamSetup
    rates: SoilRates
    pore_water: PoreWater
    head: object              # head(x): the initial piezometric level (Dupuit), m


def build_dam(dx=None, correction="both", k=DEFAULT_K, length=DAM["length"], h1=DAM["h1"], h2=DAM["h2"],
              porosity=0.4, E=1e6, nu=0.25, rho_s=2644.0, every=20, alpha_water=ALPHA_WATER, log=None,
              model_options=None, graded=False) -> DamRun:
    """Particles, regions and simulation of the dam (module docstring) at Dupuit's initial state.
    ``h2 = h1`` gives the same geometry at rest (no flow: a hydrostatic check of the transition).
    ``graded``: the water at the faces on columns graded with the sampled porosity (``dam_particles``)."""
    if not (k > 0 and math.isfinite(k)):
        raise ValueError(f"parameter 'k' must be > 0 (hydraulic conductivity, m/s; got {k!r})")
    if not (0 < h2 <= h1):
        raise ValueError(f"parameter 'h2' must be in (0, h1 = {h1}] (m) (got {h2!r})")
    dx = h1 / RESOLUTION if dx is None else dx
    sp = SoilParams(E=E, nu=nu, rho_s=rho_s, porosity=porosity, k=k, alpha=1.0)
    c0 = 10 * math.sqrt(2 * G * h1)
    face = InterfacePorosity((model_options or {}).get("porosity_support", "full")).face_sum(
        SimpleNamespace(h=1.3 * dx, dx=dx, dim=2))
    setup = dam_particles(length, h1, h2, dx, sp, c0, every=every, graded=graded, face_sum=face)
    rates = SoilRates(sp)
    fns = seepage_model(rates, **(model_options or {}))
    pw = _pore_water_of(fns)
    cfg = SPHConfig(dim=2, dx=dx, dt=1.0, domain_lo=setup.lo, domain_hi=setup.hi, c0=c0, rho_water=RHO_W,
                    viscosity=WATER_VISCOSITY, correction=correction, alpha=alpha_water, gravity=(0.0, -G),
                    density_reinit_every=0)
    c_sig = pw.wave_speed(cfg)
    cfg = cfg.replace(dt=0.2 * cfg.h / c_sig)
    sim = Simulation(setup.P, cfg, rate_functions=fns, wave_speed=c_sig, log=log or (lambda *_: None))

    def head(x):
        return np.where(x < 0, h1, np.where(x > length, h2,
                        np.sqrt(np.maximum(h1 ** 2 - (h1 ** 2 - h2 ** 2) * np.clip(x, 0, length) / length, 0.0))))

    initial_water_density(sim, head)
    return DamRun(sim, setup, rates, pw, head)


def run_dam(dx=None, correction="both", k=DEFAULT_K, length=DAM["length"], h1=DAM["h1"], h2=DAM["h2"],
            porosity=0.4, E=1e6, nu=0.25, rho_s=2644.0, t_end_fraction=3.0, window_fraction=1.0,
            every=20, sample_every=200, alpha_water=ALPHA_WATER, log=None, probe=None,
            model_options=None, graded=False) -> DamResult:
    """Run the dam (module docstring) to ``t_end_fraction`` t_s; rates over the last
    ``window_fraction`` t_s. ``dx`` default h1 / RESOLUTION. ``probe(sim, run)``, if given, is
    called at every history sample (diagnostics)."""
    if not (k > 0 and math.isfinite(k)):
        raise ValueError(f"parameter 'k' must be > 0 (hydraulic conductivity, m/s; got {k!r})")
    if not 0 < window_fraction < t_end_fraction:
        raise ValueError(f"parameter 'window_fraction' must be in (0, t_end_fraction = {t_end_fraction}) "
                         f"(got {window_fraction!r})")
    dx = h1 / RESOLUTION if dx is None else dx
    run = build_dam(dx, correction, k, length, h1, h2, porosity, E, nu, rho_s, every, alpha_water, log,
                    model_options, graded)
    sim, setup, rates, cfg, head = run.sim, run.setup, run.rates, run.sim.config, run.head
    ts = dam_time_scale(k, length, h1, h2, porosity)
    t_end = t_end_fraction * ts
    steps = int(math.ceil(t_end / cfg.dt))
    xs = [0.25 * length, 0.5 * length, 0.75 * length]
    hist = {"t": [], "q_sec": [], "m_up": [], "m_down": [], "m_soil": []}
    inflow, outflow = setup.regions.inflow[0], setup.regions.outflow[0]
    last = [0]
    t_a = t_end - window_fraction * ts
    p_sum = np.zeros(sim.particles.next_id)      # time sums of p_f at soil particles, by id
    p_cnt = [0]

    def sample(s):
        if s.step_count - last[0] < sample_every:
            return
        last[0] = s.step_count
        P = s.particles
        if s.t >= t_a:      # p_f at the skeleton (Shepard of the water, coupling.py), averaged over the window
            soil = P.kind == SOIL
            p_sum[P.ids[soil]] += rates.pore_pressure[soil]
            p_cnt[0] += 1
        if probe is not None:
            probe(s, run)
        hist["t"].append(s.t)
        hist["q_sec"].append([section_discharge(P, x, dx) for x in xs])
        hist["m_up"].append(inflow.mass_in(P))
        hist["m_down"].append(outflow.mass_in(P))
        hist["m_soil"].append(float(P.m[(P.kind == WATER) & (P.x[:, 0] > 0) & (P.x[:, 0] < length)].sum()))
        if log and len(hist["t"]) % 10 == 0:
            w = P.kind == WATER
            log(f"[rectangular_dam {MODEL_NAMES[correction]}] t = {s.t:.3f} s / {t_end:.3f}: added "
                f"{inflow.total:.3f} kg/m, removed {outflow.total:.3f} kg/m, q(L/2) = {hist['q_sec'][-1][1]:.4g} "
                f"m^2/s, max |v_w| {np.abs(P.v[w]).max():.3g} m/s, lowest water y {P.x[w, 1].min():.3g} m")

    wall0 = time.perf_counter()
    setup.regions.run(sim, steps, callback=sample)
    wall_s = time.perf_counter() - wall0
    t_b = sim.t
    q_in = setup.regions.inflow_rate(t_a, t_b) / RHO_W
    q_out = setup.regions.outflow_rate(t_a, t_b) / RHO_W
    t = np.array(hist["t"])
    win = t >= t_a
    q_sec = np.array(hist["q_sec"])[win].mean(axis=0).tolist()
    storage_rate = float(np.polyfit(t[win], np.array(hist["m_soil"])[win], 1)[0]) / RHO_W
    q_ex = dupuit_discharge(k, length, h1, h2)
    q_mean = 0.5 * (q_in + q_out)
    res = DamResult(
        correction=correction, dx=dx, k=k, length=length, h1=h1, h2=h2, q_dupuit=q_ex, q_in=q_in, q_out=q_out,
        q_sections=q_sec, discharge_rel_err=q_in / q_ex - 1.0,
        steady_rate_mismatch=abs(q_in - q_out) / max(abs(q_mean), 1e-300),
        storage_rate_rel=storage_rate / q_ex,
        leak_mass_rel=setup.regions.sink_mass / max(inflow.total, 1e-300),
        level_up=_level_from_mass(inflow, float(np.mean(np.array(hist["m_up"])[win]))),
        level_down=_level_from_mass(outflow, float(np.mean(np.array(hist["m_down"])[win]))),
        time_scale=ts, t_end=t_b, window=(t_a, t_b), steps=sim.step_count, wall_s=wall_s,
        n_particles=sim.particles.n, dt=cfg.dt, height=setup.height, snapshot=final_snapshot(sim, length, dx, p_sum / max(p_cnt[0], 1)),
        history=hist, sim=sim)
    res.history["inflow"] = list(inflow.history)
    res.history["outflow"] = list(outflow.history)
    if log:
        log(f"[rectangular_dam {MODEL_NAMES[correction]}] dx = {dx:g} m: q_in {q_in:.5g}, q_out {q_out:.5g}, "
            f"Dupuit {q_ex:.5g} m^2/s (err {res.discharge_rel_err:+.4f}, in/out mismatch "
            f"{res.steady_rate_mismatch:.4f}); sections {', '.join(f'{v:.4g}' for v in q_sec)}; levels "
            f"{res.level_up:.4f} / {res.level_down:.4f} m; {res.steps} steps, {wall_s:.0f} s")
    return res


def run_standing_bed(dx=0.03, correction="both", depth=0.09, level=0.346, length=0.6, t_end=0.3, porosity=0.4,
                     E=1e6, nu=0.25, rho_s=2644.0, model_options=None, graded=False) -> dict:
    """Standing water over a soil layer (a river bed at rest, no flow): soil [0, L] x [0, depth] with pore
    water on its lattice sites, free water on the s = sqrt(n) dx lattice above it from (dx + s)/2 over
    the soil's top row up to the last whole row below ``level`` (the dike's river over its bed), in a
    box of walls; the seepage model of ``model_options`` (``seepage_model``'s keywords). Truth: p_f =
    rho_w g (level' - y) everywhere, level' the top of the free water's last row. Returns the time-mean
    pore pressure at the soil particles over the run's second half by soil row (away from the side
    walls by 3 dx): ``{"y": rows, "p": means, "p_exact": ..., "level": level'}``."""
    from .tank import box_walls
    n = porosity
    s = math.sqrt(n) * dx
    sp = SoilParams(E=E, nu=nu, rho_s=rho_s, porosity=n, k=1.0, alpha=1.0)
    c0 = 10 * math.sqrt(2 * G * level)
    soil = lattice((0.0, 0.0), (length, depth), dx)
    y0 = soil[:, 1].max() + 0.5 * (dx + s)
    top = y0 - 0.5 * s + math.floor((level - y0 + 0.5 * s) / s) * s
    free = lattice((0.0, y0 - 0.5 * s), (s * math.floor(length / s), top), s)   # >= (dx + s)/2 off the walls
    lev = top
    pore = soil
    if graded:
        from sph.seepage_interface import InterfacePorosity
        face = InterfacePorosity((model_options or {}).get("porosity_support", "full")).face_sum(
            SimpleNamespace(h=1.3 * dx, dx=dx, dim=2))
        rows = graded_water_rows(soil, dx, n, level, face)
        pts = []
        for y, nr in rows:
            k = int(math.floor(length / (math.sqrt(n / nr) * dx)))
            pts += [((i + 0.5) * length / k, y) for i in range(k)]
        pts = np.array(pts)
        pore, free = pts[pts[:, 1] <= soil[:, 1].max() + 1e-9], pts[pts[:, 1] > soil[:, 1].max() + 1e-9]
        lev = rows[-1][0] + 0.5 * math.sqrt(n / rows[-1][1]) * dx
    walls, normals = box_walls((0.0, 0.0), (length, level), dx, 3, open_top=True, top_extra=2 * dx)
    m_w = n * RHO_W * dx * dx
    rho_wall = np.where(walls[:, 1] < depth + 2 * dx, n * RHO_W, RHO_W)
    x = np.vstack([soil, pore, free, walls])
    nw = len(soil) + len(pore) + len(free)
    kind = np.r_[np.full(len(soil), SOIL), np.full(len(pore) + len(free), WATER), np.full(len(walls), WALL)]
    rho = np.r_[np.full(len(soil), sp.rho_bar), np.full(len(pore), n * RHO_W), np.full(len(free), RHO_W), rho_wall]
    m = np.r_[np.full(len(soil), sp.rho_bar * dx * dx), np.full(len(pore) + len(free), m_w), rho_wall * dx * dx]
    por = np.r_[np.full(len(soil) + len(pore), n), np.ones(len(free)), np.zeros(len(walls))]
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=m, kind=kind.astype(np.int8), rho0=rho.copy(),
                  normal=np.vstack([np.zeros((nw, 2)), normals]), porosity=por)
    P.slip[P.kind == WALL] = slip_by_orientation(P.normal[P.kind == WALL])
    syy = -(1 - n) * G * (sp.rho_s - RHO_W) * (depth - soil[:, 1])        # buoyant geostatic, tension positive
    st = np.zeros((len(soil), 4))
    st[:, 1], st[:, 0], st[:, 3] = syy, sp.K0 * syy, sp.K0 * syy
    P.stress[P.kind == SOIL] = st
    rates = SoilRates(sp)
    fns = seepage_model(rates, **(model_options or {}))
    pw = _pore_water_of(fns)
    cfg = SPHConfig(dim=2, dx=dx, dt=1.0, domain_lo=(-4 * dx, -4 * dx), domain_hi=(length + 4 * dx, level + 6 * dx),
                    c0=c0, rho_water=RHO_W, viscosity=WATER_VISCOSITY, correction=correction, alpha=ALPHA_WATER,
                    gravity=(0.0, -G), density_reinit_every=0)
    c_sig = pw.wave_speed(cfg)
    cfg = cfg.replace(dt=0.2 * cfg.h / c_sig)
    sim = Simulation(P, cfg, rate_functions=fns, wave_speed=c_sig, log=lambda *_: None)
    initial_water_density(sim, lambda xx: np.full_like(xx, lev))
    steps = int(math.ceil(t_end / cfg.dt))
    acc = {"p": np.zeros(sim.particles.next_id), "n": 0}

    def sample(sm):
        if sm.step_count > steps // 2 and sm.step_count % 20 == 0:
            so = sm.particles.kind == SOIL
            acc["p"][sm.particles.ids[so]] += rates.pore_pressure[so]
            acc["n"] += 1

    sim.run(steps, callback=sample, every=1)
    Pq = sim.particles
    so = Pq.kind == SOIL
    y0s = Pq.x0[so, 1]
    pm = acc["p"][Pq.ids[so]] / max(acc["n"], 1)
    inner = (Pq.x0[so, 0] > 3 * dx) & (Pq.x0[so, 0] < length - 3 * dx)
    rows = np.unique(np.round(y0s, 9))
    p_rows = np.array([pm[inner & (np.abs(y0s - y) < 1e-6)].mean() for y in rows])
    return {"y": rows, "p": p_rows, "p_exact": RHO_W * G * (lev - rows), "level": lev}


def fem_dam(r: DamResult, element_size=None):
    """FEM steady solve (fem_reference, fixed-mesh method, docs/fem_seepage.md) of the dam of
    ``r``: same L, H1, H2, crest height and k; element size h1 / 40 (-0.1% discharge error)."""
    from fem_reference.mesh import mesh_outline
    from fem_reference.seepage import SeepageMaterial
    from fem_reference.seepage_geometry import rectangular_dam
    from fem_reference.seepage_steady import solve_steady
    outline, bcs = rectangular_dam(r.length, r.h1, r.h2, r.height)
    return solve_steady(mesh_outline(outline, element_size or r.h1 / 40), bcs, SeepageMaterial(k=r.k, porosity=0.4))


def fem_comparison_rows(r: DamResult, fem) -> list[dict]:
    """SPH against the FEM dam: pore pressure (relative L2 against max(p_FEM, 0)) at the soil
    particles, time mean over the window (quantity ``p``), and at the pore-water particles at the
    last step (``p_instant``: the weakly compressible water's acoustic noise in it), phreatic line
    per soil column (mean and max |dy| in dx), FEM discharge against Dupuit (its own error)."""
    from verification.results import metric_row
    m = MODEL_NAMES[r.correction]
    s = r.snapshot

    def rel_l2(pts, p_sph):
        p_fem = fem.pore_pressure_at(pts.T, clip=True)
        ok = np.isfinite(p_fem)
        return float(np.sqrt(np.sum((p_sph[ok] - p_fem[ok]) ** 2) / np.sum(p_fem[ok] ** 2)))

    sel = s["in_soil"]
    rel_inst = rel_l2(s["x"][sel], s["p_f"][sel])
    rel_mean = rel_l2(s["soil_x"], s["soil_p"]) if "soil_p" in s else float("nan")
    pl = s["phreatic"]
    good = np.isfinite(pl[:, 1])
    dist = np.abs(pl[good, 1] - fem.phreatic_y(pl[good, 0])) / r.dx
    c = "rectangular_dam"
    return [metric_row(c, m, "rel_l2_vs_fem", rel_mean, "1", "p"),
            metric_row(c, m, "rel_l2_vs_fem", rel_inst, "1", "p_instant"),
            metric_row(c, m, "phreatic_mean_dist_dx", float(np.mean(dist)), "dx"),
            metric_row(c, m, "phreatic_max_dist_dx", float(np.max(dist)), "dx"),
            metric_row(c, m, "fem_discharge_rel_err", fem.boundary_flow("upstream") / r.q_dupuit - 1.0, "1")]


def dam_rows(r: DamResult) -> list[dict]:
    from verification.results import metric_row
    m = MODEL_NAMES[r.correction]
    c = "rectangular_dam"
    rows = [metric_row(c, m, "discharge_rel_err", r.discharge_rel_err, "1"),
            metric_row(c, m, "steady_rate_mismatch", r.steady_rate_mismatch, "1"),
            metric_row(c, m, "storage_rate_rel", r.storage_rate_rel, "1"),
            metric_row(c, m, "leak_mass_rel", r.leak_mass_rel, "1"),
            metric_row(c, m, "discharge", r.q_in, "m^2/s"),
            metric_row(c, m, "discharge_outflow", r.q_out, "m^2/s"),
            metric_row(c, m, "discharge_dupuit", r.q_dupuit, "m^2/s"),
            metric_row(c, m, "level_rel_err", r.level_up / r.h1 - 1.0, "1", "h1"),
            metric_row(c, m, "level_rel_err", r.level_down / r.h2 - 1.0, "1", "h2"),
            metric_row(c, m, "hydraulic_conductivity", r.k, "m/s"),
            metric_row(c, m, "time_scale", r.time_scale, "s"),
            metric_row(c, m, "t_end", r.t_end, "s"),
            metric_row(c, m, "dx", r.dx, "m"),
            metric_row(c, m, "dt", r.dt, "s"),
            metric_row(c, m, "n_particles", r.n_particles, "1"),
            metric_row(c, m, "wall_s", r.wall_s, "s")]
    for i, q in enumerate(r.q_sections, start=1):
        rows.append(metric_row(c, m, "section_discharge_rel_err", q / r.q_dupuit - 1.0, "1", "q", f"x{i}"))
    return rows


def run_all(quick: bool = False, out_dir=None, log=print) -> list[dict]:
    """The rectangular dam, uncorrected and corrected: dx = H1/15 over 3 t_s, rates over the last
    t_s (quick: H1/10 over 1.5 t_s, rates over the last 0.5 t_s). Figures to ``out_dir`` if given."""
    rows = []
    results = []
    for corr in ("none", "both"):
        kw = dict(dx=DAM["h1"] / RESOLUTION_QUICK, t_end_fraction=1.5, window_fraction=0.5) if quick else {}
        r = run_dam(correction=corr, log=log, **kw)
        results.append(r)
        rows += dam_rows(r)
    fem = fem_dam(results[0])
    for r in results:
        rows += fem_comparison_rows(r, fem)
    if out_dir is not None:
        try:
            from verification.figures_seepage_sph import make_dam_figures
            make_dam_figures(results, Path(out_dir) / "figures")   # the report lists reports/figures
        except Exception as e:   # a figure must not lose the rows
            log(f"[rectangular_dam] figures failed: {e!r}")
    return rows


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--res", type=int, default=None, help="H1/dx")
    ap.add_argument("--correction", default=None)
    ap.add_argument("--t-end", type=float, default=3.0, help="run length / time scale")
    ap.add_argument("--window", type=float, default=1.0, help="rate window (the run's last part) / time scale")
    ap.add_argument("--save", default=None, help="pickle the DamResult (without its simulation) to this path")
    a = ap.parse_args()
    t0 = time.perf_counter()
    if a.res or a.correction:
        res = a.res or RESOLUTION
        r = run_dam(dx=DAM["h1"] / res, correction=a.correction or "both", t_end_fraction=a.t_end,
                    window_fraction=a.window, log=print)
        if a.save:
            import pickle
            r.sim = None
            with open(a.save, "wb") as fh:
                pickle.dump(r, fh)
        rs = dam_rows(r) + fem_comparison_rows(r, fem_dam(r))
    else:
        rs = run_all(a.quick)
    for row in rs:
        print(f"{row['case']},{row['model']},{row['quantity']},{row['section']},{row['metric']},"
              f"{row['value']:.6g},{row['unit']}")
    print(f"# {time.perf_counter() - t0:.1f} s")
