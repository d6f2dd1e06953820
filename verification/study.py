"""Geometry variation studies of the dike cases on Dask (issues 6 and 14).

``python -m verification study [CASE.toml] --vary landside_slope=1.5,2,3 --vary river_level=0.1,0.18``
builds every combination of the values (cartesian product) from the base case: the case file
(docs/case_file.md; default ``verification/cases/dike_default.toml``; ``--geometry FILE.toml``
is the older spelling) with ``dataclasses.replace`` on its ``DikeGeometry``, which
re-validates it; invalid combinations are listed (``invalid_variants.csv`` and the log) and
skipped. Without ``--vary`` the base case alone runs. Unknown field names or values that are
not numbers raise ``ValueError`` at once, and so does a study where no variant is valid (the
message names the field and the allowed range). When ``section_x`` is not varied, each variant
gets the case's sections on its own geometry (named sections such as ``toe`` move with it).
SPH runs at the case's particle spacing and the FEM at the case's element size, unless
``--dx`` / ``--element-size`` override them or ``particle_spacing`` / ``element_size`` is
varied; the material and the SPH settling conductivity are the case's. The study prints, per
variant, the spacing, element size and sections it runs, then a progress line every
``--progress-every`` seconds with the running tasks and their elapsed time.

Each variant runs the FEM reference and SPH (``--model``, default the case's
``[models] corrections``) for each case (``--case``; default the case file's ``[models] cases``
when given, else ``dike_dry`` when no water field and no ``k`` is varied; when one is, the water
case, and ``dike_dry`` beside it only if a geometry field other than the water's is varied too,
since the dry case ignores the water), one Dask task per run.

Seepage (issue 12; ``verification.study_seepage``). A variant whose water is not a horizontal
table (river above the landside water) runs the ``dike_seepage`` case (FEM steady seepage at the
variant's levels + ``dike_seepage_sph.run_dike``) instead of ``dike_groundwater``; a level one
runs ``dike_groundwater`` (``--case dike_seepage`` refuses it: no flow). ``k`` (m/s) is a study
field of the seepage case (default 1 m/s, the case's; it does not enter the static cases, which
run once for all k). Before any work a seepage variant that no engine can make steady is refused,
with the reason, in the log and ``invalid_variants.csv``: overtopping (freeboard < dx), landside
water below the ground, a river under two free-water rows, an inertia number above
``--max-inertia`` (0.1), more SPH steps than ``--max-steps`` (100,000; the estimate from the case's
own t_end and dt rule). SPH spacing: ``--dx`` or the case's own default (foundation depth / 3), not
the static case file's; FEM element size ``--element-size`` or the case's 0.01 m. A seepage run
that misses the steadiness gate (in/out rates within 2%, phreatic line still within 1 dx) is
``settled = False``. Its rows are the ``dike_seepage`` comparison and run rows; figure
``OUT/study_seepage.png``.

Static cases, one Dask task per run; a run whose SPH state did not settle is marked ``settled = False`` in the
table and drawn as a red cross in the figure (its numbers are not those of a static state); the comparison rows of ``verification.cases.dike.comparison_rows`` are gathered, the
variant parameters added as columns, sorted, and written to ``OUT/study_metrics.csv`` with a
summary figure ``OUT/study_syy_rel_l2.png`` (relative L2 of syy against FEM per section; also
``study_syy_eff_rel_l2.png`` for the effective stress when the groundwater case runs).

Scheduler: a ``LocalCluster`` (processes, 2 workers x 1 thread, ``NUMBA_NUM_THREADS=1``) by
default, without the Dask dashboard (its HTTP server binds a free port, so a second study beside
a first does not clash on 8787; ``--dashboard`` starts the dashboard and prints its address),
or ``--scheduler ADDRESS`` for an existing cluster. Every task is deterministic (each
sets numba to one thread), so the table is the same either way, apart from the wall-time rows
(``TIMING_METRICS``).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import itertools
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from .geometry import DikeGeometry, default_geometry
from .results import REPORTS_DIR, atomic_write_text
from .study_seepage import (MAX_INERTIA, MAX_STEPS, SeepageRefused, check_k, fem_seepage_task, is_sloped,
                            plan_seepage, seepage_rows_task, sph_seepage_task)
from .study_failure import STRENGTH_FIELDS, check_strength, failure_rows_task, fem_fos_task, sph_fos_task, strength_of

CASES = ("dike_dry", "dike_groundwater", "dike_seepage", "dike_failure_dry")
STATIC_CASES = ("dike_dry", "dike_groundwater")
WATER_FIELDS = ("river_level", "landside_water_level", "phreatic_line")
# case parameters a study varies (not DikeGeometry fields): k of dike_seepage, the strength of
# dike_failure_dry (study_failure.py)
CASE_FIELDS = ("k",) + STRENGTH_FIELDS
FIELD_CASES = {"k": "dike_seepage", "cohesion": "dike_failure_dry", "friction_angle": "dike_failure_dry"}
TIMING_METRICS = ("wall_s", "fem_wall_s")
ROW_COLUMNS = ["case", "model", "quantity", "section", "metric", "value", "unit"]


# ----------------------------------------------------------------------------- variants
def parse_vary(items) -> dict[str, list]:
    """``["landside_slope=1.5,2", ...]`` -> ``{"landside_slope": [1.5, 2.0]}``; 'none' -> None."""
    out = {}
    for it in items:
        name, sep, vals = it.partition("=")
        name = name.strip()
        if not sep or not name or not vals.strip():
            raise ValueError(f"--vary {it!r}: expected NAME=V1,V2,... (e.g. landside_slope=1.5,2,3)")
        out[name] = [None if v.strip().lower() == "none" else v.strip() for v in vals.split(",")]
    return out


def _value(name, v):
    if v is None or isinstance(v, (int, float)) and not isinstance(v, bool):
        return None if v is None else float(v)
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ValueError(f"study field {name!r}: value {v!r} is not a number") from None


def build_variants(variants: dict, base: DikeGeometry | None = None, sections=None):
    """Cartesian product of ``variants`` applied to ``base`` (no variants: the base alone).

    ``sections`` (a ``case_file.SectionsTable``) places the sections on every variant (named
    ones move with the geometry); without it, a base on its default sections gives each variant
    its own default sections. ``k`` (``CASE_FIELDS``) is a seepage-case parameter, not a
    geometry field: it stays in ``params`` and is checked here (finite, > 0). Returns
    ``(valid, invalid)``: ``valid`` a list of ``(params, geometry)``, ``invalid`` a list of
    ``(params, reason)``. Raises ``ValueError`` for an unknown field, a non-numeric value, a bad
    ``k``, or when no combination is valid.
    """
    base = base or default_geometry()
    fields = {f.name for f in dataclasses.fields(DikeGeometry)}
    allowed = sorted((fields - {"phreatic_line", "section_x"}) | set(CASE_FIELDS))
    for name, vals in variants.items():
        if name not in allowed:
            raise ValueError(f"unknown study field {name!r}; allowed: {', '.join(allowed)}")
        if not len(vals):
            raise ValueError(f"study field {name!r}: no values given")
    names = list(variants)
    values = [[_value(n, v) for v in variants[n]] for n in names]
    for n, vals in zip(names, values):
        if n == "k":
            for v in vals:
                check_k(v)
        if n in STRENGTH_FIELDS:
            for v in vals:
                check_strength(n, v)
    own_sections = np.allclose(base.section_x, base.default_sections())
    valid, invalid = [], []
    for combo in itertools.product(*values):
        params = dict(zip(names, combo))
        gp = {k: v for k, v in params.items() if k not in CASE_FIELDS}
        try:
            g = dataclasses.replace(base, **gp, **({"section_x": None} if own_sections or sections else {}))
            if sections is not None:
                g = dataclasses.replace(g, section_x=sections.positions(g))
            valid.append((params, g))
        except ValueError as e:
            invalid.append((params, str(e)))
    if not valid:
        reasons = "; ".join(f"{_label(p)}: {r}" for p, r in invalid)
        raise ValueError(f"no valid variant: {reasons}")
    return valid, invalid


def field_unit(name: str) -> str:
    """Axis unit of a study field: slopes are horizontal:vertical, k m/s, the rest lengths in m."""
    units = {"k": "[m/s]", "cohesion": "[Pa]", "friction_angle": "[deg]"}
    return "[-] (horizontal:vertical)" if name.endswith("_slope") else units.get(name, "[m]")


def _label(params) -> str:
    params = {k: v for k, v in params.items() if not (k in CASE_FIELDS and v is None)}
    if not params:
        return "base case"
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())


@dataclasses.dataclass
class Run:
    """One planned case of one variant: ``plan`` (a ``study_seepage.SeepagePlan``) for dike_seepage."""
    params: dict
    case: str
    geometry: DikeGeometry
    plan: object = None

    @property
    def label(self) -> str:
        return _label(self.params)


def default_cases(variants: dict) -> tuple:
    """``dike_dry`` for a geometry study; the water case (routed per variant) when a water field or
    ``k`` is varied, with ``dike_dry`` beside it only if another geometry field is varied too."""
    if set(variants) & set(STRENGTH_FIELDS):
        return ("dike_failure_dry",)
    water = set(variants) & (set(WATER_FIELDS) | {"k"})
    if not water:
        return ("dike_dry",)
    return (("dike_dry",) if set(variants) - water else ()) + ("dike_groundwater",)


def plan_runs(valid, cases, variants=(), dx=None, max_steps=MAX_STEPS, max_inertia=MAX_INERTIA):
    """Route every valid variant to its cases: ``dike_groundwater`` becomes ``dike_seepage`` where
    the water is not a horizontal table; ``dike_seepage`` is admitted by
    ``study_seepage.plan_seepage`` (at ``dx``, None: the case's default spacing, or the variant's
    ``particle_spacing`` when that field is varied) or refused with its reason. The static cases
    do not depend on ``k``: they run once per geometry (``k`` None in their params). Returns
    ``(runs, refused)``; raises ``ValueError`` when ``k`` is varied and no variant is sloped."""
    k_varied = "k" in variants
    if k_varied and not any(is_sloped(g) for _, g in valid):
        raise ValueError("study field 'k' only enters the dike_seepage case, and no variant's water is sloped "
                         "(river_level above landside_water_level): vary river_level too")
    from .cases.dike_seepage_sph import DEFAULT_K
    runs, refused, seen = [], [], set()
    for params0, g in valid:
        sloped = is_sloped(g)
        for c in cases:
            case = "dike_seepage" if c == "dike_groundwater" and sloped else c
            # a case field of another case (k of the seepage, the strength of the FOS) is left out
            # of this case's run, which then runs once for all its values
            params = {**params0, **{f: None for f in CASE_FIELDS if f in params0 and FIELD_CASES[f] != case}}
            if case == "dike_seepage":
                if (case, _label(params)) in seen:
                    continue
                seen.add((case, _label(params)))
                sdx = g.particle_spacing if "particle_spacing" in variants else dx
                try:
                    plan = plan_seepage(g, params.get("k", DEFAULT_K), sdx, max_steps, max_inertia)
                except SeepageRefused as e:
                    refused.append((params, f"dike_seepage: {e}"))
                    continue
                runs.append(Run(dict(params), case, g, plan))
                continue
            p = dict(params)
            if (case, _label(p)) not in seen:
                seen.add((case, _label(p)))
                runs.append(Run(p, case, g))
    return runs, refused


# ----------------------------------------------------------------------------- tasks
@contextlib.contextmanager
def _task_env():
    """One numba thread per task (deterministic, and fast for these sizes)."""
    import numba
    n0 = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(n0)


def fem_task(geometry: DikeGeometry, groundwater: bool, element_size=None, material=None):
    """FEM section profiles (the solution itself does not pickle), wall time and dofs."""
    from .cases.dike import fem_dike
    kw = {} if element_size is None else {"element_size": element_size}
    if material is not None:
        kw["material"] = material
    with _task_env():
        sol, prof, seconds = fem_dike(geometry, groundwater, **kw)
    return prof, seconds, int(getattr(sol, "n_dofs", 0)), kw.get("element_size", float("nan"))


def sph_task(geometry: DikeGeometry, groundwater: bool, correction: str, dx: float, material=None, k_settle=None):
    from .cases.dike import run_sph_dike
    kw = {} if material is None else {"material": material}
    if k_settle is not None:
        kw["k_settle"] = k_settle
    with _task_env():
        return run_sph_dike(geometry, groundwater, correction, dx=dx, **kw)


def rows_task(params: dict, case: str, correction: str, geometry: DikeGeometry, fem, sph) -> list[dict]:
    """Metrics rows of one SPH run against its FEM reference, with the variant columns."""
    from .cases.dike import MODEL_NAMES, comparison_rows
    from .results import metric_row
    prof, fem_s, n_dofs = fem[:3]
    rows = comparison_rows(case, MODEL_NAMES[correction], sph, prof, geometry.section_x)
    rows += [metric_row(case, "fem", "fem_wall_s", fem_s, "s"), metric_row(case, "fem", "n_dofs", n_dofs, "-")]
    extra = {**params, "variant": _label(params), "section_x": ",".join(f"{s:.4g}" for s in geometry.section_x),
             "dx": sph.dx, "element_size": float(fem[3]) if len(fem) > 3 else float("nan"),
             "settled": bool(sph.converged)}
    return [{**extra, **r} for r in rows]


# ----------------------------------------------------------------------------- driver
@contextlib.contextmanager
def _client(scheduler=None, n_workers=2, dashboard=False, log=print):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as c:
            yield c
        return
    # Without --dashboard: no dashboard, and the scheduler's HTTP server on a free port (with
    # dashboard_address=None it still binds 8787, and a second study warns that it is taken).
    dash = dict(dashboard_address=":8787") if dashboard else dict(dashboard_address=":0",
                                                                  scheduler_kwargs={"dashboard": False})
    old = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"   # inherited by the worker processes too
    try:
        with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, **dash,
                          env={"NUMBA_NUM_THREADS": "1"}, silence_logs=logging.ERROR) as cl, Client(cl) as c:
            if dashboard:
                log(f"study: Dask dashboard at {c.dashboard_link}")
            yield c
    finally:
        if old is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = old


def _base_case(case=None):
    """The study's base: a ``case_file.DikeCase`` (default: the shipped default case)."""
    from .case_file import default_case
    return case if case is not None else default_case()


