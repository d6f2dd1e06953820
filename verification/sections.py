"""Sampling SPH particle fields on the cross-sections 1-3 (same columns as the FEM side).

SPH values are Shepard-interpolated (eq. 20) from the soil particles onto points of a vertical
line, using either the particles' initial positions (material points, consistent with the
small-strain FEM reference) or their current positions. Depth is measured down from the
ground surface at the section (design.md).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from sph.kernels import kernel

COLUMNS = ["section", "x", "y", "depth", "sxx", "syy", "sxy", "szz", "p", "sxx_eff", "syy_eff", "sxy_eff", "szz_eff"]


def shepard_sample(points, particles_xy, volume, values: dict, h):
    """Shepard interpolation of each array in ``values`` at ``points`` (kernel eq. 18, 2D)."""
    tree = cKDTree(particles_xy)
    out = {k: np.full(len(points), np.nan) for k in values}
    for n, pt in enumerate(points):
        idx = tree.query_ball_point(pt, 2 * h)
        if not idx:
            continue
        idx = np.asarray(idx)
        w = volume[idx] * kernel(np.linalg.norm(particles_xy[idx] - pt, axis=1), h, 2)
        sw = w.sum()
        if sw <= 0:
            continue
        for k, a in values.items():
            out[k][n] = float(np.dot(w, a[idx]) / sw)
    return out


def sph_section_profiles(section_x, ground_y, xy, volume, stress_eff, pore_pressure, h, n=101,
                         y_bottom=0.0):
    """Profiles on every section; ``stress_eff`` rows are (xx, yy, xy, zz), tension positive.

    Total stress = effective - p I (design.md convention); p positive in compression.
    """
    frames = []
    for s, xs in enumerate(section_x, start=1):
        top = float(ground_y(xs))
        y = np.linspace(y_bottom, top, n)
        pts = np.column_stack([np.full(n, xs), y])
        vals = {"sxx_eff": stress_eff[:, 0], "syy_eff": stress_eff[:, 1], "sxy_eff": stress_eff[:, 2],
                "szz_eff": stress_eff[:, 3], "p": pore_pressure}
        smp = shepard_sample(pts, xy, volume, vals, h)
        df = pd.DataFrame({"section": s, "x": xs, "y": y, "depth": top - y, **smp})
        for c in ("xx", "yy", "zz"):
            df[f"s{c}"] = df[f"s{c}_eff"] - df["p"]
        df["sxy"] = df["sxy_eff"]
        frames.append(df[COLUMNS])
    return pd.concat(frames, ignore_index=True)


def particle_column(section_x, x0, dx):
    """Indices of the soil particles whose initial x lies within dx/2 of the section."""
    return np.flatnonzero(np.abs(x0[:, 0] - section_x) <= 0.5 * dx + 1e-12)
