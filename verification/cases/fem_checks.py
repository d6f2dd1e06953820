"""FEM reference checks for ``make verify`` (issue 3): metrics rows and section profiles.

``run(quick)`` returns rows for ``reports/metrics.csv`` (design.md) and writes, to
``out_dir`` (default ``reports/profiles/``): the converged section profiles of the dry and
the groundwater dike (``dike_dry_fem_sections.csv``, ``dike_groundwater_fem_sections.csv``;
columns section, x, y, depth, sxx, syy, sxy, szz, p, *_eff; Pa, tension positive, p
compression positive), VTU files of the default-mesh solutions and the outline JSON (input
of ``python -m fem_reference.convergence``). It never writes metrics.csv itself.
"""
from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import numpy as np

from fem_reference.convergence import converge
from fem_reference.dike import SoilParameters, solve_dike
from fem_reference.elasticity import solve_self_weight
from fem_reference.groundwater import solve_groundwater
from fem_reference.mesh import mesh_outline, rectangle_outline
from fem_reference.output import write_vtu
from fem_reference.sampling import write_csv
from fem_reference.terzaghi import terzaghi_column
from verification.geometry import DikeGeometry, default_geometry
from verification.results import REPORTS_DIR, atomic_write_text, metric_row


def plain_layer_rows(params: SoilParameters = SoilParameters()) -> list[dict]:
    """Layer 2 m x 1 m on rollers: exact syy, sxx (P2), dry and with a water table at 0.4 m."""
    W, H, yw, g = 2.0, 1.0, 0.4, params.g
    E, nu, rd, rs = params.E, params.nu, params.rho_dry, params.rho_sat
    K0, gw = nu / (1 - nu), params.water_density * g
    rng = np.random.default_rng(0)
    P = np.vstack([rng.uniform(0, W, 500), rng.uniform(0, H, 500)])
    y = P[1]
    rows = []
    dry = solve_self_weight(mesh_outline(rectangle_outline(W, H), 0.2), E, nu, rd, g)
    s = dry.stress_at(P)
    syy = -rd * g * (H - y)
    sc = rd * g * H
    rows += [metric_row("fem_plain_layer", "fem", "max_rel_err",
                        np.max(np.abs(s[k] - ex)) / sc, "1", q)
             for k, ex, q in [("syy", syy, "syy_dry"), ("sxx", K0 * syy, "sxx_dry")]]
    weight = rd * g * W * H
    rows.append(metric_row("fem_plain_layer", "fem", "max_rel_err",
                           abs(dry.base_reaction()[1] - weight) / weight, "1",
                           "base_reaction_dry"))
    wt = solve_groundwater(mesh_outline(rectangle_outline(W, H, yw), 0.15), E, nu,
                           [[0, yw], [W, yw]], rd, rs, params.water_density, g)
    s = wt.stress_at(P)
    syy = np.where(y > yw, -rd * g * (H - y), -rd * g * (H - yw) - rs * g * (yw - y))
    p = gw * np.maximum(yw - y, 0)
    eff = syy + p
    sc = -syy.min()
    for k, ex in [("syy", syy), ("sxx", K0 * eff - p), ("syy_eff", eff), ("sxx_eff", K0 * eff),
                  ("p", p)]:
        rows.append(metric_row("fem_plain_layer", "fem", "max_rel_err",
                               np.max(np.abs(s[k] - ex)) / sc, "1", k + "_wt"))
    weight = g * W * (rd * (H - yw) + rs * yw)
    rows.append(metric_row("fem_plain_layer", "fem", "max_rel_err",
                           abs(wt.skeleton.base_reaction()[1] + gw * yw * W - weight) / weight,
                           "1", "base_reaction_wt"))
    return rows


def terzaghi_rows() -> list[dict]:
    r = terzaghi_column(T_checks=(0.05, 0.2, 0.5))
    rows = []
    for T, ep, eu, Us in zip(r["T_v"], r["max_abs_err_p"], r["max_abs_err_U"], r["U_series"]):
        rows.append(metric_row("fem_terzaghi", "fem", "max_abs_err_p", ep, "fraction of q",
                               f"p_Tv{T:g}"))
        rows.append(metric_row("fem_terzaghi", "fem", "max_abs_err_U", eu, "1", f"U_Tv{T:g}"))
        rows.append(metric_row("fem_terzaghi", "fem", "max_rel_err_U", eu / Us, "1",
                               f"U_Tv{T:g}"))
    rows.append(metric_row("fem_terzaghi", "fem", "max_abs_err_p", max(r["max_abs_err_p"]),
                           "fraction of q", "p"))
    rows.append(metric_row("fem_terzaghi", "fem", "max_abs_err_U", max(r["max_abs_err_U"]),
                           "1", "U"))
    return rows


def dike_rows(geom: DikeGeometry, groundwater: bool, out_dir: Path, quick: bool,
              params: SoilParameters = SoilParameters()) -> list[dict]:
    case = "dike_groundwater" if groundwater else "dike_dry"
    outline = geom.outline()
    times = []
    for _ in range(1 if quick else 3):
        sol = solve_dike(outline, geom.element_size, params, groundwater=groundwater)
        times.append(sol.total_s)
    write_vtu(out_dir / f"{case}_fem.vtu", sol)
    h0 = 2 * geom.element_size if quick else geom.element_size
    r = converge(outline, h0, params, groundwater=groundwater, tol=1e-3, max_levels=4)
    write_csv(r.profiles, out_dir / f"{case}_fem_sections.csv")
    rows = [metric_row(case, "fem", "solve_s", statistics.median(times), "s", "default_mesh"),
            metric_row(case, "fem", "n_dofs", sol.n_dofs, "1", "default_mesh"),
            metric_row(case, "fem", "converged", float(r.converged), "1", "stress"),
            metric_row(case, "fem", "element_size", r.levels[-1]["h"], "m", "finest_mesh")]
    rows += [metric_row(case, "fem", "mesh_rel_change", v, "1", "stress", sec)
             for sec, v in r.final_change().items()]
    return rows


def run(quick: bool = False, out_dir=None, geometry: DikeGeometry | None = None) -> list[dict]:
    """All FEM checks; returns metrics rows and writes profiles/VTU/outline to ``out_dir``."""
    out_dir = Path(out_dir) if out_dir is not None else REPORTS_DIR / "profiles"
    out_dir.mkdir(parents=True, exist_ok=True)
    geom = geometry if geometry is not None else default_geometry()
    atomic_write_text(out_dir / "dike_outline.json", json.dumps(geom.outline(), indent=1))
    rows = plain_layer_rows() + terzaghi_rows()
    rows += dike_rows(geom.without_water(), False, out_dir, quick)
    rows += dike_rows(geom, True, out_dir, quick)
    return rows


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=None, help="profiles directory (default reports/profiles)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    for row in run(a.quick, a.out):
        print(f"{row['case']:18s} {row['quantity']:18s} {row['section']:2s} "
              f"{row['metric']:16s} {row['value']:.4g} {row['unit']}")
    print(f"({time.perf_counter() - t0:.1f} s)")
