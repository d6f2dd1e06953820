"""Factor-of-safety studies of the dike (issue 13, "Studies"): the case ``dike_failure_dry`` of
``verification.study``.

``python -m verification study --case dike_failure_dry --vary landside_slope=1.5,2,3 --vary friction_angle=20,30``

Each variant is the dry dike of the variant's geometry (``DikeGeometry``, its water ignored) with
the strength c = ``cohesion`` [Pa] and phi = ``friction_angle`` [deg] (study fields of this case
only; default ``slope_fem.DIKE_STRENGTH``: c = 250 Pa, phi = 20 deg, psi = 0; c stays at its value
when the dike height is varied, so c / (gamma H) changes with H). Per variant:

- FEM: shear strength reduction on the gmsh mesh of the same outline (``failure_sph.fem_fos``:
  Mohr-Coulomb, psi = 0, P3 triangles of ``slope_fem.DIKE_H`` fine size unless
  ``--element-size``; the criterion and bracket of the reported rows, ``slope_fem.SOLVER``).
- SPH (each ``--model``, ``none`` or ``both``): the Drucker-Prager strength reduction of
  ``failure_sph.sph_fos`` (settle once, bisect the SRF, failed = not settled within the window),
  at ``failure_sph``'s dike spacing (0.02 m) unless ``--dx``. ``--fem-only`` skips it (each SPH FOS
  is several minutes; the corrected soft dike often settles at every SRF, docs/sph_failure.md).

Rows: the case's own (``dike_failure_dry,fem,,,fos`` ..., ``dike_failure_dry,<sph model>,,,fos``,
``fos_rel_err_vs_fem``, ``fos_lower_bound`` when no SRF failed), with the variant columns; figure
``OUT/study_fos.png`` (FOS against the first varied field).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

CASE = "dike_failure_dry"
STRENGTH_FIELDS = ("cohesion", "friction_angle")
SPH_MODELS = ("none", "both")


def check_strength(name: str, v) -> float:
    """A strength study value: cohesion finite >= 0 Pa, friction angle in [0, 90) degrees."""
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if name == "cohesion" and not (ok and v >= 0):
        raise ValueError(f"study field 'cohesion' must be a finite number >= 0 Pa (got {v!r})")
    if name == "friction_angle" and not (ok and 0 <= v < 90):
        raise ValueError(f"study field 'friction_angle' must be a number in [0, 90) degrees (got {v!r})")
    return float(v)


def strength_of(params: dict) -> tuple[float, float]:
    """(c [Pa], phi [deg]) of a variant: its strength fields, else the case's default strength."""
    from .cases.slope_fem import DIKE_STRENGTH
    c = params.get("cohesion")
    phi = params.get("friction_angle")
    c = DIKE_STRENGTH.c if c is None else float(c)
    phi = DIKE_STRENGTH.phi_deg if phi is None else float(phi)
    if c == 0 and phi == 0:
        raise ValueError("cohesion = 0 and friction_angle = 0: a body without strength has no factor of safety")
    return c, phi


def _spec(geometry, c, phi, dx=None, element_size=None):
    from .cases.failure_sph import case_spec
    return case_spec(CASE, dx=dx, fem_element_size=element_size, geometry=geometry, c=c, phi=phi)


def fem_fos_task(geometry, c: float, phi: float, element_size=None) -> dict:
    """The FEM factor of safety of one variant, as plain data (``failure_sph.fem_summary``)."""
    from .cases.failure_sph import fem_fos, fem_summary
    from .study import _task_env
    with _task_env():
        spec = _spec(geometry, c, phi, element_size=element_size)
        out = fem_summary(fem_fos(spec))
    out["element_size"] = spec.fem["element_size"]
    return out


SRF_START = 1.0     # the FEM strength reduction's first SRF (fem_reference.strength_reduction)


def failed_at_first_increment(fem: dict) -> bool:
    """The FEM bracket closed on the first SRF (fos_lo = SRF_START): the continuation had only the
    gravity state to start from, and on this dike such a failure has been the solver's, not the
    body's (docs/study_failure.md: phi = 30 deg); the table flags it (``fem_first_increment``)."""
    return abs(fem["fos_lo"] - SRF_START) < 1e-12


