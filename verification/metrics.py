"""Error metrics of SPH against the FEM reference on a section, and the oscillation index."""
from __future__ import annotations

import numpy as np


def rel_l2(a, ref):
    """||a - ref||_2 / ||ref||_2 over the points where both are defined."""
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    ok = np.isfinite(a) & np.isfinite(ref)
    den = np.linalg.norm(ref[ok])
    return float(np.linalg.norm(a[ok] - ref[ok]) / den) if den > 0 else float("nan")


def max_abs_rel(a, ref):
    """max |a - ref| / max |ref|."""
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    ok = np.isfinite(a) & np.isfinite(ref)
    den = np.max(np.abs(ref[ok])) if ok.any() else 0.0
    return float(np.max(np.abs(a[ok] - ref[ok])) / den) if den > 0 else float("nan")


def oscillation_index(y, values, ref_range, degree=3):
    """RMS of the particle values minus a smooth (cubic) fit in y, relative to ``ref_range``.

    Applied to the raw particle values in the particle column nearest a section, it measures
    the row-to-row stress layering the paper describes (its figures 8-10), which the smooth
    Shepard-interpolated profile partly hides.
    """
    y, v = np.asarray(y, float), np.asarray(values, float)
    if len(y) <= degree + 1 or not (ref_range > 0):
        return float("nan")
    coef = np.polyfit(y, v, degree)
    return float(np.sqrt(np.mean((v - np.polyval(coef, y)) ** 2)) / ref_range)
