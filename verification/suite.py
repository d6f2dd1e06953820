"""The verification suite: named cases, each a function ``run(quick, out_dir) -> rows``.

``make verify`` runs them all and regenerates reports/. A case is registered here by name;
its module does the physics set-up, this file only orchestrates.
"""
from __future__ import annotations

import importlib
import json
import math
import platform
import time
from dataclasses import asdict
from pathlib import Path

from .results import REPORTS_DIR, metric_row, write_json, write_metrics


def _hydrostatic(quick, out_dir, log):
    from .cases.hydrostatic import metrics_rows, run_hydrostatic
    results, rows, runs = [], [], []
    for dim in (2, 3):
        for corr in ("none", "shepard", "gradient", "both"):
            kw = dict(settle_time=0.3, hold_time=0.3) if dim == 2 else dict(settle_time=0.2, hold_time=0.1)
            res = 20 if quick else 40
            if quick:
                kw = dict(settle_time=0.1, hold_time=0.05)
            r = run_hydrostatic(dim=dim, resolution=res, correction=corr, **kw)
            log(f"  hydrostatic {dim}D {corr:8s} dx=H/{res}: p RMS err {r.p_rms_rel_err:.3%} (vs H - dx/2: "
                f"{r.p_rms_rel_err_top_row:.3%}), bottom rows {r.p_bottom_rel_err:.3%}, {r.wall_s:.1f} s")
            results.append(r)
            runs.append(asdict(r))
    rows += metrics_rows(results)
    # Convergence (2D, default correction): halve dx.
    if not quick:
        coarse = [r for r in results if r.dim == 2 and r.correction == "both"][0]
        fine = run_hydrostatic(dim=2, resolution=80, correction="both", settle_time=0.3, hold_time=0.3)
        order = math.log(coarse.p_rms_rel_err / fine.p_rms_rel_err) / math.log(2.0)
        log(f"  hydrostatic 2D both dx=H/80: p RMS err {fine.p_rms_rel_err:.3%}; observed order {order:.2f}")
        rows += [metric_row("sph_hydrostatic_2d", "sph_corrected", "p_rms_rel_err_dx_half", fine.p_rms_rel_err, "-", "p"),
                 metric_row("sph_hydrostatic_2d", "sph_corrected", "observed_order", order, "-", "p")]
        runs.append(asdict(fine))
    return rows, {"hydrostatic": runs}


def _poiseuille(quick, out_dir, log):
    from .cases.poiseuille import run_poiseuille
    rows, runs = [], []
    for corr, model in (("none", "sph_uncorrected"), ("both", "sph_corrected")):
        r = run_poiseuille(resolution=20, correction=corr, t_end=0.5 if quick else 1.5)
        log(f"  poiseuille {corr}: max |u - u_exact| / u_max = {r.max_rel_err:.3%}")
        rows += [metric_row("sph_poiseuille_2d", model, "u_max_rel_err", r.max_rel_err, "-", "u"),
                 metric_row("sph_poiseuille_2d", model, "u_rms_rel_err", r.rms_rel_err, "-", "u")]
        runs.append(asdict(r))
    return rows, {"poiseuille": runs}


def _fem(quick, out_dir, log):
    from .cases import fem_checks
    rows = fem_checks.run(quick=quick, out_dir=Path(out_dir) / "profiles")
    return rows, {}


def _dike(groundwater):
    def run(quick, out_dir, log, ablation=False):
        from .cases.dike import MODEL_NAMES, comparison_rows, fem_dike, run_sph_dike
        from .geometry import default_geometry
        from .results import atomic_write_text
        g = default_geometry()
        case = "dike_groundwater" if groundwater else "dike_dry"
        sol, fem_prof, fem_s = fem_dike(g, groundwater)
        prof_dir = Path(out_dir) / "profiles"
        prof_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(prof_dir / f"{case}_fem_sections_fine.csv", fem_prof.to_csv(index=False))
        corrections = ["none", "both"] + (["shepard", "gradient"] if ablation else [])
        rows, info, results = [], {"fem_s": fem_s, "sph": {}}, {}
        dx = 0.02 if quick else None
        for corr in corrections:
            r = run_sph_dike(g, groundwater, corr, dx=dx, log=None)
            model = MODEL_NAMES[corr]
            rows += comparison_rows(case, model, r, fem_prof, g.section_x)
            atomic_write_text(prof_dir / f"{case}_{model}_sections.csv", r.profiles.to_csv(index=False))
            atomic_write_text(prof_dir / f"{case}_{model}_sections_current.csv", r.profiles_current.to_csv(index=False))
            l2 = [x["value"] for x in rows if x["model"] == model and x["metric"] == "rel_l2_vs_fem"
                  and x["quantity"] == ("syy_eff" if groundwater else "syy")]
            log(f"  {case} {model}: settle {r.settle_measure:.2g} ({'settled' if r.converged else 'NOT settled'}), "
                f"{r.steps} steps, {r.wall_s:.0f} s; syy rel L2 vs FEM per section: "
                + ", ".join(f"{v:.2%}" for v in l2))
            info["sph"][model] = {"counts": r.counts, "dx": r.dx, "steps": r.steps, "wall_s": r.wall_s,
                                  "settle_measure": r.settle_measure, "converged": r.converged}
            results[corr] = r
        try:
            from . import figures_dike
            figures_dike.dike_figures(case, sol, fem_prof, results, g, Path(out_dir) / "figures")
        except (ImportError, AttributeError) as e:
            log(f"  (dike figures not drawn: {e})")
        return rows, info
    return run