def fem_rows(fem: dict, c: float, phi: float) -> list[dict]:
    from .results import metric_row
    r = [("fos", fem["fos"], "1"), ("fos_lo", fem["fos_lo"], "1"), ("fos_hi", fem["fos_hi"], "1"),
         ("fem_first_increment", float(failed_at_first_increment(fem)), "1"),
         ("fos_half_width", 0.5 * (fem["fos_hi"] - fem["fos_lo"]), "1"), ("fem_wall_s", fem["run_s"], "s"),
         ("element_size", fem["element_size"], "m"), ("cohesion", c, "Pa"), ("friction_angle", phi, "deg")]
    return [metric_row(CASE, "fem", m, v, u) for m, v, u in r]


def sph_fos_task(geometry, c: float, phi: float, correction: str, dx, fem: dict) -> tuple[list[dict], bool]:
    """The SPH factor of safety's rows (``failure_sph.fos_rows`` against ``fem``) and whether the
    geostatic state settled (no strength reduction from an unsettled state: rows with fos NaN)."""
    from .cases.failure_sph import MODEL_NAMES, fos_rows, sph_fos
    from .results import metric_row
    from .study import _task_env
    with _task_env():
        spec = _spec(geometry, c, phi, dx=dx)
        try:
            res = sph_fos(spec, correction)
        except RuntimeError:      # the geostatic state did not settle
            return [metric_row(CASE, MODEL_NAMES[correction], "fos", float("nan"), "1")], False
    return fos_rows(res, fem_res=fem), True


def failure_rows_task(params: dict, label: str, geometry, c: float, phi: float, fem: dict, sph=None) -> list[dict]:
    """The variant's rows: the FEM's, and the SPH model's when ``sph`` (its task's result) is given."""
    rows = fem_rows(fem, c, phi)
    settled = True
    if sph is not None:
        sph_rows, settled = sph
        rows += sph_rows
    extra = {**params, "variant": label, "section_x": ",".join(f"{s:.4g}" for s in geometry.section_x),
             "dx": float("nan"), "element_size": fem["element_size"], "settled": bool(settled)}
    return [{**extra, **r} for r in rows]


def fos_table(df: pd.DataFrame) -> pd.DataFrame:
    """FOS per variant and model (FEM and SPH) with the SPH's relative error against the FEM."""
    d = df[(df.case == CASE) & df.metric.isin(["fos", "fos_rel_err_vs_fem", "fos_lower_bound", "fem_first_increment"])]
    t = d.pivot_table(index="variant", columns=["model", "metric"], values="value", aggfunc="first", sort=False)
    t.columns = [f"{m} {k}" for m, k in t.columns]
    return t


def fos_figure(df: pd.DataFrame, names, path):
    """FOS against the first varied field, one line per model (and per value of the other fields)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .study import field_unit
    d = df[(df.case == CASE) & (df.metric == "fos")].copy()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    x = names[0] if names else None
    others = [n for n in names[1:]]
    groups = d.groupby(["model"] + others, dropna=False) if others else d.groupby("model")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    series = {}
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        i = series.setdefault(key[1:], len(series))
        lab = key[0] + "".join(f", {n}={v:g}" for n, v in zip(others, key[1:]))
        # colour: the other fields' values; line and marker: the engine
        style = dict(color=colours[i % len(colours)], marker="s" if key[0] == "fem" else "o",
                     ls="-" if key[0] == "fem" else "--")
        if x is None:
            ax.plot([0], g.value.values[:1], label=lab, **{**style, "ls": ""})
        else:
            g = g.sort_values(x)
            ax.plot(g[x], g.value, label=lab, **style)
        lb = df[(df.case == CASE) & (df.metric == "fos_lower_bound") & (df.model == key[0])]
        if x is not None and len(lb):
            ax.plot(lb[x], lb.value, ls="", marker="^", mfc="none", color="r",
                    label=f"{key[0]}: no failure up to (lower bound)")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_xlabel(f"{x} {field_unit(x)}" if x else "base case")
    ax.set_ylabel("factor of safety (strength reduction) [-]")
    ax.set_title("dike_failure_dry: FOS of the dry dike, FEM (Mohr-Coulomb) and SPH (Drucker-Prager)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def check_models(models) -> tuple:
    bad = [m for m in models if m not in SPH_MODELS]
    if bad:
        raise ValueError(f"case {CASE!r}: SPH model(s) {bad} have no strength reduction; allowed "
                         f"{', '.join(SPH_MODELS)} (or --fem-only)")
    return tuple(models)


def finite(v) -> bool:
    return v is not None and np.isfinite(v)