def run_study(variants: dict, cases=None, dx=None, scheduler=None, out_dir=None,
              models=None, base: DikeGeometry | None = None, n_workers=2, log=print,
              figure=True, case=None, element_size=None, dashboard=False, progress_every=30.0,
              max_steps=MAX_STEPS, max_inertia=MAX_INERTIA, fem_only=False) -> pd.DataFrame:
    """Run every valid variant x case x SPH model (plus FEM) on Dask; return the sorted table.

    ``case`` (a ``case_file.DikeCase``, default the shipped default case) is the base: its
    geometry (or ``base``, a DikeGeometry, instead), sections, material, SPH settling
    conductivity, corrections (unless ``models``), particle spacing (unless ``dx``) and FEM
    element size (unless ``element_size``). ``cases`` defaults to the case file's
    ``[models] cases`` when it names them, else ``default_cases(variants)``. ``dike_groundwater``
    runs as ``dike_seepage`` on a variant with sloped water (``plan_runs``; the seepage case's own
    spacing and element size unless ``dx`` / ``element_size``; ``max_steps``, ``max_inertia``
    its admission limits, module ``study_seepage``). ``dike_failure_dry`` is the factor of safety of
    the dry dike (module ``study_failure``: FEM strength reduction and, unless ``fem_only``, the SPH
    one for ``models`` none / both, at that case's own spacing and mesh unless ``dx`` /
    ``element_size``).

    The table has the variant columns (one per varied field, ``variant``, ``section_x``,
    ``dx``, ``element_size``, ``settled``) followed by the metrics columns (case, model,
    quantity, section, metric, value, unit). Written to ``out_dir/study_metrics.csv`` (and the
    figure) unless ``out_dir`` is None.
    """
    from dask.distributed import wait
    dc = _base_case(case)
    if cases is None:
        cases = dc.models.cases or default_cases(variants)
    models = tuple(models) if models else tuple(dc.models.corrections)
    bad = [c for c in cases if c not in CASES]
    if bad or not cases:
        raise ValueError(f"cases {list(cases)}: allowed {list(CASES)}")
    bad = [m for m in models if m not in ("none", "both", "shepard", "gradient")]
    if bad or not models:
        raise ValueError(f"models {list(models)}: allowed none, both, shepard, gradient")
    if "dike_failure_dry" in cases and not fem_only:
        from .study_failure import check_models
        check_models(models)
    for name, v in (("dx", dx), ("element_size", element_size)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0):
            raise ValueError(f"study '{name}' must be a number > 0 in m (got {v!r})")
    for name, v in (("max_steps", max_steps), ("max_inertia", max_inertia)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v > 0):
            raise ValueError(f"study '{name}' must be a finite number > 0 (got {v!r})")
    geom = base if base is not None else dc.geometry
    valid, invalid = build_variants(variants, geom, sections=None if base is not None else dc.sections)
    for p, r in invalid:
        log(f"study: skipped invalid variant {_label(p)}: {r}")
    if set(variants) & set(WATER_FIELDS) and not set(cases) & {"dike_groundwater", "dike_seepage"}:
        log("study: note: a water field is varied but only the dry case runs (it ignores the water)")
    runs, refused = plan_runs(valid, cases, variants, dx, max_steps, max_inertia)
    for p, r in refused:
        log(f"study: refused {_label(p)}: {r}")
    if not runs:
        raise ValueError("no variant can run: " + "; ".join(f"{_label(p)}: {r}" for p, r in refused))
    # a varied resolution field counts; else the flag, else the case file's resolution
    own_dx, own_h = "particle_spacing" in variants, "element_size" in variants
    dx0 = float(dx) if dx is not None else dc.resolution.particle_spacing
    h0 = float(element_size) if element_size is not None else dc.resolution.element_size
    from .cases.dike_seepage_sph import FEM_ELEMENT_SIZE
    h_seep = float(element_size) if element_size is not None else FEM_ELEMENT_SIZE
    t0 = time.perf_counter()
    rows, failed = [], []
    with _client(scheduler, n_workers, dashboard=dashboard, log=log) as client:
        futs, labels = {}, {}
        for run in runs:
            params, g, case_name, lab = run.params, run.geometry, run.case, run.label
            h = g.element_size if own_h else (h_seep if case_name == "dike_seepage" else h0)
            if case_name == "dike_failure_dry":
                c_f, phi_f = strength_of(params)
                h_f = g.element_size if own_h else element_size     # None: the FOS case's own mesh
                dx_f = g.particle_spacing if own_dx else dx            # None: the FOS case's own spacing
                fm = () if fem_only else models
                log(f"study: {lab}: dike_failure_dry, c = {c_f:g} Pa, phi = {phi_f:g} deg: FEM strength reduction"
                    + (f" (element size {h_f:g} m)" if h_f else "") + (", SPH " + ", ".join(fm) if fm else ", FEM only")
                    + (f" at dx = {dx_f:g} m" if fm and dx_f else ""))
                fem = client.submit(fem_fos_task, g, c_f, phi_f, h_f, pure=False)
                labels[fem.key] = f"{lab} {case_name} fem"
                if not fm:
                    rf = client.submit(failure_rows_task, params, lab, g, c_f, phi_f, fem, pure=False)
                    futs[rf] = (params, case_name, "fem")
                    labels[rf.key] = f"{lab} {case_name} fem (rows)"
                for m in fm:
                    sph = client.submit(sph_fos_task, g, c_f, phi_f, m, dx_f, fem, pure=False)
                    labels[sph.key] = f"{lab} {case_name} {m}"
                    rf = client.submit(failure_rows_task, params, lab, g, c_f, phi_f, fem, sph, pure=False)
                    futs[rf] = (params, case_name, m)
                    labels[rf.key] = f"{lab} {case_name} {m} (rows)"
                continue
            if case_name == "dike_seepage":
                pl = run.plan
                log(f"study: {lab}: dike_seepage, k = {pl.k:g} m/s, river at {100 * pl.river_fraction:.0f}% of the "
                    f"dike height: SPH dx = {pl.dx:g} m, t_s = {pl.time_scale:.3g} s, t_end = {pl.t_end:.3g} s, "
                    f"about {pl.steps:,} steps of {pl.dt:.3g} s, inertia number {pl.inertia:.3g}; FEM element size "
                    f"{h:g} m; sections x = " + ", ".join(f"{x:.4g}" for x in g.section_x) + " m; models "
                    + ", ".join(models))
                fem = client.submit(fem_seepage_task, pl, h, pure=False)
                labels[fem.key] = f"{lab} {case_name} fem"
                for m in models:
                    sph = client.submit(sph_seepage_task, pl, m, pure=False)
                    labels[sph.key] = f"{lab} {case_name} {m}"
                    rf = client.submit(seepage_rows_task, params, lab, pl, fem, sph, pure=False)
                    futs[rf] = (params, case_name, m)
                    labels[rf.key] = f"{lab} {case_name} {m} (comparison rows)"
                continue
            sdx = g.particle_spacing if own_dx else dx0
            log(f"study: {lab}: {case_name}, SPH dx = {sdx:g} m, FEM element size {h:g} m, sections x = "
                + ", ".join(f"{x:.4g}" for x in g.section_x) + " m; models " + ", ".join(models))
            gw = case_name == "dike_groundwater"
            fem = client.submit(fem_task, g, gw, h, dc.material, pure=False)
            labels[fem.key] = f"{lab} {case_name} fem"
            for m in models:
                sph = client.submit(sph_task, g, gw, m, sdx, dc.material, dc.models.k_settle, pure=False)
                labels[sph.key] = f"{lab} {case_name} {m}"
                rf = client.submit(rows_task, params, case_name, m, g, fem, sph, pure=False)
                futs[rf] = (params, case_name, m)
                labels[rf.key] = f"{lab} {case_name} {m} (comparison rows)"
        n = len(futs)
        log(f"study: {len(valid)} variant(s), {len(runs)} case run(s) ({len(refused)} refused) x {len(models)} "
            f"SPH model(s): {n} comparison task(s)")
        pending, done_n, seen, last = set(futs), 0, {}, time.perf_counter()
        while pending:
            try:
                finished, pending = wait(list(pending), timeout=max(1.0, float(progress_every or 30.0)),
                                         return_when="FIRST_COMPLETED")
            except TimeoutError:      # nothing finished in this interval: report what runs
                finished = set()
            for f in finished:
                done_n += 1
                params, case_name, m = futs[f]
                if f.status == "error":
                    failed.append((params, f"{case_name} {m}: {f.exception()!r}"))
                    log(f"study: {done_n}/{n} FAILED ({_label(params)}, {case_name}, {m}): {f.exception()!r}")
                    continue
                res = f.result()
                rows += res
                settled = all(r.get("settled", True) for r in res)
                el = time.perf_counter() - t0
                log(f"study: {done_n}/{n} done ({_label(params)}, {case_name}, {m})"
                    + ("" if settled else " NOT SETTLED") + f", {el:.0f} s, ETA {el / done_n * (n - done_n):.0f} s")
            now = time.perf_counter()
            if pending and progress_every and (not finished or now - last >= progress_every):
                last = now
                running = []
                try:
                    for keys in client.processing().values():
                        for k in keys:
                            if k in labels:
                                seen.setdefault(k, now)
                                running.append(f"{labels[k]} {now - seen[k]:.0f} s")
                except Exception:     # progress is informative only
                    pass
                log(f"study: {done_n}/{n} done, elapsed {now - t0:.0f} s; running: "
                    + ("; ".join(running) if running else "(waiting for a worker)"))
    if not rows:
        raise RuntimeError("every study run failed: " + "; ".join(r for _, r in failed))
    names = list(variants)
    df = pd.DataFrame(rows)
    df = df[names + ["variant", "section_x", "dx", "element_size", "settled"] + ROW_COLUMNS]
    df = df.drop_duplicates(subset=names + ["case", "model", "quantity", "section", "metric"])  # one fem row per case
    df = df.sort_values(names + ["case", "model", "quantity", "section", "metric"], kind="stable").reset_index(drop=True)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "study_metrics.csv", df.to_csv(index=False, float_format="%.10g"))
        skipped = invalid + refused + failed
        if skipped:
            atomic_write_text(out / "invalid_variants.csv", pd.DataFrame(
                [{"variant": _label(p), "reason": r} for p, r in skipped]).to_csv(index=False))
        if figure:
            static = df[df.case.isin(STATIC_CASES)]
            if len(static):
                summary_figure(static, names, out / "study_syy_rel_l2.png")
                if "dike_groundwater" in set(static.case) and (static.quantity == "syy_eff").any():
                    summary_figure(static, names, out / "study_syy_eff_rel_l2.png", quantity="syy_eff")
            if (df.case == "dike_failure_dry").any():
                from .study_failure import fos_figure
                fos_figure(df, names, out / "study_fos.png")
            seep = df[df.case == "dike_seepage"]
            if len(seep):
                seepage_figure(seep, names, out / "study_seepage.png", refused=[_label(p) for p, _ in refused])
    log(f"study: {len(df)} rows, {len(failed)} failed run(s), {time.perf_counter() - t0:.0f} s")
    return df


