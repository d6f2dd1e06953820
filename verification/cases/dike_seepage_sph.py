"""SPH seepage through the default dike (issue 12, case ``dike_seepage``), against the FEM.

The dike is ``verification.geometry.DikeGeometry`` (the description that feeds the FEM mesh),
the river at ``RIVER_FRACTION`` = 80% of the dike height above the original ground against the
riverside slope, the landside water at the ground (``seepage_fem.seepage_geometry``).

Particles (``dike_particles``): soil and its pore water from ``verification.lattice.dike_particles``
(square lattice of spacing dx; pore water on the soil particles below the description's own
straight phreatic line, river level to the landside toe: a starting guess, not the FEM's line),
the river as free water on the lattice of spacing s = sqrt(n) dx over the river bed and the
riverside slope (every water particle has the mass n rho_w dx^2, as in the rectangular dam of
``seepage_sph``), the walls of the lattice with the left end raised above the river level.

Regions (``sph/flow_regions.py``, set up in ``dike_seepage_setup.py``): an ``InflowRegion`` over the flat river bed (x from the left
wall to the riverside toe less 2h + dx) holds the river level by mass; a ``SurfaceOutflow`` (an
``OutflowRegion`` that takes only free water, sampled porosity >= 0.7, whose centre is more than
dx/4 above the ground surface of the description) over the landside (right of the landside
crest) removes the water that left the soil through the seepage face and the ground beyond
the toe: the landside water is at the ground (p = 0 on the surface, the FEM's condition there).
Water half a spacing inside a wall is taken out as a counted sink (``leak_mass_rel``), as in the
dam.

Model: ``seepage_sph.seepage_model`` with ``MODEL_OPTIONS`` (water.py's own continuity, no
transition drag: the seepage model before 374c060, the one measured): the Biot pore water of
``sph/pore_water.py`` with the free-water / soil transition of ``seepage_interface.InterfacePorosity``,
water viscosity 1e-3 Pa s, initial density
``seepage_sph.initial_water_density`` (hydrostatic under the starting line with the sampled
porosity). Skeleton: linear elastic, E = 1 MPa, nu = 0.25 (the FEM's effective stress uses the
same E, nu; the steady discharge does not depend on E and a stiffer skeleton shortens dt), initial
effective stress the 1D geostatic one under the starting line.

Time scale and k. t_s = n L^2 / (k H) (``seepage_fem.seepage_time_scale``: L from where the river
meets the riverside slope to the landside toe, 0.968 m; H the mean saturated thickness 0.218 m)
is 17.2 s at the FEM's k = 0.1 m/s and 1.72 s at ``DEFAULT_K`` = 1 m/s. The run covers
``t_end_fraction`` t_s and measures over the last ``window_fraction`` t_s. The same k goes to the
FEM (``dike_reference(k=...)``); k is a parameter of ``run_dike``. The price of the large k is
the water's inertia: Darcy's law holds where the pore water's acceleration is small against the
driving gravity; the inertia number (velocity head of the mean pore velocity k i / n over the
head drop) Pi = k^2 dH / (2 g n^2 L^2) is 0.087 at k = 1 m/s (``inertia_number``; 8.7e-4 at
0.1 m/s), so the SPH discharge can be a few % below the inertia-free FEM's for that reason alone.

Spacing. Default dx = foundation depth / 3 = 0.03 m (``default_spacing``; about 550 soil
particles): the foundation an integer number of lattice rows, so the soil's top row volume ends at
the original ground as in the FEM (at 0.02 m the lattice puts a row on the ground line); what this
shared machine affords for both models in make verify (docs/sph_seepage.md, "The dike": cost).
Finer: ``run_dike(dx=0.0225)`` (depth / 4) or the dike's verification spacing ``dx=0.01``.

Transient (``dike_seepage_transient``; docs/sph_seepage.md, "Transient"). The same run records its
phreatic line (``pore_water_top``) at t = 0 and around ``TRANSIENT_FRACTIONS`` t_s (each the mean
over the samples within ``TRANSIENT_WIDTH`` t_s centred on the time, a few lines, no snapshots);
``fem_transient`` runs the FEM transient of this history: initial head the starting straight line
(hydrostatic below it, dry above it, as the SPH's pore water), river and landside levels held from
t = 0 (the SPH river stands at its level from t = 0, held by the inflow region), the run's k, the
specific yield n, the specific storage of the SPH's Biot water and elastic skeleton
(``sph_specific_storage``); ``transient_rows`` compares the lines (``phreatic_distance_dx``).
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from dataclasses import dataclass, field

import numpy as np

from sph.config import SPHConfig
from sph.particles import SOIL, WATER
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams

from ..geometry import DikeGeometry
from ..metrics import rel_l2
from ..sections import sph_section_profiles
from .columns import MODEL_NAMES
from .dike_seepage_setup import (FREE_POROSITY, G, POROSITY, RHO_W, default_spacing, dike_particles,
                                 exit_inertia_number, inertia_number)
from .seepage_fem import RIVER_FRACTION, phreatic_distance_dx, seepage_geometry, seepage_time_scale
from .seepage_sph import (ALPHA_WATER, WATER_VISCOSITY, _level_from_mass, _pore_water_of, final_snapshot,
                          initial_water_density, section_discharge, seepage_model)

DEFAULT_K = 1.0            # m/s (module docstring: t_s = 1.72 s)
E_SKELETON = 1e6           # Pa
NU = 0.25
RHO_S = 2644.0
T_END_FRACTION = 2.0       # run length / t_s (make verify; docs/sph_seepage.md "The dike": cost)
WINDOW_FRACTION = 0.75     # measuring window (the run's last part) / t_s
QUICK = dict(rows=2, t_end_fraction=1.0, window_fraction=0.4)
# Transient: times / t_s of the compared lines (docs/sph_seepage.md, "Transient": the FEM line has
# made 54% of its mean rise at 0.1 t_s, 86% at 0.25, 98% at 0.5, within 1 mm of steady), and the width
# / t_s of the window centred on each time over which the SPH line is averaged (the line jitters by
# the particles' motion; the symmetric mean is the line at the time to second order)
TRANSIENT_FRACTIONS = (0.1, 0.25, 0.5)
TRANSIENT_WIDTH = 0.04
SECTION_QUANTITIES = ("p", "syy_eff", "syy")
# The dam's seepage model with water.py's own continuity and without the transition drag, i.e. the
# model before 374c060 (the rate functions [InterfacePorosity, water_rates, SoilRates, PoreWater("biot")]):
# the one measured here (docs/sph_seepage.md, "The dike"). With seepage_model's defaults (kernel-sum
# continuity, transition drag) the corrected default run stopped on the acoustic CFL at t = 1.43 s
# (a water particle near 10 m/s); model_options={} runs those defaults.
MODEL_OPTIONS = dict(continuity="as_correction", transition_drag=False)


def pore_water_top(P, xc, dx, n_free=FREE_POROSITY) -> np.ndarray:
    """The SPH phreatic line on the vertical lines ``xc``: the highest pore-water particle
    (sampled porosity < ``n_free``) within dx/2 of the line, plus dx/2 (the top of its volume,
    where the hydrostatic p of the particle's column reaches 0); NaN where a line has none.
    The definition of ``seepage_sph.final_snapshot`` (dam), on given lines."""
    w = (P.kind == WATER) & (P.porosity < n_free)
    x, y = P.x[w, 0], P.x[w, 1]
    col = np.floor((x - (xc[0] - 0.5 * dx)) / dx).astype(int)
    ok = (col >= 0) & (col < len(xc))
    top = np.full(len(xc), -np.inf)
    np.maximum.at(top, col[ok], y[ok])
    top[~np.isfinite(top)] = np.nan
    return top + 0.5 * dx


@dataclass
class DikeSPHResult:
    correction: str
    dx: float
    k: float
    geometry: DikeGeometry
    q_in: float                # inflow region's rate over the window / rho_w, m^2/s
    q_out: float               # outflow region's rate over the window / rho_w
    q_sections: list           # time-mean section discharges at sections 1-3 over the window
    phreatic: np.ndarray       # (m, 2) window time mean of pore_water_top on the lines
    phreatic_drift_dx: float   # max |line of the window's 2nd half - 1st half| / dx
    profiles: object           # section profiles (sections.sph_section_profiles), window means
    time_scale: float
    t_end: float
    window: tuple
    steps: int
    wall_s: float
    n_particles: int
    dt: float
    leak_mass_rel: float
    river_level_mean: float    # mean level of the inflow strip over the window (from its mass), m
    inertia: float
    snapshot: dict = field(default=None, repr=False)
    history: dict = field(default=None, repr=False)
    transient: dict = field(default=None, repr=False)   # recorded lines (run_dike: "transient")


def transient_label(fraction: float) -> str:
    """Section label of a transient row: the time as a fraction of t_s, e.g. 't0.25ts'."""
    return f"t{fraction:g}ts"


def run_dike(dx=None, correction="both", k=DEFAULT_K, geometry: DikeGeometry | None = None,
             river_fraction=RIVER_FRACTION, E=E_SKELETON, nu=NU, porosity=POROSITY, rho_s=RHO_S,
             t_end_fraction=T_END_FRACTION, window_fraction=WINDOW_FRACTION, t_end=None, every=20,
             sample_every=200, alpha_water=ALPHA_WATER, model_options=None, log=None,
             transient_fractions=TRANSIENT_FRACTIONS, transient_width=TRANSIENT_WIDTH) -> DikeSPHResult:
    """Run the seepage dike (module docstring) to ``t_end_fraction`` t_s (or ``t_end`` s where the
    river is at the ground and there is no flow); rates and means over the last
    ``window_fraction`` t_s (of ``t_end`` where ``t_end`` is given). ``model_options``: keyword
    arguments of ``seepage_sph.seepage_model`` (default ``MODEL_OPTIONS``; ``{}`` its defaults).
    ``transient_fractions``: times / t_s at which the phreatic line is recorded (mean over the
    samples within ``transient_width`` t_s centred on each; a time whose window is not inside the
    run is skipped), with the line at t = 0, in ``result.transient`` (``labels``, ``times``,
    ``lines``, ``samples``, ``initial``)."""
    if not (isinstance(k, (int, float)) and math.isfinite(k) and k > 0):
        raise ValueError(f"parameter 'k' must be > 0 (hydraulic conductivity, m/s; got {k!r})")
    if correction not in MODEL_NAMES:
        raise ValueError(f"parameter 'correction' must be one of {sorted(MODEL_NAMES)} (got {correction!r})")
    g = seepage_geometry(geometry, river_fraction)
    dx = default_spacing(g) if dx is None else float(dx)
    if not (math.isfinite(dx) and 0 < dx <= g.foundation_depth / 2):
        raise ValueError(f"parameter 'dx' must be in (0, foundation_depth / 2 = {g.foundation_depth / 2}] m "
                         f"(got {dx!r})")
    flow = g.river_level > g.landside_water_level
    ts = seepage_time_scale(g, k, porosity) if flow else float("nan")
    if t_end is None:
        if not flow:
            raise ValueError("parameter 't_end' (s) is needed when the river is at the landside level "
                             "(no flow, no seepage time scale)")
        t_end = t_end_fraction * ts
        window = window_fraction * ts
    else:
        window = window_fraction * t_end
    if not 0 < window < t_end:
        raise ValueError(f"parameter 'window_fraction' must give a window in (0, t_end = {t_end:g} s) "
                         f"(got {window:g} s)")
    fr_tr = tuple(float(f) for f in transient_fractions)
    if not all(math.isfinite(f) and f > 0 for f in fr_tr) or list(fr_tr) != sorted(set(fr_tr)):
        raise ValueError(f"parameter 'transient_fractions' must be increasing numbers > 0 (times / t_s; "
                         f"got {transient_fractions!r})")
    if not (math.isfinite(transient_width) and 0 < transient_width <= (fr_tr[0] if fr_tr else 1.0)):
        raise ValueError(f"parameter 'transient_width' must be in (0, first transient fraction] (t_s; "
                         f"got {transient_width!r})")
    sp = SoilParams(E=E, nu=nu, rho_s=rho_s, porosity=porosity, k=k, alpha=1.0)
    c0 = 10 * math.sqrt(2 * G * max(g.river_level, g.foundation_depth))
    setup = dike_particles(g, dx, sp, c0, every=every, porosity_support=(
        MODEL_OPTIONS if model_options is None else model_options).get("porosity_support", "full"))
    rates = SoilRates(sp)
    # the seepage model of the rectangular dam (seepage_sph.seepage_model: the transition's porosity
    # and wall densities, the water's continuity, the skeleton, the transition drag, Biot pore water)
    fns = seepage_model(rates, **(MODEL_OPTIONS if model_options is None else model_options))
    pw = _pore_water_of(fns)
    cfg = SPHConfig(dim=2, dx=dx, dt=1.0, domain_lo=setup.lo, domain_hi=setup.hi, c0=c0, rho_water=RHO_W,
                    viscosity=WATER_VISCOSITY, correction=correction, alpha=alpha_water, gravity=(0.0, -G),
                    density_reinit_every=0)
    c_sig = pw.wave_speed(cfg)
    cfg = cfg.replace(dt=0.2 * cfg.h / c_sig)
    sim = Simulation(setup.P, cfg, rate_functions=fns, wave_speed=c_sig, log=log or (lambda *_: None))
    head = g.water_table_y
    initial_water_density(sim, head)
    steps = int(math.ceil(t_end / cfg.dt))
    t_a = t_end - window
    t_mid = t_end - 0.5 * window
    # lines on the soil lattice's columns (centres (i + 1/2) dx): a band of width dx centred between
    # two columns caught one or the other as particles jittered, and lost a column's top row
    xc = (np.arange(math.floor(g.x_riverside_toe / dx), math.ceil(g.x_landside_toe / dx)) + 0.5) * dx
    nid = sim.particles.next_id
    acc = {"p": np.zeros(nid), "s": np.zeros((nid, 4)), "n": [0],
           "top": [np.zeros(len(xc)), np.zeros(len(xc))], "top_n": [np.zeros(len(xc)), np.zeros(len(xc))]}
    hist = {"t": [], "q_sec": [], "m_river": [], "m_water": []}
    # transient lines: [sum, count] per column and the sampled times, per stated time (flow only)
    t_tr = [f * ts for f in fr_tr if (f + 0.5 * transient_width) * ts <= t_end] if flow else []
    half_w = 0.5 * transient_width * ts if flow else 0.0
    tr_acc = [[np.zeros(len(xc)), np.zeros(len(xc)), []] for _ in t_tr]
    line0 = np.minimum(pore_water_top(sim.particles, xc, dx), g.ground_surface_y(xc))
    inflow = setup.regions.inflow[0] if setup.regions.inflow else None
    outflow = setup.regions.outflow[0]
    last = [0]
    xs_sec = list(g.section_x)

    def sample(s):
        for (tk, a) in zip(t_tr, tr_acc):
            if abs(s.t - tk) <= half_w:
                top = pore_water_top(s.particles, xc, dx)
                ok = np.isfinite(top)
                a[0][ok] += top[ok]
                a[1][ok] += 1
                a[2].append(s.t)
        if s.step_count - last[0] < sample_every:
            return
        last[0] = s.step_count
        P = s.particles
        if s.t >= t_a:
            soil = P.kind == SOIL
            ids = P.ids[soil]
            acc["p"][ids] += rates.pore_pressure[soil]
            acc["s"][ids] += P.stress[soil]
            acc["n"][0] += 1
            top = pore_water_top(P, xc, dx)
            half = int(s.t >= t_mid)
            ok = np.isfinite(top)
            acc["top"][half][ok] += top[ok]
            acc["top_n"][half][ok] += 1
        hist["t"].append(s.t)
        hist["q_sec"].append([section_discharge(P, x, dx) for x in xs_sec])
        hist["m_river"].append(inflow.mass_in(P) if inflow else 0.0)
        hist["m_water"].append(float(P.m[P.kind == WATER].sum()))
        if log and len(hist["t"]) % 10 == 0:
            w = P.kind == WATER
            log(f"[dike_seepage {MODEL_NAMES[correction]}] t = {s.t:.3f} s / {t_end:.3f}: added "
                f"{inflow.total if inflow else 0.0:.3f} kg/m, removed {outflow.total:.3f} kg/m, sink "
                f"{setup.regions.sink_mass:.3f} kg/m, q(sections) = "
                f"{', '.join(f'{v:.4g}' for v in hist['q_sec'][-1])} m^2/s, max |v_w| {np.abs(P.v[w]).max():.3g} m/s")

    m_water_start = float(sim.particles.m[sim.particles.kind == WATER].sum())
    wall0 = time.perf_counter()
    setup.regions.run(sim, steps, callback=sample)
    wall_s = time.perf_counter() - wall0
    t_b = sim.t
    q_in = setup.regions.inflow_rate(t_a, t_b) / RHO_W if inflow else 0.0
    q_out = setup.regions.outflow_rate(t_a, t_b) / RHO_W
    t = np.array(hist["t"])
    win = t >= t_a
    q_sec = np.array(hist["q_sec"])[win].mean(axis=0).tolist()
    cnt = max(acc["n"][0], 1)
    # the dam's final snapshot (a fresh evaluation: water p_f = ws.p / n at the last step) with the
    # window-mean p at the soil particles; the rest taken in the same (final) particle order
    snapshot = final_snapshot(sim, g.foundation_width, dx, acc["p"] / cnt)
    P = sim.particles
    soil = P.kind == SOIL
    s_mean = acc["s"][P.ids[soil]] / cnt
    profiles = sph_section_profiles(xs_sec, g.ground_surface_y, P.x0[soil], P.m[soil] / P.rho[soil], s_mean,
                                    snapshot["soil_p"], cfg.h)
    tops = [np.where(n_ > 0, s_ / np.maximum(n_, 1), np.nan) for s_, n_ in zip(acc["top"], acc["top_n"])]
    tot_n = acc["top_n"][0] + acc["top_n"][1]
    line = np.where(tot_n > 0, (acc["top"][0] + acc["top"][1]) / np.maximum(tot_n, 1), np.nan)
    # where the water's top is above the ground (the river over the slope) the line is the surface
    line = np.minimum(line, g.ground_surface_y(xc))
    ok = np.isfinite(line)
    phreatic = np.column_stack([xc[ok], line[ok]])
    d = np.abs(tops[1] - tops[0])
    drift = float(np.nanmax(d) / dx) if np.any(np.isfinite(d)) else float("nan")
    w = P.kind == WATER
    snapshot.update({"v": P.v[w].copy(), "porosity": P.porosity[w].copy(), "soil_x0": P.x0[soil].copy(),
                     "soil_s": s_mean})
    res = DikeSPHResult(
        correction=correction, dx=dx, k=k, geometry=g, q_in=q_in, q_out=q_out, q_sections=q_sec,
        phreatic=phreatic, phreatic_drift_dx=drift, profiles=profiles, time_scale=ts, t_end=t_b,
        window=(t_a, t_b), steps=sim.step_count, wall_s=wall_s, n_particles=sim.particles.n, dt=cfg.dt,
        leak_mass_rel=setup.regions.sink_mass / max(inflow.total if inflow else 0.0, 1e-300) if inflow else 0.0,
        river_level_mean=_level_from_mass(inflow, float(np.mean(np.array(hist["m_river"])[win]))) if inflow
        else float(g.river_level),
        inertia=inertia_number(g, k, porosity) if flow else 0.0, snapshot=snapshot, history=hist)
    res.history["inflow"] = list(inflow.history) if inflow else []
    res.history["outflow"] = list(outflow.history)
    res.history["sink_mass"] = setup.regions.sink_mass
    res.history["counts"] = setup.counts
    res.history["m_water_start"] = m_water_start
    res.history["m_water_end"] = float(P.m[w].sum())
    res.history["n_end"] = int(P.n)
    res.history["params"] = dict(E=E, nu=nu, rho_s=rho_s, porosity=porosity, c0=c0)

    def _line(top):
        top = np.minimum(top, g.ground_surface_y(xc))    # over the slope under the river: the surface
        ok = np.isfinite(top)
        return np.column_stack([xc[ok], top[ok]])

    done = [j for j, a in enumerate(tr_acc) if len(a[2])]
    res.transient = {"fractions": [fr_tr[j] for j in done], "labels": [transient_label(fr_tr[j]) for j in done],
                     "times": [t_tr[j] for j in done], "t_mean": [float(np.mean(tr_acc[j][2])) for j in done],
                     "samples": [len(tr_acc[j][2]) for j in done],
                     "lines": [_line(np.where(tr_acc[j][1] > 0, tr_acc[j][0] / np.maximum(tr_acc[j][1], 1), np.nan))
                               for j in done],
                     "initial": _line(line0), "width": transient_width * ts if flow else 0.0}
    if log:
        log(f"[dike_seepage {MODEL_NAMES[correction]}] dx = {dx:g} m, k = {k:g} m/s: q_in {q_in:.5g}, q_out "
            f"{q_out:.5g} m^2/s; sections {', '.join(f'{v:.4g}' for v in q_sec)}; {res.steps} steps, {wall_s:.0f} s")
    return res


FEM_ELEMENT_SIZE = 0.01     # m: the FEM seepage case's comparison mesh (< 0.5% change to 0.005 m)


def fem_reference(r: DikeSPHResult, element_size=FEM_ELEMENT_SIZE):
    """The FEM steady seepage and stress (``seepage_fem.dike_reference``) at the run's k, E, nu,
    porosity, densities and levels, on the FEM seepage case's comparison mesh."""
    from fem_reference.dike import SoilParameters

    from .seepage_fem import dike_reference
    sp = r.history.get("params", {})
    params = SoilParameters(E=sp.get("E", E_SKELETON), nu=sp.get("nu", NU), grain_density=sp.get("rho_s", RHO_S),
                            porosity=sp.get("porosity", POROSITY), water_density=RHO_W, g=G)
    return dike_reference(r.geometry, k=r.k, element_size=element_size, params=params, river_fraction=None)


def sph_specific_storage(params: dict, rho_w=RHO_W, g=G) -> float:
    """S_s (1/m) of the SPH's saturated zone: Biot's storage law of the "biot" pore water
    (sph/pore_water.py: (n / K_f) dp_f/dt = -div q - div v_s, incompressible grains) with the water's
    modulus K_f = rho_w c0^2 (the Tait EOS at rest) and the elastic skeleton's 1D (oedometric)
    compressibility m_v = (1 + nu)(1 - 2 nu) / (E (1 - nu)): S_s = rho_w g (n / K_f + m_v)."""
    n, E, nu, c0 = params["porosity"], params["E"], params["nu"], params["c0"]
    return rho_w * g * (n / (rho_w * c0 ** 2) + (1 + nu) * (1 - 2 * nu) / (E * (1 - nu)))


@dataclass
class DikeTransientFEM:
    """FEM transient of an SPH run's history (``fem_transient``): snapshots (``SeepageResult``) at
    ``times`` (s; labels ``labels``), the steady reference it starts from the mesh of, the
    material (k, S_y = n, S_s), the river level held from t = 0."""
    result: object
    times: list
    labels: list
    steady: object
    material: object
    solve_s: float

    def at(self, label: str):
        return self.result.at(self.times[self.labels.index(label)])

    def phreatic_range(self, label: str) -> tuple[float, float]:
        """From the river on the riverside slope (held level) to the exit point at that time (the
        landside toe while no water leaves through the slope)."""
        g = self.steady.geometry
        x_in = g.x_riverside_toe + g.riverside_slope * (g.river_level - g.foundation_depth)
        ex = self.at(label).exit_point()
        return x_in, (g.x_landside_toe if ex is None else float(ex[0]))

    def phreatic_line(self, label: str, n: int = 201) -> np.ndarray:
        from fem_reference.dike import ground_y
        out = self.steady.outline
        return self.at(label).phreatic_line(self.phreatic_range(label), n, ground=lambda x: ground_y(out, x))


def fem_transient(r: DikeSPHResult, ref=None, element_size=FEM_ELEMENT_SIZE, refine=1) -> DikeTransientFEM:
    """The FEM transient with the SPH run's own history (module docstring, "Transient"): on the
    mesh of the steady reference ``ref`` (default ``fem_reference(r, element_size)``), initial head
    h0 = the starting straight line ``geometry.water_table_y(x)`` (the SPH's pore water is
    hydrostatic below it and absent above it: the FEM's psi = h0 - y < 0 there is dry), the river
    and landside heads held from t = 0, k = r.k, S_y = n, S_s = ``sph_specific_storage``; steps
    t_s / (200 r) growing by 1.05^(1/r) up to t_s / (50 r), r = ``refine``, hitting the recorded
    times (r = 1 -> 2 moves the line by < 0.2 mm at element 0.01 m, docs/sph_seepage.md)."""
    from fem_reference.seepage import SeepageMaterial
    from fem_reference.seepage_transient import solve_transient, time_grid
    tr = r.transient or {}
    if not tr.get("times"):
        raise ValueError("parameter 'r' has no recorded transient lines (run_dike's transient_fractions "
                         "within its run)")
    ref = ref if ref is not None else fem_reference(r, element_size)
    st = ref.steady
    sp = r.history["params"]
    m0 = st.material
    mat = SeepageMaterial(k=m0.k, porosity=m0.porosity, residual=m0.residual, band=m0.band,
                          band_position=m0.band_position, specific_yield=sp["porosity"],
                          specific_storage=sph_specific_storage(sp), water_density=m0.water_density, g=m0.g)
    ts = r.time_scale
    times = list(tr["times"])
    steps = time_grid(max(times), ts / (200 * refine), growth=1.05 ** (1.0 / refine), dt_max=ts / (50 * refine),
                      include=times)
    t0 = time.perf_counter()
    h0 = r.geometry.water_table_y(st.mesh.p[0])
    res = solve_transient(st.mesh, st.bcs, mat, steps, output_times=times, h0=h0, op=st.op)
    return DikeTransientFEM(res, times, list(tr["labels"]), ref, mat, time.perf_counter() - t0)


def mean_rise_fraction(y, geometry, steady) -> float:
    """How far a phreatic line ``y(x)`` has come from the starting line towards the FEM steady one:
    mean(y - y_start) / mean(y_steady - y_start) over the steady line's range (0 at the start, 1
    steady); y_start = min(water table, ground)."""
    x = np.linspace(*steady.phreatic_range(), 201)
    start = np.minimum(geometry.water_table_y(x), geometry.ground_surface_y(x))
    return float(np.nanmean(np.asarray(y(x), float) - start) / np.nanmean(np.asarray(steady.phreatic_y(x)) - start))


def transient_rows(r: DikeSPHResult, tref: DikeTransientFEM, case: str = "dike_seepage_transient") -> list[dict]:
    """Per recorded time (section = its label, ``transient_label``): ``phreatic_max_dist_dx`` and
    ``phreatic_mean_dist_dx`` of the SPH line from the FEM transient's line at that time, over the
    FEM line's range then (``phreatic_distance_dx``), and the line's ``mean_rise_fraction`` (against
    the FEM's in ``fem_transient_rows``: a lag shows there); section ``t0``: the starting lines (the
    SPH's particle line against the FEM's h0 line, the same straight line up to the lattice's dx/2)."""
    from ..results import metric_row
    m = MODEL_NAMES[r.correction]
    tr = r.transient
    g = r.geometry
    x_in = g.x_riverside_toe + g.riverside_slope * (g.river_level - g.foundation_depth)
    mean0, max0 = phreatic_distance_dx(lambda x: np.minimum(g.water_table_y(x), g.ground_surface_y(x)),
                                       tr["initial"], r.dx, x_range=(x_in, g.x_landside_toe))
    rows = [metric_row(case, m, "phreatic_max_dist_dx", max0, "dx", "", "t0"),
            metric_row(case, m, "phreatic_mean_dist_dx", mean0, "dx", "", "t0")]
    for lab, line, n_s in zip(tr["labels"], tr["lines"], tr["samples"]):
        mean_d, max_d = phreatic_distance_dx(tref.at(lab).phreatic_y, line, r.dx, x_range=tref.phreatic_range(lab))
        rise = mean_rise_fraction(lambda x: np.interp(x, line[:, 0], line[:, 1]), g, tref.steady)
        rows += [metric_row(case, m, "phreatic_max_dist_dx", max_d, "dx", "", lab),
                 metric_row(case, m, "phreatic_mean_dist_dx", mean_d, "dx", "", lab),
                 metric_row(case, m, "mean_rise_fraction", rise, "1", "", lab),
                 metric_row(case, m, "line_samples", n_s, "1", "", lab)]
    return rows


def fem_transient_rows(tref: DikeTransientFEM, dx: float, case: str = "dike_seepage_transient") -> list[dict]:
    """The FEM side: each time (s), how far the FEM line has moved from the starting line by then
    (max, in the SPH's dx: the score of a line that stood still), S_s, the solve's water balance."""
    from ..results import metric_row
    g = tref.steady.geometry
    rows = [metric_row(case, "fem", "specific_storage", tref.material.ss, "1/m"),
            metric_row(case, "fem", "specific_yield", tref.material.sy, "1"),
            metric_row(case, "fem", "start_mass_balance_rel_err", tref.result.mass_balance_rel_err, "1"),
            metric_row(case, "fem", "start_solve_s", tref.solve_s, "s")]
    for lab, t in zip(tref.labels, tref.times):
        x = np.linspace(*tref.phreatic_range(lab), 201)
        shift = np.nanmax(np.abs(tref.at(lab).phreatic_y(x) - np.minimum(g.water_table_y(x), g.ground_surface_y(x))))
        rows += [metric_row(case, "fem", "time", t, "s", "", lab),
                 metric_row(case, "fem", "phreatic_shift_from_start_dx", shift / dx, "dx", "", lab),
                 metric_row(case, "fem", "mean_rise_fraction", mean_rise_fraction(tref.at(lab).phreatic_y, g,
                                                                                  tref.steady), "1", "", lab)]
    return rows


def comparison_rows(r, ref, case: str = "dike_seepage") -> list[dict]:
    """The acceptance rows of ``r`` (a ``DikeSPHResult`` or anything with its fields ``correction,
    dx, q_in, q_out, phreatic, profiles``) against the FEM reference ``ref`` (``discharge``,
    ``phreatic_y``, ``phreatic_range()``, ``section_profiles()``):

    - ``discharge_rel_err_vs_fem`` = q_in / q_FEM - 1 (inflow region's rate over the window);
    - ``phreatic_mean_dist_dx`` / ``phreatic_max_dist_dx``: |y_SPH - y_FEM| / dx over the FEM line's
      range (river on the riverside slope to the exit point), ``seepage_fem.phreatic_distance_dx``;
    - ``steady_rate_mismatch`` = |q_in - q_out| / ((q_in + q_out) / 2) over the window;
    - per section s: ``p``, ``syy_eff``, ``syy`` ``rel_l2_vs_fem`` on the FEM's section points (SPH
      profile interpolated linearly in y; ``metrics.rel_l2``)."""
    from ..results import metric_row
    m = MODEL_NAMES[r.correction]
    q_fem = float(ref.discharge)
    mean_d, max_d = phreatic_distance_dx(ref.phreatic_y, r.phreatic, r.dx, x_range=ref.phreatic_range())
    q_mean = 0.5 * (r.q_in + r.q_out)
    rows = [metric_row(case, m, "discharge_rel_err_vs_fem", r.q_in / q_fem - 1.0, "1"),
            metric_row(case, m, "phreatic_mean_dist_dx", mean_d, "dx"),
            metric_row(case, m, "phreatic_max_dist_dx", max_d, "dx"),
            metric_row(case, m, "steady_rate_mismatch", abs(r.q_in - r.q_out) / max(abs(q_mean), 1e-300), "1")]
    fp = ref.section_profiles()
    sp = r.profiles
    for s in (1, 2, 3):
        f = fp[fp.section.astype(str) == str(s)].sort_values("y")
        a = sp[sp.section.astype(str) == str(s)].sort_values("y")
        for q in SECTION_QUANTITIES:
            v = np.interp(f["y"].to_numpy(), a["y"].to_numpy(), a[q].to_numpy(), left=np.nan, right=np.nan)
            rows.append(metric_row(case, m, "rel_l2_vs_fem", rel_l2(v, f[q].to_numpy()), "1", q, s))
    return rows


def run_rows(r: DikeSPHResult, ref) -> list[dict]:
    """Run figures beside the acceptance rows: discharges, levels, costs, section discharges."""
    from ..results import metric_row
    m = MODEL_NAMES[r.correction]
    c = "dike_seepage"
    rows = [metric_row(c, m, "discharge", r.q_in, "m^2/s"),
            metric_row(c, m, "discharge_outflow", r.q_out, "m^2/s"),
            metric_row(c, m, "discharge_fem", float(ref.discharge), "m^2/s"),
            metric_row(c, m, "outflow_rel_err_vs_fem", r.q_out / float(ref.discharge) - 1.0, "1"),
            metric_row(c, m, "phreatic_drift_dx", r.phreatic_drift_dx, "dx"),
            metric_row(c, m, "leak_mass_rel", r.leak_mass_rel, "1"),
            metric_row(c, m, "river_level_rel_err", r.river_level_mean / r.geometry.river_level - 1.0, "1"),
            metric_row(c, m, "hydraulic_conductivity", r.k, "m/s"),
            metric_row(c, m, "time_scale", r.time_scale, "s"),
            metric_row(c, m, "inertia_number", r.inertia, "1"),
            metric_row(c, m, "exit_inertia_number", exit_inertia_number(r.geometry, r.k), "1"),
            metric_row(c, m, "t_end", r.t_end, "s"),
            metric_row(c, m, "window_start", r.window[0], "s"),
            metric_row(c, m, "dx", r.dx, "m"),
            metric_row(c, m, "dt", r.dt, "s"),
            metric_row(c, m, "steps", r.steps, "1"),
            metric_row(c, m, "n_particles", r.n_particles, "1"),
            metric_row(c, m, "wall_s", r.wall_s, "s")]
    for i, (x, q) in enumerate(zip(r.geometry.section_x, r.q_sections), start=1):
        rows.append(metric_row(c, m, "section_discharge_rel_err_vs_fem",
                               q / float(ref.discharge_through(x)) - 1.0, "1", "q", i))
    return rows


def run_all(quick: bool = False, out_dir=None, log=print, k: float = DEFAULT_K, dx=None,
            geometry: DikeGeometry | None = None, corrections=("none", "both"), ablation=False) -> list[dict]:
    """``dike_seepage``, uncorrected and corrected (``corrections``), against the FEM at the same k:
    dx = foundation depth / 3 over 2 t_s, rates and means over the last 0.75 t_s (quick: depth / 2
    over 1 t_s, the last 0.4 t_s); ``dx`` another spacing; with the transient rows of the same runs against
    ``fem_transient``. Figures to ``out_dir`` if given. ``ablation`` is accepted and unused
    (the runner's keyword; there is no ablation model)."""
    g0 = seepage_geometry(geometry)
    if quick:
        kw = dict(dx=dx or default_spacing(g0, QUICK["rows"]), t_end_fraction=QUICK["t_end_fraction"],
                  window_fraction=QUICK["window_fraction"])
    else:
        kw = dict(dx=dx)
    results = [run_dike(correction=c, k=k, geometry=geometry, log=log, **kw) for c in corrections]
    ref = fem_reference(results[0])
    rows = []
    for r in results:
        rows += comparison_rows(r, ref) + run_rows(r, ref)
    tref = None
    if results[0].transient and results[0].transient["times"]:
        # the FEM transient of the runs' common history (same start, levels, k, n, storage); a
        # failed transient solve must not lose the steady rows (its checks then read "not run")
        try:
            tref = fem_transient(results[0], ref)
            rows += fem_transient_rows(tref, results[0].dx)
            for r in results:
                rows += transient_rows(r, tref)
        except Exception as e:
            tref = None
            log(f"[dike_seepage] FEM transient failed: {e!r}")
    if out_dir is not None:
        try:
            from ..figures_dike_seepage import make_dike_seepage_figures
            make_dike_seepage_figures(results, ref, Path(out_dir) / "figures", transient=tref)   # the report lists reports/figures
        except Exception as e:   # a figure must not lose the rows
            log(f"[dike_seepage] figures failed: {e!r}")
    return rows


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--dx", type=float, default=None, help="particle spacing, m (default foundation depth / 3)")
    ap.add_argument("--k", type=float, default=DEFAULT_K, help="hydraulic conductivity, m/s")
    ap.add_argument("--correction", default=None, help="one model only: none or both")
    ap.add_argument("--t-end", type=float, default=T_END_FRACTION, help="run length / time scale")
    ap.add_argument("--window", type=float, default=WINDOW_FRACTION, help="window (the run's last part) / t_s")
    ap.add_argument("--out", default=None, help="figures folder")
    a = ap.parse_args()
    t0 = time.perf_counter()
    if a.correction:
        r = run_dike(dx=a.dx, correction=a.correction, k=a.k, t_end_fraction=a.t_end, window_fraction=a.window,
                     log=print)
        ref = fem_reference(r)
        rs = comparison_rows(r, ref) + run_rows(r, ref)
        tref = fem_transient(r, ref) if r.transient["times"] else None
        if tref is not None:
            rs += fem_transient_rows(tref, r.dx) + transient_rows(r, tref)
        if a.out:
            from verification.figures_dike_seepage import make_dike_seepage_figures
            make_dike_seepage_figures([r], ref, a.out, transient=tref)
    else:
        rs = run_all(a.quick, a.out, k=a.k, dx=a.dx)
    for row in rs:
        print(f"{row['case']},{row['model']},{row['quantity']},{row['section']},{row['metric']},"
              f"{row['value']:.6g},{row['unit']}")
    print(f"# {time.perf_counter() - t0:.1f} s")
