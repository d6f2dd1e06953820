"""The SPH dike seepage transient (issue 12, ``dike_seepage_transient``), fast checks.

Truths and tolerances:
- FEM transient from a given initial head (the SPH's starting straight line, hydrostatic below it
  and dry above it), levels held from t = 0: it starts on that line (at t = 0.002 t_s the line is
  far closer to the start than to the steady line, which a solve ignoring ``h0`` would start on)
  and tends to the steady solve, max |h - h_steady| < 1e-6 of the dike height at 15 t_s (the line
  is within 0.1 mm of steady by 0.75 t_s at element 0.02 m, docs/sph_seepage.md; the rest is the
  Picard tolerance, 1e-7 of the head range per step), with the cumulative water balance (storage
  change = integrated net inflow) to 1e-6 (measured 1e-7 at 0.02 m, the per-step tolerance).
- The distance rows on constructed lines: the 'SPH' line 0.5 dx above the 'FEM' line on one part
  of the range and 1.5 dx on the other gives max 1.5 dx and the length-weighted mean; the start
  line 0.25 dx above gives 0.25 / 0.25.
- A short SPH run (0.02 t_s) produces the rows with the issue's names at each recorded time;
  its starting line is the description's straight line within the lattice's dx/2 (the top pore
  water particle of a column lies less than one row below the line and its volume's top dx/2
  above its centre), and by 0.01 t_s the water, starting at rest, cannot have moved the line by
  more than g t^2 / 2 = 1.4 mm (0.03 dx): the SPH line's distance from the FEM's is at most the
  start's distance plus the FEM line's own shift plus 0.1 dx (the particles' jitter).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fem_reference.seepage import SeepageMaterial
from fem_reference.seepage_steady import solve_steady
from fem_reference.seepage_transient import solve_transient, time_grid
from verification.cases import dike_seepage_sph as ds
from verification.cases.seepage_fem import dike_reference, seepage_geometry, seepage_time_scale
from verification.checks import CHECKS

K = 1.0


def test_fem_transient_from_the_straight_line_tends_to_the_steady_solve():
    ref = dike_reference(k=K, element_size=0.04)
    g, st = ref.geometry, ref.steady
    ts = seepage_time_scale(g, K, st.material.porosity)
    mat = SeepageMaterial(k=K, specific_storage=0.014)       # the SPH's storage, ds.sph_specific_storage
    h0 = g.water_table_y(st.mesh.p[0])
    early = 0.002 * ts
    steps = time_grid(15 * ts, ts / 500, growth=1.2, dt_max=ts / 4, include=[early])
    tr = solve_transient(st.mesh, st.bcs, mat, steps, output_times=[early], h0=h0, op=st.op)
    # the steady solve of the same mesh and boundaries, independent of the transient's path
    steady = solve_steady(st.mesh, st.bcs, mat, op=st.op)
    assert np.max(np.abs(tr.final.h - steady.h)) < 1e-6 * g.dike_height
    assert tr.mass_balance_rel_err < 1e-6
    x = np.linspace(*ref.phreatic_range(), 31)[1:-1]
    y_early, y_start, y_steady = tr.at(early).phreatic_y(x), g.water_table_y(x), steady.phreatic_y(x)
    assert np.nanmax(np.abs(y_steady - y_start)) > 0.02              # the line has somewhere to go
    assert np.nanmax(np.abs(y_early - y_start)) < 0.3 * np.nanmax(np.abs(y_early - y_steady))
    with pytest.raises(ValueError, match="h0"):
        solve_transient(st.mesh, st.bcs, mat, steps[:2], h0=h0[:-1], op=st.op)


def test_transient_rows_on_constructed_lines():
    g = seepage_geometry()
    dx = 0.03
    start_y = lambda x: np.minimum(g.water_table_y(x), g.ground_surface_y(x))   # noqa: E731
    fem = lambda x: start_y(x) + 0.02                                # noqa: E731  (FEM line at t)
    x = np.linspace(0.9, 2.0, 1101)
    shift = np.where(x < 1.4, 0.5 * dx, 1.5 * dx)                     # on the FEM range [1.0, 1.9]
    snap = SimpleNamespace(phreatic_y=fem)
    steady = SimpleNamespace(phreatic_y=lambda x: start_y(x) + 0.04, phreatic_range=lambda: (1.0, 1.9))
    tref = SimpleNamespace(at=lambda lab: snap, phreatic_range=lambda lab: (1.0, 1.9), steady=steady)
    x_in = g.x_riverside_toe + g.riverside_slope * (g.river_level - g.foundation_depth)
    xs = np.linspace(x_in, g.x_landside_toe, 300)
    start = np.column_stack([xs, np.minimum(g.water_table_y(xs), g.ground_surface_y(xs)) + 0.25 * dx])
    r = SimpleNamespace(correction="none", dx=dx, geometry=g,
                        transient={"labels": ["t0.1ts"], "lines": [np.column_stack([x, fem(x) + shift])],
                                   "samples": [7], "initial": start})
    rows = {(row["section"], row["metric"]): row for row in ds.transient_rows(r, tref)}
    assert all(row["case"] == "dike_seepage_transient" and row["model"] == "sph_uncorrected"
               for row in rows.values())
    assert rows[("t0.1ts", "phreatic_max_dist_dx")]["value"] == pytest.approx(1.5, abs=1e-9)
    # 0.4 of the range at 0.5 dx, 0.5 at 1.5 dx; the step resolved on 201 points
    assert rows[("t0.1ts", "phreatic_mean_dist_dx")]["value"] == pytest.approx((0.4 * 0.5 + 0.5 * 1.5) / 0.9,
                                                                              abs=1.0 / 200)
    assert rows[("t0", "phreatic_max_dist_dx")]["value"] == pytest.approx(0.25, abs=1e-9)
    assert rows[("t0", "phreatic_mean_dist_dx")]["value"] == pytest.approx(0.25, abs=1e-9)
    assert rows[("t0.1ts", "line_samples")]["value"] == 7
    # rise: (0.02 m + the mean shift) / 0.04 m over the steady range [1.0, 1.9]
    assert rows[("t0.1ts", "mean_rise_fraction")]["value"] == pytest.approx(
        (0.02 + dx * (0.4 * 0.5 + 0.5 * 1.5) / 0.9) / 0.04, abs=dx / 200 / 0.04)


def test_short_run_records_the_lines_and_gives_the_rows():
    dx = 0.045
    fr = (0.005, 0.01)
    r = ds.run_dike(dx=dx, correction="both", t_end_fraction=0.02, window_fraction=0.01, transient_fractions=fr,
                    transient_width=0.004, sample_every=20)
    labels = [ds.transient_label(f) for f in fr]
    assert r.transient["labels"] == labels == ["t0.005ts", "t0.01ts"]
    assert all(n >= 1 for n in r.transient["samples"])
    tref = ds.fem_transient(r, dike_reference(k=r.k, element_size=0.04))
    rows = ds.fem_transient_rows(tref, dx) + ds.transient_rows(r, tref)
    got = {(row["model"], row["section"], row["metric"]): row["value"] for row in rows}
    for lab in ["t0"] + labels:
        for metric in ("phreatic_max_dist_dx", "phreatic_mean_dist_dx"):
            assert np.isfinite(got[("sph_corrected", lab, metric)])
    assert all(row["case"] == "dike_seepage_transient" for row in rows)
    start = got[("sph_corrected", "t0", "phreatic_max_dist_dx")]
    assert start <= 0.5 + 1e-9
    for lab in labels:
        assert got[("sph_corrected", lab, "phreatic_max_dist_dx")] <= (
            start + got[("fem", lab, "phreatic_shift_from_start_dx")] + 0.1)
    for lab in labels:     # the FEM line has started to rise, far from steady (0.005-0.01 t_s)
        assert 0.0 < got[("fem", lab, "mean_rise_fraction")] < 0.5
    assert got[("fem", "", "specific_storage")] == pytest.approx(ds.sph_specific_storage(r.history["params"]))
    with pytest.raises(ValueError, match="transient_fractions"):
        ds.run_dike(dx=dx, transient_fractions=(0.5, 0.1))
    with pytest.raises(ValueError, match="transient_width"):
        ds.run_dike(dx=dx, transient_width=0.2)


def test_the_gate_covers_every_stated_time():
    gated = {c.section for c in CHECKS if c.case == "dike_seepage_transient" and c.model == "sph_corrected"
             and c.metric == "phreatic_max_dist_dx" and c.limit == 2.0}
    assert gated == {ds.transient_label(f) for f in ds.TRANSIENT_FRACTIONS}


def test_specific_storage_of_the_sph_water_and_skeleton():
    # K_f = rho_w c0^2 = 1e6 Pa at c0 = 31.62 m/s; m_v = (1.25)(0.5) / (1e6 * 0.75) = 8.333e-7 1/Pa
    p = dict(porosity=0.4, E=1e6, nu=0.25, c0=1e3 ** 0.5)
    assert ds.sph_specific_storage(p) == pytest.approx(1000 * 9.81 * (0.4e-6 + 0.625 / 0.75e6), rel=1e-12)
