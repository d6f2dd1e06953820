"""The seepage variants of a study (issue 12, "Studies"): admission, step estimate, tasks, rows.

A study variant whose water is not a horizontal table (``river_level`` above
``landside_water_level``) is a seepage state: ``verification.study`` runs it as the
``dike_seepage`` case, the FEM steady seepage reference (``seepage_fem.dike_reference``, the
variant's own levels) against the SPH seepage dike (``dike_seepage_sph.run_dike``), with the
case's comparison rows (``dike_seepage_sph.comparison_rows``, ``run_rows``).

``plan_seepage`` admits a variant before any work, or raises :class:`SeepageRefused` saying why
no engine here can make it steady:

- the river at or below the landside water: no flow (the horizontal table of ``dike_groundwater``);
- a freeboard (crest level - river level) under one particle spacing, or a river at the crest:
  overtopping, no seepage state (the free water's top particles reach the crest);
- the landside water below the original ground: the SPH case holds the landside water at the
  ground (its surface outflow takes the water that leaves the soil), so it cannot run that state;
- the river less than two free-water rows (2 sqrt(n) dx) above the ground: no river particles to
  hold by the inflow region;
- the inertia number Pi = k^2 dH / (2 g n^2 L^2) (``dike_seepage_setup.inertia_number``: the
  velocity head of the mean pore velocity over the head drop) above ``MAX_INERTIA`` = 0.1: Darcy's
  law, which the FEM solves, leaves out the water's inertia; to first order it takes a fraction
  Pi of the head drop, i.e. a discharge deficit of order Pi, twice the case's 5% discharge gate at
  0.1 (the k trend of docs/sph_seepage.md measured no inertia effect at Pi = 0.087, the default
  case's; nothing above it has been measured);
- more SPH steps than ``MAX_STEPS`` = 100,000 (about an hour per run on this 2-core machine at
  dx = 0.03 m): steps = ceil(t_end / dt) with the case's own rules, t_end = ``T_END_FRACTION`` t_s,
  t_s = n L^2 / (k H) (``seepage_fem.seepage_time_scale``), dt = 0.2 h / c (h = 1.3 dx, c the pore
  water's signal speed ``PoreWater.wave_speed``, c0 = 10 sqrt(2 g max(river level, foundation
  depth))), as ``run_dike`` sets them.

The messages name the variant's numbers and, for the two k limits, the k range the variant
allows. A run that did not reach the steadiness gate (``steady_rate_mismatch`` <= 2%, the
issue's, and the phreatic line still: ``phreatic_drift_dx`` <= 1 dx between the window's halves)
is marked ``settled = False`` in the table.

Material: the seepage case's own (``run_dike``'s defaults: E = 1 MPa, nu = 0.25, n = 0.4,
grain density 2644 kg/m^3, water viscosity 1e-3 Pa s), the same in the FEM; not the static dike's
Table 1 preset of the case file. ``k`` is a study field of this case only (default
``dike_seepage_sph.DEFAULT_K`` = 1 m/s).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .geometry import DikeGeometry

CASE = "dike_seepage"
MAX_STEPS = 100_000        # SPH steps per run (module docstring)
MAX_INERTIA = 0.1          # inertia number Pi (module docstring)
STEADY_MISMATCH = 0.02     # |q_in - q_out| / mean over the window: the steadiness gate
STEADY_DRIFT_DX = 1.0      # phreatic line change between the window's halves, in dx ("still")
_TOL = 1e-9


class SeepageRefused(ValueError):
    """A seepage variant that no engine here can make steady; the message says why."""


def check_k(v) -> float:
    """A study value of ``k`` (m/s): a finite number > 0, else ``ValueError`` naming it."""
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
    if not ok:
        raise ValueError(f"study field 'k' (hydraulic conductivity of the dike_seepage case, m/s) must be a "
                         f"finite number > 0 (got {v!r}); allowed: 0 < k, bounded per variant by the SPH step "
                         f"budget (small k, --max-steps) and the inertia number (large k, --max-inertia)")
    return float(v)


def is_sloped(g: DikeGeometry) -> bool:
    """True when the water is not a horizontal table: a river above the landside water, or an
    explicit phreatic line that is not level."""
    if g.phreatic_line is not None:
        y = np.asarray(g.phreatic_line, float)[:, 1]
        return bool(np.ptp(y) > _TOL)
    if g.river_level is None:
        return False
    hl = g.foundation_depth if g.landside_water_level is None else g.landside_water_level
    return g.river_level > hl + _TOL


@dataclass(frozen=True)
class SeepagePlan:
    """What ``run_dike`` will do for an admitted variant (module docstring)."""
    geometry: DikeGeometry     # the seepage geometry (levels of the variant, no phreatic line)
    river_fraction: float      # (river level - ground) / dike height, run_dike's argument
    k: float
    dx: float
    time_scale: float          # t_s, s
    t_end: float               # s
    dt: float                  # s
    steps: int
    inertia: float
    exit_inertia: float


def time_step(g: DikeGeometry, dx: float, k: float, correction: str = "both") -> float:
    """``run_dike``'s time step: 0.2 h / c, c = ``PoreWater.wave_speed`` of the case's model at
    c0 = 10 sqrt(2 g max(river level, foundation depth)) (no particles are built)."""
    from sph.config import SPHConfig
    from sph.soil import SoilRates
    from sph.soil_params import SoilParams

    from .cases import dike_seepage_sph as ds
    from .cases.seepage_sph import _pore_water_of, seepage_model
    sp = SoilParams(E=ds.E_SKELETON, nu=ds.NU, rho_s=ds.RHO_S, porosity=ds.POROSITY, k=k, alpha=1.0)
    c0 = 10 * math.sqrt(2 * ds.G * max(g.river_level, g.foundation_depth))
    pw = _pore_water_of(seepage_model(SoilRates(sp), **ds.MODEL_OPTIONS))
    cfg = SPHConfig(dim=2, dx=dx, dt=1.0, domain_lo=(0.0, 0.0), domain_hi=(1.0, 1.0), c0=c0, rho_water=ds.RHO_W,
                    viscosity=ds.WATER_VISCOSITY, correction=correction, alpha=ds.ALPHA_WATER,
                    gravity=(0.0, -ds.G), density_reinit_every=0)
    return 0.2 * cfg.h / pw.wave_speed(cfg)


def plan_seepage(g: DikeGeometry, k: float, dx: float | None = None, max_steps: int = MAX_STEPS,
                 max_inertia: float = MAX_INERTIA) -> SeepagePlan:
    """Admit a seepage variant (module docstring) or raise :class:`SeepageRefused` saying why.
    ``dx`` None: the case's default spacing (foundation depth / 3)."""
    from .cases import dike_seepage_sph as ds
    from .cases.dike_seepage_setup import default_spacing, exit_inertia_number, inertia_number
    from .cases.seepage_fem import seepage_geometry, seepage_time_scale
    k = check_k(k)
    D, H = g.foundation_depth, g.dike_height
    hr = g.river_level
    hl = D if g.landside_water_level is None else g.landside_water_level
    if g.phreatic_line is not None and hr is None:
        raise SeepageRefused("an explicit phreatic_line without river_level: the seepage case computes its own "
                             "line from the river and landside levels (give river_level)")
    if not is_sloped(g):
        raise SeepageRefused(f"no flow: river_level = {hr} m is at or below landside_water_level = {hl} m (a "
                             f"horizontal water table, no seepage state): that is the static case dike_groundwater")
    dx = default_spacing(g) if dx is None else float(dx)
    if not (math.isfinite(dx) and 0 < dx <= D / 2):
        raise SeepageRefused(f"particle spacing dx = {dx:g} m: the seepage case needs 0 < dx <= foundation_depth / 2 "
                             f"= {D / 2:g} m")
    crest = g.crest_level
    if hr >= crest - dx + _TOL:
        raise SeepageRefused(f"overtopping: river_level = {hr:g} m leaves {max(crest - hr, 0.0):.4f} m of freeboard "
                             f"below the crest ({crest:g} m), less than one particle spacing dx = {dx:g} m: the "
                             f"river's particles reach the crest and spill over it, no seepage state; allowed "
                             f"river_level <= crest - dx = {crest - dx:.4g} m")
    if abs(hl - D) > _TOL:
        raise SeepageRefused(f"landside_water_level = {hl:g} m is below the original ground ({D:g} m): the SPH "
                             f"seepage case holds the landside water at the ground (its surface outflow), so it "
                             f"cannot run this state; allowed landside_water_level = {D:g} m for dike_seepage")
    s = math.sqrt(ds.POROSITY) * dx
    if hr - D < 2 * s - _TOL:
        raise SeepageRefused(f"river_level = {hr:g} m is {hr - D:.3g} m above the ground, less than two rows of "
                             f"river water (2 sqrt(n) dx = {2 * s:.3g} m at dx = {dx:g} m) for the inflow region to "
                             f"hold; allowed river_level >= {D + 2 * s:.4g} m at this spacing")
    f = (hr - D) / H
    gs = seepage_geometry(g, f)
    pi = inertia_number(gs, k, ds.POROSITY)
    if not pi <= max_inertia:
        raise SeepageRefused(f"k = {k:g} m/s: inertia number Pi = k^2 dH / (2 g n^2 L^2) = {pi:.3g} is above "
                             f"{max_inertia:g} (--max-inertia): Darcy's law (the FEM) leaves out the water's "
                             f"inertia, which takes a fraction of order Pi of the head drop; allowed "
                             f"k <= {k * math.sqrt(max_inertia / pi):.3g} m/s for this variant")
    ts = seepage_time_scale(gs, k, ds.POROSITY)
    t_end = ds.T_END_FRACTION * ts
    dt = time_step(gs, dx, k)
    steps = int(math.ceil(t_end / dt))
    if steps > max_steps:
        raise SeepageRefused(f"k = {k:g} m/s: the SPH run to {ds.T_END_FRACTION:g} t_s (t_s = n L^2 / (k H) = "
                             f"{ts:.3g} s) at the case's dt = 0.2 h / c = {dt:.3g} s (dx = {dx:g} m) needs about "
                             f"{steps:,} steps, above the budget of {max_steps:,} steps (--max-steps); allowed "
                             f"k >= {k * steps / max_steps:.3g} m/s for this variant")
    return SeepagePlan(gs, f, k, dx, ts, t_end, dt, steps, pi, exit_inertia_number(gs, k, ds.POROSITY))


