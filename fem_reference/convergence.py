"""Mesh convergence of the dike section profiles.

"Converged" means: the section profiles (sxx, syy, sxy, plus their effective versions when
there is pore pressure) sampled at the same 101 points per section change, between the last
two meshes (target element size halved each time, fresh gmsh mesh), by less than ``tol``
(default 0.1%) of the largest |syy| on that section, pointwise maximum
(:func:`fem_reference.sampling.relative_change`), on every section.

Command line (the outline is plain JSON, e.g. written by ``verification.cases.fem_checks``):

    python -m fem_reference.convergence OUTLINE.json [--h0 0.04] [--dry] [--tol 1e-3]
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field

import pandas as pd

from .dike import SoilParameters, section_profiles, solve_dike
from .sampling import relative_change


@dataclass
class ConvergenceResult:
    levels: list = field(default_factory=list)  # dicts: h, n_dofs, total_s, rel_change
    profiles: pd.DataFrame | None = None       # on the finest mesh
    converged: bool = False

    def final_change(self) -> dict:
        """Relative change per section between the last two meshes."""
        return self.levels[-1]["rel_change"] if len(self.levels) > 1 else {}


def converge(outline: dict, h0: float, params: SoilParameters = SoilParameters(),
             groundwater: bool = True, tol: float = 1e-3, max_levels: int = 4,
             refine: float = 2.0, n: int = 101, order: int = 2) -> ConvergenceResult:
    """Refine from element size ``h0`` (dividing by ``refine``) until every section changes
    by less than ``tol`` or ``max_levels`` meshes were solved."""
    if not h0 > 0:
        raise ValueError(f"h0 = {h0} must be > 0")
    if not 0 < tol < 1:
        raise ValueError(f"tol = {tol} must satisfy 0 < tol < 1")
    if not refine > 1:
        raise ValueError(f"refine = {refine} must be > 1")
    if max_levels < 2:
        raise ValueError(f"max_levels = {max_levels} must be >= 2")
    res = ConvergenceResult()
    prev, h = None, float(h0)
    for _ in range(max_levels):
        sol = solve_dike(outline, h, params, groundwater=groundwater, order=order)
        prof = section_profiles(sol, outline, n=n)
        change = {}
        if prev is not None:
            for sec in prof["section"].unique():
                change[sec] = relative_change(prev[prev["section"] == sec].reset_index(),
                                              prof[prof["section"] == sec].reset_index())
        res.levels.append({"h": h, "n_dofs": sol.n_dofs, "total_s": sol.total_s,
                           "solve_s": sol.solve_s, "rel_change": change})
        res.profiles, prev = prof, prof
        if change and max(change.values()) < tol:
            res.converged = True
            break
        h /= refine
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fem_reference.convergence",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("outline", help="outline JSON (DikeGeometry.outline())")
    ap.add_argument("--h0", type=float, default=0.04)
    ap.add_argument("--tol", type=float, default=1e-3)
    ap.add_argument("--max-levels", type=int, default=4)
    ap.add_argument("--dry", action="store_true", help="no groundwater")
    ap.add_argument("--csv", help="write the finest profiles here")
    a = ap.parse_args(argv)
    with open(a.outline) as f:
        outline = json.load(f)
    r = converge(outline, a.h0, groundwater=not a.dry, tol=a.tol, max_levels=a.max_levels)
    for lv in r.levels:
        ch = ", ".join(f"section {k}: {v:.2e}" for k, v in lv["rel_change"].items())
        print(f"h = {lv['h']:.4g} m  dofs = {lv['n_dofs']}  {lv['total_s']:.2f} s  {ch}")
    print("converged" if r.converged else "NOT converged", f"(tol {a.tol:g})")
    if a.csv:
        from .sampling import write_csv
        write_csv(r.profiles, a.csv)
    return 0 if r.converged else 1


if __name__ == "__main__":
    sys.exit(main())
