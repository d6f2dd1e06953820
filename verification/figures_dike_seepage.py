"""Figures of the SPH seepage dike (issue 12, ``dike_seepage``), matplotlib Agg.

Conventions: pore pressure p positive in compression; stresses tension positive,
sigma' = sigma + p I (effective = total + p).

- ``dike_seepage_p_map.png``: p (kPa) of the FEM | SPH uncorrected | SPH corrected (window time
  mean at the soil particles, at their current positions), each with the FEM phreatic line and
  the SPH ones (``dike_seepage_sph.pore_water_top``, window mean).
- ``dike_seepage_flow.png``: flow vectors: FEM specific discharge q, and per SPH model the water's
  q = n v_w at the last step averaged over cells of 2 dx (pore water only, n < 0.7).
- ``dike_seepage_discharge.png``: discharge against time: inflow and outflow rates (slope of the
  cumulative added / removed mass over rho_w, sliding window of 0.1 t_s), section discharges at
  sections 1-3, the FEM discharge.
- ``dike_seepage_sections.png``: p, syy_eff and syy on sections 1-3, FEM and both SPH models.
- ``dike_seepage_transient.png`` (with ``transient``, a ``dike_seepage_sph.DikeTransientFEM``): the
  phreatic lines of the FEM transient and of both SPH models at each recorded time, one panel per
  time, with the starting line and the FEM steady line.

``make_dike_seepage_figures(results, ref, out_dir, transient=None)``: ``results`` are
``dike_seepage_sph.DikeSPHResult``, ``ref`` the FEM ``DikeSeepageReference``; returns the paths.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from verification.figures_seepage_sph import _sliding_rate  # noqa: E402

KPA = 1e-3
COLOURS = {"sph_uncorrected": "tab:orange", "sph_corrected": "tab:green"}


def _name(r):
    from verification.cases.columns import MODEL_NAMES
    return MODEL_NAMES[r.correction]


def _outline(ax, g):
    ax.add_patch(Polygon(g.soil_polygon(), closed=True, fill=False, lw=0.6, color="k"))


def p_map(results, ref, path) -> Path:
    g = ref.geometry
    X, Y = np.meshgrid(np.linspace(0, g.foundation_width, 251), np.linspace(0, g.crest_level, 61))
    Pf = ref.pore_pressure_at(np.vstack([X.ravel(), Y.ravel()])).reshape(X.shape)
    vmax = 1000 * 9.81 * g.river_level * KPA
    levels = np.linspace(0, vmax, 16)
    fem_line = ref.phreatic_line()
    fig, axes = plt.subplots(1 + len(results), 1, figsize=(10, 2.4 * (1 + len(results))), constrained_layout=True,
                             sharex=True)
    cs = axes[0].contourf(X, Y, Pf * KPA, levels=levels, cmap="Blues", extend="max")
    axes[0].set_title(f"FEM steady seepage (fixed mesh, h = {ref.element_size:g} m), k = {ref.steady.material.k:g} m/s",
                      fontsize=9)
    for ax, r in zip(axes[1:], results):
        s = r.snapshot
        ax.scatter(s["soil_x"][:, 0], s["soil_x"][:, 1], c=s["soil_p"] * KPA, s=4, cmap="Blues", vmin=0, vmax=vmax)
        ax.set_title(f"{_name(r)}, dx = {r.dx:g} m: window mean p at the soil particles, t = "
                     f"{r.window[0]:.2f}-{r.window[1]:.2f} s", fontsize=9)
    for ax in axes:
        ax.plot(fem_line[:, 0], fem_line[:, 1], "r-", lw=1.2, label="FEM phreatic line (p = 0)")
        for r in results:
            ax.plot(r.phreatic[:, 0], r.phreatic[:, 1], "-", color=COLOURS[_name(r)], lw=1.0,
                    label=f"SPH phreatic line, {_name(r)}")
        _outline(ax, g)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
        ax.set_xlim(0.3, 2.3)
    axes[-1].set_xlabel("x (m)")
    axes[0].legend(loc="upper right", fontsize=6)
    fig.colorbar(cs, ax=axes, label="pore pressure p (kPa, compression positive)", shrink=0.8)
    fig.savefig(path, dpi=140)
    plt.close(fig)
    return Path(path)


def flow_vectors(results, ref, path) -> Path:
    g = ref.geometry
    fig, axes = plt.subplots(1 + len(results), 1, figsize=(10, 2.4 * (1 + len(results))), constrained_layout=True,
                             sharex=True)
    xa, ya = np.meshgrid(np.arange(0.3, 2.3, 0.045), np.arange(0.0225, g.crest_level, 0.045))
    pts = np.vstack([xa.ravel(), ya.ravel()])
    q = ref.steady.discharge_at(pts)
    wet = ref.pore_pressure_at(pts) > 0
    # the same arrow scale on every panel: the mean q over the river depth drawn 0.04 m long
    scale = float(ref.discharge) / g.river_level / 0.04
    kw = dict(color="k", scale=scale, scale_units="xy", angles="xy", width=0.0018)
    axes[0].quiver(pts[0, wet], pts[1, wet], q[0, wet], q[1, wet], **kw)
    axes[0].set_title("FEM specific discharge q (m/s)", fontsize=9)
    for ax, r in zip(axes[1:], results):
        s = r.snapshot
        pore = s["porosity"] < 0.7
        x, v, n = s["x"][pore], s["v"][pore], s["porosity"][pore]
        b = 2 * r.dx
        ix = np.floor(x[:, 0] / b).astype(int)
        iy = np.floor(x[:, 1] / b).astype(int)
        key = ix * 100000 + iy
        uk, inv = np.unique(key, return_inverse=True)
        cnt = np.bincount(inv)
        qx = np.bincount(inv, n * v[:, 0]) / cnt
        qy = np.bincount(inv, n * v[:, 1]) / cnt
        cx = (uk // 100000 + 0.5) * b
        cy = (uk % 100000 + 0.5) * b
        ax.quiver(cx, cy, qx, qy, **kw)
        ax.set_title(f"{_name(r)}: q = n v_w of the pore water at t = {r.t_end:.2f} s, mean over cells of 2 dx",
                     fontsize=9)
    for ax in axes:
        _outline(ax, g)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
        ax.set_xlim(0.3, 2.3)
        ax.set_ylim(0.0, g.crest_level + 0.02)
    axes[-1].set_xlabel("x (m)")
    fig.savefig(path, dpi=140)
    plt.close(fig)
    return Path(path)


def discharge(results, ref, path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    for r, ls in zip(results, ("-", "--", ":")):
        m = _name(r)
        for name, hist, col in (("inflow", r.history["inflow"], "tab:blue"),
                                ("outflow", r.history["outflow"], "tab:red")):
            tc, rate = _sliding_rate(hist, 0.1 * r.time_scale)
            ax.plot(tc, rate / 1000.0, ls, color=col, label=f"{name} rate, {m}")
        t = np.array(r.history["t"])
        qs = np.array(r.history["q_sec"])
        for i, col in enumerate(("tab:olive", "tab:green", "tab:cyan")):
            if len(t):
                ax.plot(t, qs[:, i], ls, color=col, lw=0.6, label=f"section {i + 1}, {m}")
        ax.axvspan(*r.window, color="0.9", zorder=0)
    ax.axhline(float(ref.discharge), color="k", lw=1.0, label="FEM discharge (river boundary)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("discharge q (m$^2$/s per m)")
    ax.set_title("dike seepage: discharge against time (grey: measuring window)", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    fig.savefig(path, dpi=140)
    plt.close(fig)
    return Path(path)


def sections(results, ref, path) -> Path:
    fp = ref.section_profiles()
    labels = {"p": "p (kPa, compression +)", "syy_eff": "syy' (kPa, tension +)", "syy": "syy total (kPa, tension +)"}
    fig, axes = plt.subplots(3, 3, figsize=(10, 9), constrained_layout=True)
    for j, s in enumerate((1, 2, 3)):
        f = fp[fp.section.astype(str) == str(s)].sort_values("y")
        for i, q in enumerate(("p", "syy_eff", "syy")):
            ax = axes[i, j]
            ax.plot(f[q] * KPA, f["y"], "k-", lw=1.2, label="FEM")
            for r in results:
                a = r.profiles[r.profiles.section.astype(str) == str(s)].sort_values("y")
                ax.plot(a[q] * KPA, a["y"], "--", color=COLOURS[_name(r)], lw=1.0, label=_name(r))
            ax.set_xlabel(labels[q], fontsize=8)
            if j == 0:
                ax.set_ylabel("y (m)")
            if i == 0:
                ax.set_title(f"section {s}, x = {ref.geometry.section_x[s - 1]:.3f} m", fontsize=9)
    axes[0, 0].legend(fontsize=7)
    fig.savefig(path, dpi=140)
    plt.close(fig)
    return Path(path)


def transient_lines(results, tref, path) -> Path:
    """Phreatic lines at the recorded times: FEM transient (black), SPH models (colours), the
    starting line (grey dotted), the FEM steady line (grey); a band of +-2 dx around the FEM line
    (the acceptance)."""
    g = tref.steady.geometry
    labels = tref.labels
    x0 = g.x_riverside_toe + g.riverside_slope * (g.river_level - g.foundation_depth)
    xs = np.linspace(x0, g.x_landside_toe, 201)
    start = np.minimum(g.water_table_y(xs), g.ground_surface_y(xs))
    steady = tref.steady.phreatic_line()
    fig, axes = plt.subplots(len(labels), 1, figsize=(9, 2.3 * len(labels)), constrained_layout=True, sharex=True)
    axes = np.atleast_1d(axes)
    dx = results[0].dx
    for ax, lab, t in zip(axes, labels, tref.times):
        fl = tref.phreatic_line(lab)
        ax.fill_between(fl[:, 0], fl[:, 1] - 2 * dx, fl[:, 1] + 2 * dx, color="0.85", lw=0, label="FEM +- 2 dx")
        ax.plot(xs, start, ":", color="0.4", lw=1.0, label="start (t = 0, both)")
        ax.plot(steady[:, 0], steady[:, 1], "-", color="0.6", lw=0.8, label="FEM steady")
        ax.plot(fl[:, 0], fl[:, 1], "k-", lw=1.3, label="FEM transient")
        for r in results:
            tr = r.transient
            if lab in tr["labels"]:
                line = tr["lines"][tr["labels"].index(lab)]
                ax.plot(line[:, 0], line[:, 1], "--", color=COLOURS[_name(r)], lw=1.1, label=f"SPH {_name(r)}")
        _outline(ax, g)
        ax.set_ylabel("y (m)")
        ax.set_title(f"t = {lab[1:-2]} t_s = {t:.3f} s (SPH: mean over {results[0].transient['width']:.3f} s), "
                     f"dx = {dx:g} m", fontsize=9)
        ax.set_xlim(x0 - 0.1, g.x_landside_toe + 0.1)
        ax.set_ylim(0.0, g.crest_level + 0.02)
    axes[-1].set_xlabel("x (m)")
    axes[0].legend(fontsize=6, ncol=3, loc="upper right")
    fig.savefig(path, dpi=140)
    plt.close(fig)
    return Path(path)


def make_dike_seepage_figures(results, ref, out_dir, transient=None) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [p_map(results, ref, out / "dike_seepage_p_map.png"),
             flow_vectors(results, ref, out / "dike_seepage_flow.png"),
             discharge(results, ref, out / "dike_seepage_discharge.png"),
             sections(results, ref, out / "dike_seepage_sections.png")]
    if transient is not None:
        paths.append(transient_lines(results, transient, out / "dike_seepage_transient.png"))
    return paths
