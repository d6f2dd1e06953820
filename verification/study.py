"""Geometry variation studies of the dike cases on Dask (issue 6).

``python -m verification.study --vary landside_slope=1.5,2,3 --vary river_level=0.1,0.18``
builds every combination of the values (cartesian product) from the one ``DikeGeometry``
(``default_geometry()`` or ``--geometry FILE.toml``) with ``dataclasses.replace``, which
re-validates it; invalid combinations are listed (``invalid_variants.csv`` and the log) and
skipped. Unknown field names or values that are not numbers raise ``ValueError`` at once, and
so does a study where no variant is valid (the message names the field and the allowed range).
When ``section_x`` is not varied and the base uses the default sections, each variant gets its
own default sections (crest centre, landside mid-slope, near the toe). SPH runs at ``--dx`` and
the FEM at its default element size unless ``particle_spacing`` / ``element_size`` is varied.

Each variant runs the FEM reference and SPH (``--model`` none/both, default both) for each case
(``dike_dry`` and, by default when a water field is varied, ``dike_groundwater``), one Dask task
per run; the comparison rows of ``verification.cases.dike.comparison_rows`` are gathered, the
variant parameters added as columns, sorted, and written to ``OUT/study_metrics.csv`` with a
summary figure ``OUT/study_syy_rel_l2.png`` (relative L2 of syy against FEM per section; also
``study_syy_eff_rel_l2.png`` for the effective stress when the groundwater case runs).

Scheduler: a ``LocalCluster`` (processes, 2 workers x 1 thread, ``NUMBA_NUM_THREADS=1``) by
default, or ``--scheduler ADDRESS`` for an existing cluster. Every task is deterministic (each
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

CASES = ("dike_dry", "dike_groundwater")
WATER_FIELDS = ("river_level", "landside_water_level", "phreatic_line")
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


def build_variants(variants: dict, base: DikeGeometry | None = None):
    """Cartesian product of ``variants`` applied to ``base``.

    Returns ``(valid, invalid)``: ``valid`` a list of ``(params, geometry)``, ``invalid`` a
    list of ``(params, reason)``. Raises ``ValueError`` for an unknown field, a non-numeric
    value, or when no combination is valid.
    """
    base = base or default_geometry()
    fields = {f.name for f in dataclasses.fields(DikeGeometry)}
    allowed = sorted(fields - {"phreatic_line", "section_x"})
    if not variants:
        raise ValueError("no study field given: use e.g. --vary landside_slope=1.5,2,3")
    for name, vals in variants.items():
        if name not in allowed:
            raise ValueError(f"unknown study field {name!r}; allowed: {', '.join(allowed)}")
        if not len(vals):
            raise ValueError(f"study field {name!r}: no values given")
    names = list(variants)
    values = [[_value(n, v) for v in variants[n]] for n in names]
    own_sections = np.allclose(base.section_x, base.default_sections())
    valid, invalid = [], []
    for combo in itertools.product(*values):
        params = dict(zip(names, combo))
        try:
            g = dataclasses.replace(base, **params, **({"section_x": None} if own_sections else {}))
            valid.append((params, g))
        except ValueError as e:
            invalid.append((params, str(e)))
    if not valid:
        reasons = "; ".join(f"{_label(p)}: {r}" for p, r in invalid)
        raise ValueError(f"no valid variant: {reasons}")
    return valid, invalid


def field_unit(name: str) -> str:
    """Axis unit of a geometry field: slopes are horizontal:vertical, the rest lengths in m."""
    return "[-] (horizontal:vertical)" if name.endswith("_slope") else "[m]"


def _label(params) -> str:
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())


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


def fem_task(geometry: DikeGeometry, groundwater: bool, element_size=None):
    """FEM section profiles (the solution itself does not pickle), wall time and dofs."""
    from .cases.dike import fem_dike
    kw = {} if element_size is None else {"element_size": element_size}
    with _task_env():
        sol, prof, seconds = fem_dike(geometry, groundwater, **kw)
    return prof, seconds, int(getattr(sol, "n_dofs", 0))


def sph_task(geometry: DikeGeometry, groundwater: bool, correction: str, dx: float):
    from .cases.dike import run_sph_dike
    with _task_env():
        return run_sph_dike(geometry, groundwater, correction, dx=dx)


def rows_task(params: dict, case: str, correction: str, geometry: DikeGeometry, fem, sph) -> list[dict]:
    """Metrics rows of one SPH run against its FEM reference, with the variant columns."""
    from .cases.dike import MODEL_NAMES, comparison_rows
    from .results import metric_row
    prof, fem_s, n_dofs = fem
    rows = comparison_rows(case, MODEL_NAMES[correction], sph, prof, geometry.section_x)
    rows += [metric_row(case, "fem", "fem_wall_s", fem_s, "s"), metric_row(case, "fem", "n_dofs", n_dofs, "-")]
    extra = {**params, "variant": _label(params), "section_x": ",".join(f"{s:.4g}" for s in geometry.section_x),
             "dx": sph.dx}
    return [{**extra, **r} for r in rows]


# ----------------------------------------------------------------------------- driver
@contextlib.contextmanager
def _client(scheduler=None, n_workers=2):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as c:
            yield c
        return
    old = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"   # inherited by the worker processes too
    try:
        with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None,
                          env={"NUMBA_NUM_THREADS": "1"}, silence_logs=logging.ERROR) as cl, Client(cl) as c:
            yield c
    finally:
        if old is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = old


def run_study(variants: dict, cases=("dike_dry",), dx=0.02, scheduler=None, out_dir=None,
              models=("none", "both"), base: DikeGeometry | None = None, n_workers=2, log=print,
              figure=True) -> pd.DataFrame:
    """Run every valid variant x case x SPH model (plus FEM) on Dask; return the sorted table.

    The table has the variant columns (one per varied field, ``variant``, ``section_x``,
    ``dx``) followed by the metrics columns (case, model, quantity, section, metric, value,
    unit). Written to ``out_dir/study_metrics.csv`` (and the figure) unless ``out_dir`` is None.
    """
    from dask.distributed import as_completed
    bad = [c for c in cases if c not in CASES]
    if bad or not cases:
        raise ValueError(f"cases {list(cases)}: allowed {list(CASES)}")
    bad = [m for m in models if m not in ("none", "both", "shepard", "gradient")]
    if bad or not models:
        raise ValueError(f"models {list(models)}: allowed none, both, shepard, gradient")
    valid, invalid = build_variants(variants, base)
    for p, r in invalid:
        log(f"study: skipped invalid variant {_label(p)}: {r}")
    if set(variants) & set(WATER_FIELDS) and "dike_groundwater" not in cases:
        log("study: note: a water field is varied but only the dry case runs (it ignores the water)")
    # the geometry's own resolution fields count when they are varied; else the study's dx and
    # the FEM default element size
    own_dx, own_h = "particle_spacing" in variants, "element_size" in variants
    t0 = time.perf_counter()
    rows, failed = [], []
    with _client(scheduler, n_workers) as client:
        futs = {}
        for params, g in valid:
            for case in cases:
                gw = case == "dike_groundwater"
                fem = client.submit(fem_task, g, gw, g.element_size if own_h else None, pure=False)
                for m in models:
                    sph = client.submit(sph_task, g, gw, m, g.particle_spacing if own_dx else float(dx), pure=False)
                    futs[client.submit(rows_task, params, case, m, g, fem, sph, pure=False)] = (params, case, m)
        n = len(futs)
        log(f"study: {len(valid)} variant(s) x {len(cases)} case(s) x {len(models)} SPH model(s) = {n} runs")
        for i, f in enumerate(as_completed(futs), start=1):
            params, case, m = futs[f]
            if f.status == "error":
                failed.append((params, f"{case} {m}: {f.exception()!r}"))
            else:
                rows += f.result()
            el = time.perf_counter() - t0
            log(f"study: {i}/{n} done ({_label(params)}, {case}, {m}), {el:.0f} s, ETA {el / i * (n - i):.0f} s")
    if not rows:
        raise RuntimeError("every study run failed: " + "; ".join(r for _, r in failed))
    names = list(variants)
    df = pd.DataFrame(rows)
    df = df[names + ["variant", "section_x", "dx"] + ROW_COLUMNS]
    df = df.drop_duplicates(subset=names + ["case", "model", "quantity", "section", "metric"])  # one fem row per case
    df = df.sort_values(names + ["case", "model", "quantity", "section", "metric"], kind="stable").reset_index(drop=True)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "study_metrics.csv", df.to_csv(index=False, float_format="%.10g"))
        skipped = invalid + failed
        if skipped:
            atomic_write_text(out / "invalid_variants.csv", pd.DataFrame(
                [{"variant": _label(p), "reason": r} for p, r in skipped]).to_csv(index=False))
        if figure:
            summary_figure(df, names, out / "study_syy_rel_l2.png")
            if "dike_groundwater" in cases:   # effective stress, dry case shown too (equal to total there)
                summary_figure(df, names, out / "study_syy_eff_rel_l2.png", quantity="syy_eff")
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
    style = {"sph_uncorrected": dict(color="tab:red", ls="--", marker="s"),
             "sph_corrected": dict(color="tab:blue", ls="-", marker="o")}
    fig, axes = plt.subplots(len(cases), 3, figsize=(12, 3.4 * len(cases) + 0.6), squeeze=False, sharey=True)
    for r, case in enumerate(cases):
        for s, ax in enumerate(axes[r], start=1):
            for m, g in d[(d.case == case) & (d.section == str(s))].groupby("model"):
                g = g.assign(i=g.variant.map(xs)).sort_values("i")
                ax.plot(g.i, 100 * g.value, label=m.replace("sph_", "SPH "), **style.get(m, {}))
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


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m verification.study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--vary", action="append", required=True, metavar="FIELD=V1,V2,...",
                    help="geometry field and its values (repeatable; the cartesian product is run)")
    ap.add_argument("--case", action="append", choices=CASES,
                    help="case to run (repeatable; default dike_dry, plus dike_groundwater when a water field is varied)")
    ap.add_argument("--model", action="append", choices=("none", "both", "shepard", "gradient"),
                    help="SPH correction (repeatable; default none and both)")
    ap.add_argument("--dx", type=float, default=0.02, help="SPH particle spacing, m (default 0.02)")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler (default: local cluster)")
    ap.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    ap.add_argument("--geometry", default=None, help="base geometry TOML (default: the default dike)")
    ap.add_argument("--out", default=str(REPORTS_DIR / "study"), help="output directory (default reports/study)")
    a = ap.parse_args(argv)
    try:
        variants = parse_vary(a.vary)
        cases = a.case or (["dike_dry"] + (["dike_groundwater"] if set(variants) & set(WATER_FIELDS) else []))
        base = DikeGeometry.from_toml(a.geometry) if a.geometry else None
        df = run_study(variants, cases=tuple(cases), dx=a.dx, scheduler=a.scheduler, out_dir=a.out,
                       models=tuple(a.model or ("none", "both")), base=base, n_workers=a.workers)
    except ValueError as e:
        print(f"study: error: {e}", file=sys.stderr)
        return 2
    t = df[(df.metric == "rel_l2_vs_fem") & (df.quantity == "syy")]
    print(t.pivot_table(index=["variant", "case", "model"], columns="section", values="value").to_string(
        float_format=lambda v: f"{100 * v:.2f}%"))
    print(f"written to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