def summary_figure(df: pd.DataFrame, names, path, quantity="syy"):
    """Relative L2 of ``quantity`` against FEM per section (columns) and case (rows)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = df[(df.metric == "rel_l2_vs_fem") & (df.quantity == quantity)]
    qlab = f"effective {quantity[:-4]}'" if quantity.endswith("_eff") else quantity
    cases = sorted(d.case.unique())
    variants = d.drop_duplicates("variant")[list(names) + ["variant"]].sort_values(list(names))["variant"].tolist()
    xs = {v: i for i, v in enumerate(variants)}
    ticks = [v.split("=", 1)[1] if len(names) == 1 else v.replace(", ", "\n") for v in variants]
    unsettled_label = True
    style = {"sph_uncorrected": dict(color="tab:red", ls="--", marker="s"),
             "sph_corrected": dict(color="tab:blue", ls="-", marker="o")}
    fig, axes = plt.subplots(len(cases), 3, figsize=(12, 3.4 * len(cases) + 0.6), squeeze=False, sharey=True)
    for r, case in enumerate(cases):
        for s, ax in enumerate(axes[r], start=1):
            for m, g in d[(d.case == case) & (d.section == str(s))].groupby("model"):
                g = g.assign(i=g.variant.map(xs)).sort_values("i")
                ax.plot(g.i, 100 * g.value, label=m.replace("sph_", "SPH "), **style.get(m, {}))
                bad = g[~g.settled.astype(bool)] if "settled" in g else g.iloc[:0]
                if len(bad):   # an unsettled SPH state is not the static state the FEM computes
                    ax.plot(bad.i, 100 * bad.value, "x", color="red", ms=11, mew=2,
                            label="not settled" if unsettled_label else None)
                    unsettled_label = False
            ax.axhline(2.0, color="0.5", lw=0.8, ls=":")
            ax.set_xticks(range(len(variants)), ticks, fontsize=7)
            ax.set_xlim(-0.3, len(variants) - 0.7)
            ax.set_title(f"{case}, section {s}", fontsize=9)
            ax.grid(alpha=0.3, which="both")
            if s == 1:
                ax.set_ylabel(f"rel. L2 of {qlab} vs FEM [%]", fontsize=8)
            if r == len(cases) - 1:
                ax.set_xlabel(f"{names[0]} {field_unit(names[0])}" if len(names) == 1 else "variant", fontsize=8)
    axes[0, 0].set_ylim(0, 1.08 * max(2.0, 100 * float(d.value.max())))   # shared by all panels
    axes[0, 0].legend(fontsize=7, title="dotted: 2 % goal", title_fontsize=7)
    dxs = ", ".join(f"{v:g}" for v in sorted(df.dx.unique()))
    fig.suptitle(f"Geometry study: {qlab} (SPH at initial positions, dx = {dxs} m) against FEM", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


SEEPAGE_PANELS = (("discharge_rel_err_vs_fem", "", "discharge vs FEM [%]", 100, (-5, 5)),
                  ("phreatic_mean_dist_dx", "", "phreatic line mean / max distance [dx]", 1, (1, 2)),
                  ("steady_rate_mismatch", "", "in/out rate mismatch [%]", 100, (2,)),
                  ("rel_l2_vs_fem", "p", "p rel. L2 vs FEM [%] (sections 1-3)", 100, (5,)),
                  ("rel_l2_vs_fem", "syy_eff", "effective syy' rel. L2 vs FEM [%]", 100, (3,)),
                  ("rel_l2_vs_fem", "syy", "total syy rel. L2 vs FEM [%]", 100, (2,)))


def seepage_table(df: pd.DataFrame) -> pd.DataFrame:
    """One line per seepage variant and SPH model: the acceptance rows of issue 12, formatted."""
    d = df[(df.case == "dike_seepage") & df.model.str.startswith("sph")]
    out = []
    for (v, m), g in d.groupby(["variant", "model"], sort=False):
        val = {(r.metric, r.quantity, r.section): r.value for r in g.itertuples()}
        row = {"variant": v, "model": m,
               "discharge": f"{100 * val.get(('discharge_rel_err_vs_fem', '', ''), np.nan):+.1f}%",
               "phreatic mean/max [dx]": f"{val.get(('phreatic_mean_dist_dx', '', ''), np.nan):.2f} / "
                                         f"{val.get(('phreatic_max_dist_dx', '', ''), np.nan):.2f}",
               "in/out": f"{100 * val.get(('steady_rate_mismatch', '', ''), np.nan):.1f}%"}
        for q in ("p", "syy_eff", "syy"):
            row[f"{q} s1/s2/s3"] = " / ".join(f"{100 * val.get(('rel_l2_vs_fem', q, str(s)), np.nan):.1f}"
                                              for s in (1, 2, 3)) + "%"
        row["steady"] = "yes" if g.settled.astype(bool).all() else "NO"
        out.append(row)
    return pd.DataFrame(out)


def seepage_figure(df: pd.DataFrame, names, path, refused=()):
    """The dike_seepage rows of a study against the variants: discharge, phreatic line, in/out
    mismatch, and p, syy', syy per section (markers 1-3), one colour per SPH model; the
    acceptance of issue 12 dotted; unsettled runs crossed in red; refused variants listed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = df[df.case == "dike_seepage"]
    variants = d.drop_duplicates("variant")[list(names) + ["variant"]].sort_values(list(names))["variant"].tolist()
    xs = {v: i for i, v in enumerate(variants)}
    ticks = ["\n".join(p.split("=", 1)[-1] for p in v.split(", ")) for v in variants]   # values only; the fields in the x label
    colors = {"sph_uncorrected": "tab:red", "sph_corrected": "tab:blue", "sph_shepard": "tab:green",
              "sph_gradient": "tab:orange"}
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), squeeze=False)
    crossed = False
    for ax, (metric, q, title, scale, gates) in zip(axes.flat, SEEPAGE_PANELS):
        sel = d[(d.metric == metric) & (d.quantity == q) & d.model.str.startswith("sph")]
        series = [(None, sel[sel.section == ""])] if metric != "rel_l2_vs_fem" else \
            [(s, sel[sel.section == str(s)]) for s in (1, 2, 3)]
        if metric == "phreatic_mean_dist_dx":
            series = [("mean", sel), ("max", d[(d.metric == "phreatic_max_dist_dx") & d.model.str.startswith("sph")])]
        for tag, g0 in series:
            for m, g in g0.groupby("model"):
                g = g.assign(i=g.variant.map(xs)).sort_values("i")
                mk = {None: "o", 1: "o", 2: "s", 3: "^", "mean": "o", "max": "v"}[tag]
                lab = m.replace("sph_", "SPH ") + ("" if tag is None else f" {tag}" if isinstance(tag, str)
                                                   else f" section {tag}")
                ax.plot(g.i, scale * g.value, marker=mk, ls="-" if tag in (None, 1, "mean") else ":",
                        color=colors.get(m, "k"), label=lab, ms=5)
                bad = g[~g.settled.astype(bool)]
                if len(bad):
                    ax.plot(bad.i, scale * bad.value, "x", color="red", ms=10, mew=1.8,
                            label=None if crossed else "not steady (gate missed)")
                    crossed = True
        for gv in gates:
            ax.axhline(gv, color="0.4", lw=0.8, ls=":")
        ax.set_title(title, fontsize=9)
        ax.set_xticks(range(len(variants)), ticks, fontsize=7)
        ax.set_xlim(-0.3, len(variants) - 0.7)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6)
    dxs = ", ".join(f"{v:g}" for v in sorted(d.dx.unique()))
    for ax in axes[-1]:
        ax.set_xlabel(" / ".join(f"{n} {field_unit(n)}" for n in names), fontsize=8)
    fig.suptitle("Seepage study (dike_seepage, tension positive, p compression positive): SPH against FEM, "
                 f"dx = {dxs} m; dotted: issue 12 acceptance", fontsize=9)
    fig.tight_layout(rect=(0, 0.05 if refused else 0, 1, 1))
    if refused:
        fig.text(0.01, 0.01, "refused (not run, reasons in invalid_variants.csv): " + "; ".join(refused),
                 fontsize=7, wrap=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m verification study", description=__doc__.split("\n\n")[0],
                                 epilog="Without --vary the base case alone runs. docs/case_file.md describes the "
                                        "case file.")
    ap.add_argument("case_file", nargs="?", default=None, metavar="CASE.toml",
                    help="base case file (default: verification/cases/dike_default.toml)")
    ap.add_argument("--vary", action="append", default=[], metavar="FIELD=V1,V2,...",
                    help="geometry field and its values (repeatable; the cartesian product is run)")
    ap.add_argument("--case", action="append", choices=CASES,
                    help="case to run (repeatable; default: the case file's [models] cases if given, else "
                         "dike_dry, or the water case when a water field or k is varied, dike_failure_dry when "
                         "cohesion or friction_angle is varied; dike_groundwater runs as dike_seepage where "
                         "the water is not a horizontal table)")
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS,
                    help="refuse a seepage variant whose SPH run needs more steps (default %(default)d)")
    ap.add_argument("--max-inertia", type=float, default=MAX_INERTIA,
                    help="refuse a seepage variant whose inertia number k^2 dH / (2 g n^2 L^2) is larger "
                         "(default %(default)g)")
    ap.add_argument("--model", action="append", choices=("none", "both", "shepard", "gradient"),
                    help="SPH correction (repeatable; default: the case file's [models] corrections)")
    ap.add_argument("--dx", type=float, default=None,
                    help="SPH particle spacing, m (default: the case file's [resolution] particle_spacing)")
    ap.add_argument("--element-size", type=float, default=None,
                    help="FEM element size, m (default: the case file's [resolution] element_size)")
    ap.add_argument("--fem-only", action="store_true",
                    help="dike_failure_dry: the FEM factor of safety only (no SPH strength reduction)")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler (default: local cluster)")
    ap.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    ap.add_argument("--dashboard", action="store_true", help="start the Dask dashboard of the local cluster (port 8787)")
    ap.add_argument("--progress-every", type=float, default=30.0, metavar="SECONDS",
                    help="print the running tasks at least this often (default %(default)g)")
    ap.add_argument("--geometry", default=None, help="base geometry or case TOML (older spelling of CASE.toml)")
    ap.add_argument("--out", default=str(REPORTS_DIR / "study"), help="output directory (default reports/study)")
    a = ap.parse_args(argv)
    try:
        from .__main__ import check_out_dir
        from .case_file import load_case
        if a.case_file and a.geometry:
            raise ValueError("give the base case once: CASE.toml or --geometry, not both")
        if a.workers < 1:
            raise ValueError(f"--workers must be an integer >= 1 (got {a.workers})")
        variants = parse_vary(a.vary)
        path = a.case_file or a.geometry
        case, base = None, None
        if path:
            import tomllib
            from .case_file import is_case_file
            try:
                with open(path, "rb") as f:
                    data = tomllib.load(f)
            except (OSError, tomllib.TOMLDecodeError):
                data = {"material": None}   # load_case names the problem
            if is_case_file(data):
                case = load_case(path)
            else:                           # a bare [geometry] file (the older form)
                base = DikeGeometry.from_toml(path)
        check_out_dir(a.out)
        df = run_study(variants, cases=tuple(a.case) if a.case else None, dx=a.dx, element_size=a.element_size,
                       scheduler=a.scheduler, out_dir=a.out, models=tuple(a.model) if a.model else None,
                       base=base, case=case, n_workers=a.workers, dashboard=a.dashboard,
                       progress_every=a.progress_every, max_steps=a.max_steps, max_inertia=a.max_inertia,
                       fem_only=a.fem_only)
    except ValueError as e:
        print(f"study: error: {e}", file=sys.stderr)
        return 2
    if (df.case == "dike_failure_dry").any():
        from .study_failure import fos_table
        print("dike_failure_dry: factor of safety (strength reduction; SPH rel. error against the FEM):")
        print(fos_table(df).to_string(float_format=lambda v: f"{v:.4g}"))
        first = df[(df.case == "dike_failure_dry") & (df.metric == "fem_first_increment") & (df.value > 0)]
        for v in first.variant:
            print(f"study: {v}: the FEM failed at its first SRF increment (fos_lo = 1): on this dike that has been "
                  "the solver's failure, not the body's (docs/study_failure.md); check it on another mesh")
    seep = df[df.case == "dike_seepage"]
    if len(seep):
        print("dike_seepage against FEM (tension positive, p compression positive):")
        print(seepage_table(seep).to_string())
    df = df[df.case.isin(STATIC_CASES)]
    if not len(df):
        print(f"written to {a.out}")
        return 0
    t = df[(df.metric == "rel_l2_vs_fem") & (df.quantity == "syy")]
    tab = t.pivot_table(index=["variant", "case", "model"], columns="section", values="value")
    settled = t.groupby(["variant", "case", "model"]).settled.all()
    tab["settled"] = settled.reindex(tab.index).map({True: "yes", False: "NO (not a static state)"})
    print("syy rel. L2 vs FEM per section (SPH at initial positions):")
    print(tab.to_string(float_format=lambda v: f"{100 * v:.2f}%"))
    if not settled.all():
        print("study: runs marked NO did not settle: their numbers are not comparable with the FEM's static state")
    print(f"written to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