# ----------------------------------------------------------------------------- tasks
@dataclass
class FEMSeepageSummary:
    """What the comparison rows need of ``seepage_fem.DikeSeepageReference``, in plain data (the
    FEM solution itself does not travel between Dask workers): the discharge, the phreatic line
    sampled every ~1 mm over its range, the section profiles and the section discharges."""
    discharge: float
    line_x: np.ndarray
    line_y: np.ndarray
    x_range: tuple
    profiles: object
    section_q: dict
    element_size: float
    solve_s: float
    picard_iterations: int

    def phreatic_y(self, x):
        return np.interp(np.asarray(x, float), self.line_x, self.line_y, left=np.nan, right=np.nan)

    def phreatic_range(self) -> tuple:
        return self.x_range

    def section_profiles(self):
        return self.profiles

    def discharge_through(self, x) -> float:
        for xs, q in self.section_q.items():
            if abs(xs - float(x)) < 1e-9:
                return q
        raise KeyError(f"no FEM section discharge at x = {x}")


def fem_seepage_task(plan: SeepagePlan, element_size: float) -> FEMSeepageSummary:
    """The FEM steady seepage and effective stress at the plan's levels and k, the case's material."""
    from fem_reference.dike import SoilParameters

    from .cases import dike_seepage_sph as ds
    from .cases.seepage_fem import dike_reference
    from .study import _task_env
    params = SoilParameters(E=ds.E_SKELETON, nu=ds.NU, grain_density=ds.RHO_S, porosity=ds.POROSITY,
                            water_density=ds.RHO_W, g=ds.G)
    with _task_env():
        ref = dike_reference(plan.geometry, k=plan.k, element_size=element_size, params=params, river_fraction=None)
        lo, hi = ref.phreatic_range()
        x = np.linspace(lo, hi, max(int((hi - lo) / 1e-3), 2) + 1)
        return FEMSeepageSummary(float(ref.discharge), x, np.asarray(ref.phreatic_y(x), float), (lo, hi),
                                 ref.section_profiles(), {float(s): float(ref.discharge_through(s))
                                                          for s in plan.geometry.section_x},
                                 element_size, ref.solve_s, len(ref.steady.history))


