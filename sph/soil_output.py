"""Per-particle soil output and section sampling (issue 5), with the FEM side's columns.

Columns (fem_reference/sampling.py, design.md): ``x, y, depth, sxx, syy, sxy, szz, p,
sxx_eff, syy_eff, sxy_eff, szz_eff``; stresses in Pa, tension positive; ``p`` the pore
pressure, compression positive; total = effective - p on the diagonal (eq. 5).

Section values are Shepard-normalised kernel interpolations (eq. 20) from soil particles,
sum_j V_j f_j W(|x - x_j|) / sum_j V_j W(|x - x_j|), taken by default at the particles'
initial positions x0 (the material points the static FEM field refers to).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .io import write_vtu
from .kernels import kernel
from .particles import SOIL

STRESS_COLUMNS = ["sxx", "syy", "sxy", "szz", "p", "sxx_eff", "syy_eff", "sxy_eff", "szz_eff"]
COLUMNS = ["x", "y", "depth"] + STRESS_COLUMNS


def soil_fields(P, rates) -> dict:
    """Soil particle fields in id order: position, x0, displacement, total and effective stress, p."""
    soil = P.kind == SOIL
    order = np.argsort(P.ids[soil])
    s = P.stress[soil][order]
    p = rates.pore_pressure[soil][order] if rates.pore_pressure is not None else np.zeros(len(order))
    out = {"id": P.ids[soil][order], "x": P.x[soil][order], "x0": P.x0[soil][order],
           "displacement": (P.x - P.x0)[soil][order], "p": p}
    for c, name in enumerate(("sxx", "syy", "sxy", "szz")):
        out[name + "_eff"] = s[:, c]
        out[name] = s[:, c] - (p if name != "sxy" else 0.0)
    return out


def write_soil_vtu(path, P, rates) -> None:
    f = soil_fields(P, rates)
    data = {k: v for k, v in f.items() if k != "x"}
    write_vtu(path, f["x"], data)


def sample_points(P, rates, points, h, at_initial=True) -> pd.DataFrame:
    """Shepard-normalised soil fields at ``points`` (N, 2); NaN where no soil particle is in reach."""
    f = soil_fields(P, rates)
    soil = P.kind == SOIL
    order = np.argsort(P.ids[soil])
    vol = (P.m[soil] / P.rho[soil])[order]
    xs = f["x0"] if at_initial else f["x"]
    pts = np.atleast_2d(np.asarray(points, float))
    r = np.linalg.norm(pts[:, None, :] - xs[None, :, :], axis=2)
    w = kernel(r, h, 2) * vol[None, :]
    den = w.sum(axis=1)
    data = {"x": pts[:, 0], "y": pts[:, 1], "depth": np.full(len(pts), np.nan)}
    with np.errstate(invalid="ignore", divide="ignore"):
        for k in STRESS_COLUMNS:
            data[k] = np.where(den > 0, w @ f[k] / den, np.nan)
    return pd.DataFrame(data, columns=COLUMNS)


def section_profile(P, rates, x, y_bottom, y_top, h, n=41, section=None, at_initial=True) -> pd.DataFrame:
    """Vertical section from the ground surface ``y_top`` down to ``y_bottom``; depth = y_top - y."""
    if not y_top > y_bottom:
        raise ValueError(f"y_top = {y_top} must be above y_bottom = {y_bottom}")
    y = np.linspace(y_top, y_bottom, n)
    df = sample_points(P, rates, np.column_stack([np.full(n, float(x)), y]), h, at_initial)
    df["depth"] = y_top - y
    if section is not None:
        df.insert(0, "section", str(section))
    return df
