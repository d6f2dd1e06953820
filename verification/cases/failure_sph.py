"""SPH factor of safety by shear strength reduction, against the FEM one (issue 13;
docs/sph_failure.md).

Cases (the FEM's own geometry descriptions):

- ``slope_griffiths_lane``: Griffiths & Lane (1999) Example 1, ``fem_reference.slope``
  (2:1 slope, H = 10 m, rigid base at the toe level, gamma 20 kN/m^3, c 10 kPa, phi 20 deg,
  psi 0, E 1e5 kPa, nu 0.3); particles from the same outline (``slope_particles``); control
  point: the crest edge (20, 10) m.
- ``dike_failure_dry``: the default dike dry (``verification.geometry``), the FEM's
  strength (``slope_fem.DIKE_STRENGTH``: c 250 Pa, phi 20 deg, psi 0), E 0.1 MPa, nu 0.25, dry
  density 1586.4 kg/m^3; particles from ``verification.lattice.dike_particles``; control point:
  the landside crest edge.

Per model (``correction`` none / both) the body is settled once under gravity, *elastic*
(``sph.geostatic.settle``: gravity ramp 2 T1, damping pi c_p / H, KE/W_g < 1e-6, stress change
< 2e-4 rho g H per check; the skeleton is a Drucker-Prager law with c = 1e12 Pa, bit-identical
to the elastic law, so the plastic-strain field exists). Each trial SRF starts from a copy of
that settled state with the skeleton switched to Drucker-Prager (plane-strain Mohr-Coulomb
matched, psi = 0), c_f = c / SRF, tan(phi_f) = tan(phi) / SRF, the plastic strain reset to 0,
the geostatic velocity damping off and Cundall's local damping on (``LocalDamping``, alpha =
``ALPHA_LOCAL``, the same for every SRF: a force -alpha |F| sign(v) per component, F the
unbalanced force; it scales an accelerating mechanism's acceleration by 1 - alpha and cannot
hold a body with F != 0 at rest, so it is not a strength).

**Failure criterion** (``run_srf``), times in units of the elastic wave transit time
t_tr = H / c_p (H the body's height), checked every t_tr:

- *settled* (no failure): KE / W_g < ``TOL_KE`` (1e-6, the geostatic tolerance; W_g the
  work of gravity since the lattice state, as in ``sph.geostatic``) at a check at
  t >= ``T_MIN`` t_tr;
- *failed*: the run reaches ``window`` t_tr (default ``WINDOW`` = 60) without settling, or the
  run stops on an engine check (a particle leaves the domain, CFL). (Optional, off by default:
  an early failure verdict when the control point has moved more than ``u_fail`` H_slope with
  the kinetic energy rising over the last three checks; on the soft dike it called SRF 1.906
  failed at 3.4 cm while 1.875 settled at 8.3 cm, so it is not used.)

FOS: bisection between a settled ``lo`` and a failed ``hi`` (defaults 1.0 and 2.0, each
checked; extended if wrong) until hi - lo <= 2 ``FOS_TOL`` (0.04: FOS = (lo + hi)/2 +- 0.02).

Slip surface (``exit_points``): the same measure on the SPH plastic strain of the first
failed SRF (accumulated since the switch, at the particles' positions at the switch) and on
the FEM's equivalent plastic strain increment over its last converged SRF step at fos_lo
(the mechanism, ``fem_reference.strength_reduction``): points within 2 dx (SPH spacing) of the
ground surface, the maximum per arc-length bin of width dx along the surface, a three-bin
running mean; the exit point is the bin of the largest value in a crest window and in a toe
window (``CaseSpec.crest_window``, ``toe_window``: x ranges on the surface). Distance =
|s_SPH - s_FEM| / dx along the surface.

Entry point: ``run_all(quick=False, out_dir=None, log=print, full=False)`` -> rows.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np

from sph.config import SPHConfig
from sph.geostatic import kinetic_energy_ratio, settle
from sph.integrator import SimulationError
from sph.kinds import SOIL
# local_damping, arc_length_at_x, surface_coordinates: re-exported for the module's callers and tests
from sph.local_damping import ALPHA_LOCAL, LocalDamping, local_damping  # noqa: F401
from sph.materials import DruckerPrager
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams

from .failure_measures import (arc_length_at_x, exit_points, landside_toe, surface_coordinates,  # noqa: F401
                               surface_profile)

MODEL_NAMES = {"none": "sph_uncorrected", "both": "sph_corrected"}
G = 9.81
TOL_KE = 1e-6          # settled: KE / W_g below this (sph.geostatic's tolerance)
T_MIN = 5.0            # t_tr: no settled verdict before (the switch transient)
U_FAIL = None          # optional early failure: control point moved > U_FAIL * H_slope, KE rising (off: see docs)
WINDOW = 60.0          # t_tr: not settled by then = failed
FOS_TOL = 0.02         # bracket half width
ELASTIC_C = 1e12       # Pa: the Drucker-Prager law that never yields (bit-identical to the elastic law)


# ------------------------------------------------------------------------------ cases
@dataclass
class CaseSpec:
    name: str
    outline: dict                # the FEM's outline (plain data)
    params: SoilParams
    c: float                     # Pa
    phi: float                   # deg
    H: float                     # body height (time scale)
    H_slope: float               # slope height (failure displacement scale)
    control_point: tuple
    surface: np.ndarray          # ground surface polyline, x increasing
    crest_window: tuple          # x range on the surface
    toe_window: tuple
    dx: float
    fem: dict = field(default_factory=dict)   # E, nu, gamma, order, element_size
    geometry: object = None


def case_spec(name: str, dx: float | None = None, fem_element_size: float | None = None,
              E_scale: float = 1.0, geometry=None, c: float | None = None, phi: float | None = None) -> CaseSpec:
    """The case's description (module docstring); ``dx`` default H/20 (slope), 0.02 m (dike).
    ``E_scale`` multiplies Young's modulus of both engines (a study: the small-strain FOS does not
    depend on E, the large-deformation SPH one may). For ``dike_failure_dry``: ``geometry`` (a
    ``DikeGeometry``; its water is ignored, default the default dike) and the strength ``c`` [Pa]
    and ``phi`` [deg] (default ``slope_fem.DIKE_STRENGTH``), the fields a FOS study varies."""
    if not (isinstance(E_scale, (int, float)) and math.isfinite(E_scale) and E_scale > 0):
        raise ValueError(f"parameter 'E_scale' must be a finite number > 0 (got {E_scale!r})")
    if name != "dike_failure_dry" and (geometry is not None or c is not None or phi is not None):
        raise ValueError(f"parameters 'geometry', 'c', 'phi' apply to the case 'dike_failure_dry' only (got {name!r})")
    if c is not None and not (isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) and c >= 0):
        raise ValueError(f"parameter 'c' (cohesion) must be a finite number >= 0 Pa (got {c!r})")
    if phi is not None and not (isinstance(phi, (int, float)) and not isinstance(phi, bool) and 0 <= phi < 90):
        raise ValueError(f"parameter 'phi' (friction angle) must be a number in [0, 90) degrees (got {phi!r})")
    if c == 0 and phi == 0:
        raise ValueError("parameters 'c' and 'phi' are both 0: a body without strength has no factor of safety")
    spec = _case_spec(name, dx, fem_element_size, geometry, c, phi)
    if E_scale != 1.0:
        spec.params = spec.params.replace(E=spec.params.E * E_scale)
        spec.fem["E"] *= E_scale
    return spec


def _case_spec(name, dx, fem_element_size, geometry=None, c=None, phi=None) -> CaseSpec:
    # the FEM of the reported rows (slope_fem): its element order and its finest default mesh
    from .slope_fem import DIKE_H, DIKE_ORDER, SLOPE_H, SLOPE_ORDER
    if name == "slope_griffiths_lane":
        from fem_reference.slope import GL_EXAMPLE1, slope_outline

        from .slope_particles import ground_polyline
        g = GL_EXAMPLE1
        o = slope_outline(g["H"], g["slope"])
        rho = g["gamma"] / G
        sp = SoilParams(E=g["E"], nu=g["nu"], rho_s=rho / 0.6, porosity=0.4, k=1e-4, alpha=1.0, art_eps=0.3)
        xc, H = o["control_point"]
        return CaseSpec(name, o, sp, g["c"], g["phi_deg"], g["H"], g["H"], (xc, H), ground_polyline(o),
                        (0.5 * xc, np.inf), (-np.inf, 0.5 * xc), float(dx or g["H"] / 20),
                        fem={"E": g["E"], "nu": g["nu"], "gamma": g["gamma"], "order": SLOPE_ORDER,
                             "element_size": fem_element_size or SLOPE_H[False][-1]})
    if name == "dike_failure_dry":
        from ..geometry import default_geometry
        from .slope_fem import DIKE_PARAMS, DIKE_STRENGTH
        geo = (geometry if geometry is not None else default_geometry()).without_water()
        o = geo.outline()
        p = DIKE_PARAMS
        c = DIKE_STRENGTH.c if c is None else float(c)
        phi = DIKE_STRENGTH.phi_deg if phi is None else float(phi)
        sp = SoilParams(E=p.E, nu=p.nu, rho_s=p.rho_dry / 0.6, porosity=0.4, k=1e-4, alpha=1.0, art_eps=0.3)
        xl = geo.x_landside_crest
        run = geo.landside_slope * geo.dike_height
        xcc = xl - 0.5 * geo.crest_width
        return CaseSpec(name, o, sp, c, phi, geo.crest_level, geo.dike_height,
                        (xl, geo.crest_level), geo.ground_polyline(), (xcc, xl + 0.5 * run),
                        (xl + 0.5 * run, np.inf), float(dx or 0.02),
                        fem={"E": p.E, "nu": p.nu, "gamma": p.rho_dry * p.g, "order": DIKE_ORDER,
                             "element_size": fem_element_size or DIKE_H[False][-1]}, geometry=geo)
    raise ValueError(f"parameter 'case' must be 'slope_griffiths_lane' or 'dike_failure_dry' (got {name!r})")


def case_particles(spec: CaseSpec):
    if spec.geometry is not None:
        from ..lattice import dike_particles
        P, lo, hi, counts = dike_particles(spec.geometry, spec.params, dx=spec.dx, with_water=False)
        return P, lo, hi, counts
    from .slope_particles import outline_particles
    return outline_particles(spec.outline, spec.params, spec.dx)


@dataclass
class Settled:
    spec: CaseSpec
    correction: str
    sim: Simulation
    control_id: int
    t_tr: float
    steps_per_check: int
    settle_ke: float
    converged: bool
    n_soil: int
    wall_s: float


def settle_case(spec: CaseSpec, correction: str = "both", log=None) -> Settled:
    """The elastic geostatic state of ``spec`` (module docstring)."""
    if correction not in MODEL_NAMES:
        raise ValueError(f"parameter 'correction' must be one of {sorted(MODEL_NAMES)} (got {correction!r})")
    sp = spec.params
    P, lo, hi, counts = case_particles(spec)
    rates = SoilRates(sp, material=DruckerPrager.from_params(sp, c=ELASTIC_C, phi=spec.phi), coupling=False)
    cp = sp.c_p
    cfg0 = SPHConfig(dim=2, dx=spec.dx, dt=1.0, domain_lo=lo, domain_hi=hi, correction=correction,
                     gravity=(0.0, -G))
    dt = 0.2 * cfg0.h / cp
    T = 4 * spec.H / cp
    cfg = cfg0.replace(dt=dt, gravity_ramp_time=2 * T)
    sim = Simulation(P, cfg, rate_functions=[rates], wave_speed=cp, log=lambda *_: None)
    t0 = time.perf_counter()
    rep = settle(sim, damping=math.pi * cp / spec.H, ref_stress=sp.rho_bar * G * spec.H, tol_ke=1e-6,
                 tol_stress=2e-4, check_every=max(20, int(round(0.25 * T / dt))), min_time=4 * T,
                 max_time=40 * T, layer=SOIL)
    soil = sim.particles.kind == SOIL
    xs, ids = sim.particles.x0[soil], sim.particles.ids[soil]
    cid = int(ids[np.argmin(np.hypot(xs[:, 0] - spec.control_point[0], xs[:, 1] - spec.control_point[1]))])
    t_tr = spec.H / cp
    wall = time.perf_counter() - t0
    if log:
        log(f"[failure_sph] {spec.name} {MODEL_NAMES[correction]} dx = {spec.dx:g} m: {counts['soil']} soil "
            f"particles, {rep.summary()} ({wall:.0f} s)")
    return Settled(spec, correction, sim, cid, t_tr, max(1, int(round(t_tr / dt))), rep.ke_ratio, rep.converged,
                   counts["soil"], wall)


@dataclass
class SRFRun:
    srf: float
    failed: bool
    reason: str
    t_end: float                 # t_tr
    u_control: float             # m, at the end
    history: np.ndarray          # (t/t_tr, u_control, KE/W_g, max |u|)
    x_start: np.ndarray = field(repr=False, default=None)   # soil positions at the switch (id order)
    plastic_strain: np.ndarray = field(repr=False, default=None)
    x_end: np.ndarray = field(repr=False, default=None)
    wall_s: float = 0.0
    u_control_total: float = float("nan")   # m, from the lattice (before gravity), as the FEM's


def reduced_strength(c: float, phi: float, srf: float) -> tuple[float, float]:
    """(c / SRF, atan(tan(phi) / SRF) in degrees)."""
    if not (isinstance(srf, (int, float)) and math.isfinite(srf) and srf > 0):
        raise ValueError(f"parameter 'srf' must be a finite number > 0 (got {srf!r})")
    return c / srf, math.degrees(math.atan(math.tan(math.radians(phi)) / srf))


def _soil_by_id(sim, name):
    P = sim.particles
    o = np.argsort(P.ids, kind="stable")
    k = P.kind[o] == SOIL
    return getattr(P, name)[o][k].copy(), P.ids[o][k]


def run_srf(st: Settled, srf: float, window: float = WINDOW, alpha: float = ALPHA_LOCAL, log=None,
            u_fail: float | None = U_FAIL) -> SRFRun:
    """One trial SRF from the settled state (criterion: module docstring)."""
    if not (window > T_MIN):
        raise ValueError(f"parameter 'window' must exceed T_MIN = {T_MIN} transit times (got {window!r})")
    c_f, phi_f = reduced_strength(st.spec.c, st.spec.phi, srf)
    sim = copy.deepcopy(st.sim)
    rates = sim.rate_functions[0]
    rates.material = DruckerPrager.from_params(st.spec.params, c=c_f, phi=phi_f, psi=0.0)
    sim.rate_functions = [rates, LocalDamping(alpha)]
    sim.damping = 0.0
    sim.particles.plastic_strain[:] = 0.0
    g = np.array(sim.config.gravity)
    x_start, ids = _soil_by_id(sim, "x")
    ic = int(np.flatnonzero(ids == st.control_id)[0])
    u_fail = math.inf if u_fail is None else u_fail * st.spec.H_slope
    hist, reason, failed = [], "", None
    kes = []
    t0 = time.perf_counter()
    k = 0
    while True:
        k += 1
        try:
            sim.run(st.steps_per_check)
        except SimulationError as e:
            failed, reason = True, f"engine stop: {e}"
            break
        x, _ = _soil_by_id(sim, "x")
        P = sim.particles
        s = P.kind == SOIL
        ke = 0.5 * float(np.sum(P.m[s] * np.sum(P.v[s] ** 2, axis=1)))
        r = kinetic_energy_ratio(P, g)
        u = np.hypot(*(x - x_start).T)
        t = k * st.steps_per_check * sim.config.dt / st.t_tr
        hist.append((t, float(u[ic]), r, float(u.max())))
        if t >= T_MIN and r < TOL_KE:
            failed, reason = False, f"settled: KE/W_g {r:.2g} < {TOL_KE:g} at {t:.1f} t_tr"
            break
        kes.append(ke)
        rising = len(kes) >= 4 and all(kes[-i] >= kes[-i - 1] for i in (1, 2, 3))
        if t >= T_MIN and u[ic] > u_fail and rising:
            failed, reason = True, f"control point moved {u[ic]:.3g} m > {u_fail:.3g} m, KE not decaying, at {t:.1f} t_tr"
            break
        if t >= window - 1e-9:
            failed, reason = True, f"not settled within {window:g} t_tr (KE/W_g {r:.2g})"
            break
    ep, _ = _soil_by_id(sim, "plastic_strain")
    xe, _ = _soil_by_id(sim, "x")
    x0, _ = _soil_by_id(sim, "x0")
    h = np.array(hist) if hist else np.zeros((0, 4))
    run = SRFRun(srf, failed, reason, h[-1, 0] if len(h) else 0.0, h[-1, 1] if len(h) else 0.0, h, x_start,
                 ep.ravel(), xe, time.perf_counter() - t0, float(np.hypot(*(xe[ic] - x0[ic]))))
    if log:
        log(f"[failure_sph] {st.spec.name} {MODEL_NAMES[st.correction]} SRF {srf:.4f}: "
            f"{'FAILED' if failed else 'stable'} ({reason}); u_control {run.u_control:.3g} m ({run.wall_s:.0f} s)")
    return run


class NoFailure(ValueError):
    """No trial failed up to ``hi_max``; ``runs`` holds the trials made."""

    def __init__(self, msg, runs):
        super().__init__(msg)
        self.runs = runs


def bisect_fos(trial, lo: float = 1.0, hi: float = 2.0, tol: float = FOS_TOL, lo_min: float = 0.3,
               hi_max: float = 6.0):
    """(fos_lo, fos_hi, runs) with ``trial(srf)`` -> object with ``.failed``: ``lo`` settled, ``hi``
    failed, hi - lo <= 2 tol. A failing ``lo`` moves down (x 0.8), a settled ``hi`` up (x 1.5)."""
    if not (0 < lo < hi and tol > 0):
        raise ValueError(f"need 0 < lo < hi and tol > 0 (got lo={lo!r}, hi={hi!r}, tol={tol!r})")
    runs = {}

    def at(s):
        s = round(float(s), 10)
        if s not in runs:
            runs[s] = trial(s)
        return runs[s]

    while at(lo).failed:
        hi, lo = lo, lo * 0.8
        if lo < lo_min:
            raise ValueError(f"the SPH body fails at every SRF down to {lo_min} (lo_min)")
    while not at(hi).failed:
        lo, hi = hi, hi * 1.5
        if hi > hi_max:
            raise NoFailure(f"no failure up to SRF {hi_max} (hi_max)", [runs[s] for s in sorted(runs)])
    while hi - lo > 2 * tol + 1e-12:
        mid = 0.5 * (lo + hi)
        if at(mid).failed:
            hi = mid
        else:
            lo = mid
    return lo, hi, [runs[s] for s in sorted(runs)]


@dataclass
class FOSResult:
    spec: CaseSpec
    correction: str
    fos_lo: float
    fos_hi: float
    runs: list
    settled: Settled = field(repr=False, default=None)
    wall_s: float = 0.0

    @property
    def fos(self) -> float:
        return 0.5 * (self.fos_lo + self.fos_hi)

    @property
    def first_failed(self) -> SRFRun | None:
        """The trial at fos_hi (the smallest failed SRF); None when none failed."""
        failed = [r for r in self.runs if r.failed]
        return min(failed, key=lambda r: r.srf) if failed else None

    @property
    def last_settled(self) -> SRFRun:
        """The trial at fos_lo (the largest settled SRF)."""
        return min(self.runs, key=lambda r: abs(r.srf - self.fos_lo))


def sph_fos(spec: CaseSpec, correction: str = "both", lo: float = 1.0, hi: float = 2.0, window: float = WINDOW,
            alpha: float = ALPHA_LOCAL, log=None) -> FOSResult:
    """Settle once, then bisect the SRF (module docstring)."""
    t0 = time.perf_counter()
    st = settle_case(spec, correction, log)
    if not st.converged:
        raise RuntimeError(f"{spec.name} {MODEL_NAMES[correction]}: the geostatic state did not settle "
                           f"(KE/W_g {st.settle_ke:.2g}); no strength reduction from an unsettled state")
    try:
        f_lo, f_hi, runs = bisect_fos(lambda s: run_srf(st, s, window, alpha, log), lo, hi)
    except NoFailure as e:     # every trial settled: a lower bound only (fos_hi NaN)
        runs = e.runs
        f_lo, f_hi = max(r.srf for r in runs), float("nan")
    res = FOSResult(spec, correction, f_lo, f_hi, runs, st, time.perf_counter() - t0)
    if log:
        log(f"[failure_sph] {spec.name} {MODEL_NAMES[correction]}: FOS {res.fos:.3f} in [{f_lo:.4f}, {f_hi:.4f}] "
            f"({len(runs)} SRF runs, {res.wall_s:.0f} s)")
    return res


def fem_fos(spec: CaseSpec, model: str = "mohr_coulomb"):
    """The FEM strength reduction of the same outline (``fem_reference.strength_reduction``)."""
    from fem_reference.plasticity import Strength
    from fem_reference.strength_reduction import slope_fos

    from .slope_fem import SOLVER    # the solver and criterion of the reported FEM rows (slope_fem)
    f = spec.fem
    o = dict(spec.outline)
    o["control_point"] = list(spec.control_point)
    return slope_fos(o, f["element_size"], f["E"], f["nu"], f["gamma"], Strength(spec.c, spec.phi, 0.0), model,
                     order=f["order"], **SOLVER)


def fem_summary(res) -> dict:
    """Plain data of an FEM ``SRFResult`` (picklable): FOS, bracket, curve, mesh and the band
    (``points`` (P, 2) quadrature points, ``band`` (P,) the equivalent plastic strain increment
    over the last converged SRF step at fos_lo: the mechanism)."""
    pr = res.problem
    return {"fos": res.fos, "fos_lo": res.fos_lo, "fos_hi": res.fos_hi, "criterion": res.criterion,
            "curve": res.curve.copy(), "model": res.model, "points": pr.xq.T.copy(),
            "band": np.asarray(res.eps_p_eq_increment, float).copy(),
            "eps_p": np.asarray(res.eps_p_eq, float).copy(), "mesh_p": pr.mesh.p.copy(), "mesh_t": pr.mesh.t.copy(),
            "nel": pr.nel, "nq": pr.nq, "run_s": res.run_s}


def fos_rows(res: FOSResult, fem_res=None, fem_dp=None, window: float = WINDOW, suffix: str = "") -> list[dict]:
    from verification.results import metric_row as _row
    c, m = res.spec.name, MODEL_NAMES[res.correction]

    def metric_row(case, model, metric, *a):
        return _row(case, model, metric + suffix, *a)
    ff, ls = res.first_failed, res.last_settled
    rows = [metric_row(c, m, "fos", res.fos, "1"),
            metric_row(c, m, "fos_lo", res.fos_lo, "1"),
            metric_row(c, m, "fos_hi", res.fos_hi, "1"),
            metric_row(c, m, "fos_half_width", 0.5 * (res.fos_hi - res.fos_lo), "1"),
            metric_row(c, m, "dx", res.spec.dx, "m"),
            metric_row(c, m, "n_soil", res.settled.n_soil, "1"),
            metric_row(c, m, "settle_measure", res.settled.settle_ke, "-"),
            metric_row(c, m, "criterion_window", window, "t_tr"),
            metric_row(c, m, "criterion_tol_ke", TOL_KE, "KE/W_g"),
            metric_row(c, m, "local_damping_alpha", ALPHA_LOCAL, "1"),
            metric_row(c, m, "transit_time", res.settled.t_tr, "s"),
            metric_row(c, m, "u_control_fos_lo", ls.u_control, "m"),
            metric_row(c, m, "settle_time_fos_lo", ls.t_end, "t_tr"),
            metric_row(c, m, "srf_runs", len(res.runs), "1"),
            metric_row(c, m, "wall_s", res.wall_s, "s")]
    if ff is None:     # every trial settled up to the largest SRF tried
        rows.append(metric_row(c, m, "fos_lower_bound", res.fos_lo, "1"))
    if fem_res is not None:
        rows.append(metric_row(c, m, "fos_rel_err_vs_fem", res.fos / fem_res["fos"] - 1.0, "1"))
        rows.append(metric_row(c, m, "fem_fos_ref", fem_res["fos"], "1"))
        rows.append(metric_row(c, m, "fem_element_size", res.spec.fem["element_size"], "m"))
    if fem_res is not None and ff is not None:
        s_fem = exit_points(fem_res["points"], fem_res["band"], res.spec)
        s_sph = exit_points(ff.x_start, ff.plastic_strain, res.spec)
        for name, a, b in (("crest", s_sph[0], s_fem[0]), ("toe", s_sph[1], s_fem[1])):
            rows.append(metric_row(c, m, f"slip_exit_{name}_dist_dx", abs(a - b) / res.spec.dx, "dx"))
            rows.append(metric_row(c, m, f"slip_exit_{name}_s_sph", a, "m"))
            rows.append(metric_row(c, m, f"slip_exit_{name}_s_fem", b, "m"))
    if fem_dp is not None:
        rows.append(metric_row(c, m, "fos_rel_err_vs_fem_dp", res.fos / fem_dp["fos"] - 1.0, "1"))
    return rows


SETS = {  # (case, SPH dx in m) per set
    "quick": (("slope_griffiths_lane", 1.0), ("dike_failure_dry", 0.04)),
    "default": (("slope_griffiths_lane", 0.5), ("dike_failure_dry", 0.02)),
}
# FEM element sizes (m): slope 10-node, dike 6-node; 'full' = the meshes of the fem rows
FEM_H = {"quick": {"slope_griffiths_lane": 2.0, "dike_failure_dry": 0.08},
         "default": {"slope_griffiths_lane": 1.0, "dike_failure_dry": 0.04},
         "full": {"slope_griffiths_lane": 1.0, "dike_failure_dry": 0.02}}


def run_all(quick: bool = False, out_dir=None, log=print, full: bool = False, cases=None,
            corrections=("both", "none"), window: float = WINDOW, figures: bool = True, E_scale: float = 1.0,
            ablation: bool = False):
    """Rows of both cases and both models (``quick``: coarser spacings; ``full``: the dike FEM at
    h = 0.02 m, as its fem row; ``E_scale``: the stiffness study, metrics suffixed ``_E_x<scale>``).
    With ``out_dir`` the figures go to ``out_dir/figures``. ``ablation`` is accepted for the suite
    runner and changes nothing (both models always run: the correction ablation is built in)."""
    return run_cases(quick, out_dir, log, full, cases, corrections, window, figures, E_scale)[0]


def run_cases(quick=False, out_dir=None, log=print, full=False, cases=None, corrections=("both", "none"),
              window=WINDOW, figures=True, E_scale=1.0):
    """(rows, results): results[case] = {"fem": SRFResult, "fem_dp": SRFResult or None, model: FOSResult}."""
    from pathlib import Path
    log = log or (lambda *_: None)
    rows, results = [], {}
    for name, dx in SETS["quick" if quick else "default"]:
        if cases is not None and name not in cases:
            continue
        h_fem = FEM_H["quick" if quick else ("full" if full else "default")][name]
        spec = case_spec(name, dx, fem_element_size=h_fem, E_scale=E_scale)
        t0 = time.perf_counter()
        fem = fem_summary(fem_fos(spec))
        fem_dp = fem_summary(fem_fos(spec, "drucker_prager")) if name == "slope_griffiths_lane" else None
        log(f"[failure_sph] {name}: FEM FOS {fem['fos']:.4f} [{fem['fos_lo']:.4f}, {fem['fos_hi']:.4f}] "
            f"(h = {spec.fem['element_size']:g} m, {time.perf_counter() - t0:.0f} s)")
        key = name if E_scale == 1.0 else f"{name}_E_x{E_scale:g}"   # figure names
        results[key] = {"fem": fem, "fem_dp": fem_dp}
        for corr in corrections:
            r = sph_fos(spec, corr, window=window, log=log)
            rows += fos_rows(r, fem, fem_dp, window, "" if E_scale == 1.0 else f"_E_x{E_scale:g}")
            results[key][MODEL_NAMES[corr]] = r
    if out_dir is not None and figures:
        from verification.figures_failure_sph import failure_sph_figures
        failure_sph_figures(results, Path(out_dir) / "figures", rows,
                            table_name="failure_sph_fos_table" + "".join(f"_{k}" for k in results)
                            if cases is not None else "failure_sph_fos_table" + ("" if E_scale == 1.0 else f"_E_x{E_scale:g}"))
    return rows, results


# ------------------------------------------------------------------------------ run-out
def run_out(dx: float = 0.02, srf: float = 2.0, correction: str = "both", window: float = 300.0, log=None) -> dict:
    """The default dike (dry, soft) with the strength reduced by ``srf`` run to rest from its
    settled state (the same trial as ``run_srf``, a longer window): landside toe advance
    (``runout_m``), crest drop and the final surface profile."""
    spec = case_spec("dike_failure_dry", dx)
    st = settle_case(spec, correction, log)
    r = run_srf(st, srf, window=window, log=log)
    geo = spec.geometry
    xc, h0 = surface_profile(r.x_start, dx, geo.foundation_width)
    _, h1 = surface_profile(r.x_end, dx, geo.foundation_width)
    xm = 0.5 * (geo.x_riverside_crest + geo.x_landside_crest)
    t0 = landside_toe(xc, h0, geo.ground_level, dx, xm)
    t1 = landside_toe(xc, h1, geo.ground_level, dx, xm)
    out = {"dx": dx, "srf": srf, "correction": correction, "at_rest": not r.failed, "t_end_ttr": r.t_end,
           "runout_m": t1 - t0, "toe0": t0, "toe1": t1, "crest_drop_m": float(h0.max() - h1.max()),
           "profile_x": xc, "profile_h0": h0, "profile_h1": h1, "u_control": r.u_control, "wall_s": r.wall_s}
    if log:
        log(f"[failure_sph] run-out dx = {dx:g} m SRF {srf:g} {MODEL_NAMES[correction]}: at rest {out['at_rest']} "
            f"({r.t_end:.0f} t_tr), landside toe {t0:.3f} -> {t1:.3f} m (run-out {t1 - t0:.3f} m), crest drop "
            f"{out['crest_drop_m']:.3f} m")
    return out


def runout_rows(outs) -> list[dict]:
    """Rows of ``run_out`` results at dx and dx/2 (``outs`` in that order): ``runout_m``,
    ``crest_drop_m``, ``at_rest``, ``dx`` (suffix ``_fine`` for dx/2) and ``runout_change_fine_rel``."""
    from verification.results import metric_row
    rows = []
    for o, suf in zip(outs, ("", "_fine")):
        m = MODEL_NAMES[o["correction"]]
        rows += [metric_row("dike_failure_dry", m, "runout_m" + suf, o["runout_m"], "m"),
                 metric_row("dike_failure_dry", m, "crest_drop_m" + suf, o["crest_drop_m"], "m"),
                 metric_row("dike_failure_dry", m, "runout_srf" + suf, o["srf"], "1"),
                 metric_row("dike_failure_dry", m, "runout_at_rest" + suf, float(o["at_rest"]), "-"),
                 metric_row("dike_failure_dry", m, "runout_dx" + suf, o["dx"], "m")]
    if len(outs) == 2:
        rows.append(metric_row("dike_failure_dry", MODEL_NAMES[outs[0]["correction"]], "runout_change_fine_rel",
                               (outs[1]["runout_m"] - outs[0]["runout_m"]) / outs[0]["runout_m"], "-"))
    return rows


def main(argv=None):
    """``python -m verification.cases.failure_sph [--quick] [--full] [--case NAME] [--correction both|none]
    [--window N] [--out DIR] [--pickle FILE]``"""
    import argparse
    import pickle
    ap = argparse.ArgumentParser(description="SPH strength reduction against the FEM (issue 13)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--case", action="append", default=None)
    ap.add_argument("--correction", action="append", default=None, choices=sorted(MODEL_NAMES))
    ap.add_argument("--window", type=float, default=WINDOW)
    ap.add_argument("--E-scale", type=float, default=1.0, help="Young's modulus x this, both engines (study)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--pickle", default=None)
    ap.add_argument("--runout", type=float, default=None, metavar="SRF",
                    help="instead: the soft dike at this SRF run to rest at dx and dx/2 (0.02, 0.01 m)")
    a = ap.parse_args(argv)
    if a.runout is not None:
        import pickle
        from verification.cases import failure_sph as fs
        outs = [fs.run_out(dx, a.runout, (a.correction or ["both"])[0], log=print) for dx in (0.02, 0.01)]
        for r in fs.runout_rows(outs):
            print(f"{r['case']},{r['model']},,,{r['metric']},{r['value']:.6g},{r['unit']}")
        if a.pickle:
            with open(a.pickle, "wb") as fh:
                pickle.dump(outs, fh)
        return
    # through the imported module, so that pickled results name it (not __main__)
    from verification.cases import failure_sph as fs
    rows, results = fs.run_cases(a.quick, a.out, print, a.full, a.case, tuple(a.correction or ("both", "none")),
                                 a.window, E_scale=a.E_scale)
    for r in rows:
        print(f"{r['case']},{r['model']},,,{r['metric']},{r['value']:.6g},{r['unit']}")
    if a.pickle:
        for per_case in results.values():       # the settled simulations hold callables: not pickled
            for v in per_case.values():
                if isinstance(v, fs.FOSResult):
                    v.settled.sim = None
        with open(a.pickle, "wb") as fh:
            pickle.dump({"rows": rows, "results": results}, fh)


if __name__ == "__main__":
    main()