def _optional(module, func="run_all"):
    """A case provided by a module that returns rows (and optionally a manifest dict)."""
    def run(quick, out_dir, log, ablation=False):
        mod = importlib.import_module(module)
        kw = {"ablation": True} if ablation else {}
        out = getattr(mod, func)(quick=quick, out_dir=Path(out_dir), **kw)
        if isinstance(out, tuple):
            return out
        return out, {}
    return run


CASES = {
    "fem": _fem,
    "sph_hydrostatic": _hydrostatic,
    "sph_poiseuille": _poiseuille,
    "dam_break": _optional("verification.cases.dam_break"),
    "sph_columns": _optional("verification.cases.columns"),
    "dike_dry": _dike(False),
    "dike_groundwater": _dike(True),
}
ABLATION_AWARE = {"dike_dry", "dike_groundwater", "dam_break"}


def run_suite(names=None, quick=False, out_dir=None, log=print, ablation=False):
    out_dir = Path(out_dir) if out_dir is not None else REPORTS_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(CASES) if not names else names
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; known: {', '.join(CASES)}")
    manifest_path = out_dir / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    manifest.setdefault("runs", {})
    summary = []
    for name in names:
        fn = CASES[name]
        log(f"[verify] {name} ...")
        t0 = time.perf_counter()
        try:
            if ablation and name in ABLATION_AWARE:
                rows, info = fn(quick, out_dir, log, ablation=True)
            else:
                rows, info = fn(quick, out_dir, log)
        except ModuleNotFoundError as e:
            log(f"[verify] {name}: skipped ({e})")
            summary.append((name, "skipped", 0.0, 0))
            continue
        wall = time.perf_counter() - t0
        write_metrics(rows, out_dir / "metrics.csv")
        manifest["runs"][name] = {"wall_s": wall, "quick": quick, **info}
        summary.append((name, "ok", wall, len(rows)))
        log(f"[verify] {name}: {len(rows)} metrics rows in {wall:.1f} s")
    from .bench import commit_id
    manifest.update({"commit": commit_id(), "python": platform.python_version(), "packages": package_versions()})
    write_json(manifest_path, manifest)
    from .report import build_report
    md, html_path = build_report(out_dir)
    log("")
    log(f"{'case':20s} {'status':8s} {'wall [s]':>9s} {'rows':>5s}")
    for name, status, wall, n in summary:
        log(f"{name:20s} {status:8s} {wall:9.1f} {n:5d}")
    log(f"metrics: {out_dir / 'metrics.csv'}; manifest: {manifest_path}; report: {md}, {html_path}")
    from .checks import evaluate
    from .results import read_metrics
    checks = evaluate(read_metrics(out_dir / "metrics.csv"))
    log(f"acceptance checks: {int((checks.status == 'pass').sum())} pass, "
        f"{int((checks.status == 'FAIL').sum())} fail, {int((checks.status == 'not run').sum())} not run")
    for _, r in checks[checks.status == "FAIL"].iterrows():
        log(f"  FAIL: {r['check']}: {r['value']:.4g} (limit {r['limit']})")
    if quick:
        log("  (--quick: coarse smoke run; the tolerances are those of the full-resolution cases)")
    return summary


def package_versions():
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for p in ("numpy", "numba", "scipy", "scikit-fem", "meshio", "gmsh", "pandas", "matplotlib", "dask"):
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = None
    return out