def sph_seepage_task(plan: SeepagePlan, correction: str):
    """``run_dike`` on the plan's geometry, river fraction, k and spacing (the case's run length)."""
    from .cases.dike_seepage_sph import run_dike
    from .study import _task_env
    with _task_env():
        r = run_dike(dx=plan.dx, correction=correction, k=plan.k, geometry=plan.geometry,
                     river_fraction=plan.river_fraction)
    r.snapshot = None     # the particle fields are for the case's figures; the rows need none of them
    return r


def steady(r) -> bool:
    """The steadiness gate (module docstring) of a ``DikeSPHResult``."""
    q = 0.5 * (r.q_in + r.q_out)
    mismatch = abs(r.q_in - r.q_out) / max(abs(q), 1e-300)
    return bool(mismatch <= STEADY_MISMATCH and r.phreatic_drift_dx <= STEADY_DRIFT_DX)


def seepage_rows_task(params: dict, label: str, plan: SeepagePlan, fem: FEMSeepageSummary, sph) -> list[dict]:
    """The dike_seepage comparison and run rows of one SPH run, with the variant columns."""
    from .cases.dike_seepage_sph import comparison_rows, run_rows
    from .results import metric_row
    rows = comparison_rows(sph, fem, CASE) + run_rows(sph, fem)
    rows += [metric_row(CASE, "fem", "discharge", fem.discharge, "m^2/s"),
             metric_row(CASE, "fem", "fem_wall_s", fem.solve_s, "s"),
             metric_row(CASE, "fem", "picard_iterations", fem.picard_iterations, "1"),
             metric_row(CASE, "fem", "time_scale", plan.time_scale, "s"),
             metric_row(CASE, "fem", "inertia_number", plan.inertia, "1")]
    extra = {**params, "variant": label, "section_x": ",".join(f"{s:.4g}" for s in plan.geometry.section_x),
             "dx": sph.dx, "element_size": float(fem.element_size), "settled": steady(sph)}
    return [{**extra, **r} for r in rows]


def with_levels(g: DikeGeometry, river_level: float) -> DikeGeometry:
    """``g`` with the river at ``river_level`` and the landside water at the ground (tests, docs)."""
    return dataclasses.replace(g, river_level=river_level, landside_water_level=g.foundation_depth,
                               phreatic_line=None)
