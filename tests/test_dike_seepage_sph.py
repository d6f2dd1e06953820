"""The SPH seepage dike (verification/cases/dike_seepage_sph.py, issue 12), fast checks.

Truths: the comparison rows on constructed fields (a line shifted by a known distance, profiles
scaled by a known factor, discharges off by known fractions), the particle set-up against the
description (no free water inside the soil polygon, the spacing across the soil face, one water
particle mass), mass bookkeeping of a short run with the regions acting (water now = water at
the start + added - removed - sunk, to round-off), and the hydrostatic limit (river at the
landside level = the original ground: no flow; the FEM gives p = rho_w g (ground - y) below the
ground).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from sph.particles import SOIL, WALL, WATER
from sph.soil_params import SoilParams
from verification.cases import dike_seepage_sph as ds
from verification.cases.seepage_fem import seepage_geometry

QUIET = dict(log=None)


def _profiles(scale=1.0, n=41):
    frames = []
    for s, top in ((1, 0.41), (2, 0.25), (3, 0.15)):
        y = np.linspace(0.0, top, n)
        p = 9810.0 * np.maximum(0.2 - y, 0.0) * scale
        syy_eff = -6000.0 * (top - y) * scale
        frames.append(pd.DataFrame({"section": str(s), "y": y, "p": p, "syy_eff": syy_eff,
                                    "syy": syy_eff - p}))
    return pd.concat(frames, ignore_index=True)


def test_comparison_rows_on_constructed_fields():
    """FEM stand-in: a straight phreatic line, linear section profiles, q = 5e-3 m^2/s. The 'SPH'
    fields: q_in 3% high, q_out 1% low, the line 0.5 dx high on [1.0, 1.5] and 1.5 dx high on
    [1.5, 1.9] (mean over the FEM range [1.0, 1.9] = (0.5 * 0.5 + 1.5 * 0.4) / 0.9 dx, max 1.5 dx),
    profiles 2% high on a finer y grid (linear between the kinks: interpolation exact except the
    FEM's kink of p, which is on both grids)."""
    dx = 0.02
    line = lambda x: 0.33 - 0.1 * (np.asarray(x) - 1.0)       # noqa: E731
    ref = SimpleNamespace(discharge=5e-3, phreatic_y=line, phreatic_range=lambda: (1.0, 1.9),
                          section_profiles=lambda: _profiles(1.0))
    x = np.linspace(0.9, 2.0, 1101)
    shift = np.where(x < 1.5, 0.5 * dx, 1.5 * dx)
    sph = _profiles(1.02, n=411)
    r = SimpleNamespace(correction="both", dx=dx, q_in=1.03 * 5e-3, q_out=0.99 * 5e-3,
                        phreatic=np.column_stack([x, line(x) + shift]), profiles=sph)
    rows = {(row["quantity"], str(row["section"]), row["metric"]): row["value"] for row in ds.comparison_rows(r, ref)}
    assert all(row["model"] == "sph_corrected" and row["case"] == "dike_seepage" for row in ds.comparison_rows(r, ref))
    assert rows[("", "", "discharge_rel_err_vs_fem")] == pytest.approx(0.03, abs=1e-12)
    assert rows[("", "", "steady_rate_mismatch")] == pytest.approx(0.04 / 1.01, abs=1e-12)
    # the step at x = 1.5 is resolved on 201 points: the mean to within one point's share
    assert rows[("", "", "phreatic_mean_dist_dx")] == pytest.approx((0.25 + 0.6) / 0.9, abs=1.0 / 200)
    assert rows[("", "", "phreatic_max_dist_dx")] == pytest.approx(1.5, abs=1e-9)
    for s in ("1", "2", "3"):
        for q in ("p", "syy_eff", "syy"):
            assert rows[(q, s, "rel_l2_vs_fem")] == pytest.approx(0.02, abs=2e-4), (q, s)
    # and the FEM's own fields give zero
    r0 = SimpleNamespace(correction="none", dx=dx, q_in=5e-3, q_out=5e-3, phreatic=np.column_stack([x, line(x)]),
                         profiles=_profiles(1.0))
    rows0 = {(row["quantity"], str(row["section"]), row["metric"]): row["value"] for row in ds.comparison_rows(r0, ref)}
    assert max(abs(v) for v in rows0.values()) < 1e-12


def test_particles_follow_the_description():
    """Default dike, river at 80%: free water only above the ground surface, no closer than
    (dx + s)/2 to a soil particle, every water particle of mass n rho_w dx^2, free water up to the
    river level (the last whole row below it), the left wall above the river level; the inflow
    strip starts within one row of its target mass (its lattice fills up to a row below the level)."""
    g = seepage_geometry()
    dx = g.foundation_depth / 2
    sp = SoilParams(E=1e6, nu=0.25, porosity=0.4, k=1.0)
    st = ds.dike_particles(g, dx, sp, c0=26.0)
    P = st.P
    w = P.kind == WATER
    free = w & (P.porosity == 1.0)
    soil = P.kind == SOIL
    assert free.sum() == st.counts["free_water"] > 0
    xf = P.x[free]
    assert np.all(xf[:, 1] >= g.ground_surface_y(xf[:, 0]))
    assert not np.any(g.contains(xf))
    d = np.min(np.linalg.norm(xf[:, None, :] - P.x[soil][None, :, :], axis=2), axis=1)
    assert d.min() >= 0.5 * (dx + st.spacing_free) - 1e-9
    assert np.allclose(P.m[w], 0.4 * 1000.0 * dx * dx, rtol=1e-14)
    assert xf[:, 1].max() + 0.5 * st.spacing_free <= g.river_level + 1e-12
    assert xf[:, 1].max() + 1.5 * st.spacing_free > g.river_level
    assert P.x[P.kind == WALL][:, 1].max() > g.river_level
    inflow = st.regions.inflow[0]
    deficit = inflow.target_mass() - inflow.mass_in(P)
    assert 0 <= deficit <= 1.05 * inflow.ncol * inflow.mass
    # pore water only inside the soil, one per soil particle below the starting line at most
    assert np.all(g.contains(P.x[w & ~free]))


def test_short_run_balances_the_water_mass():
    """A short run (dx = depth / 2, 0.03 s) with the regions every 20 steps: the water mass is the
    initial + added - removed - sunk to round-off (1e-12 relative), the inflow has added water
    (the lattice starts a row below the river level), and no particle has left the domain."""
    g = seepage_geometry()
    dx = g.foundation_depth / 2
    r = ds.run_dike(dx=dx, t_end=0.03, window_fraction=0.5, sample_every=20, **QUIET)
    h = r.history
    added, removed = h["inflow"][-1][1], h["outflow"][-1][1]
    assert added > 0
    assert h["m_water_end"] == pytest.approx(h["m_water_start"] + added - removed - h["sink_mass"], rel=1e-12)


def _still_dike(correction, porosity_support=None):
    """River at the landside level = the original ground (no flow), dx = depth / 3, 0.15 s (about
    11 periods of the foundation's undrained vertical wave 4 D / c); the case's model, or with the
    sampler's ``porosity_support`` set."""
    from verification.cases.seepage_fem import dike_reference
    g = seepage_geometry(river_fraction=0.0)
    dx = g.foundation_depth / 3
    opts = None if porosity_support is None else dict(ds.MODEL_OPTIONS, porosity_support=porosity_support)
    r = ds.run_dike(dx=dx, correction=correction, river_fraction=0.0, t_end=0.15, window_fraction=0.5,
                    model_options=opts, **QUIET)
    ref = dike_reference(g, k=r.k, element_size=0.03, river_fraction=None)
    return g, dx, r, ref


@pytest.fixture(scope="module")
def still_dike():
    return _still_dike("both")


@pytest.fixture(scope="module")
def still_dike_surface():
    return _still_dike("both", "surface")


@pytest.fixture(scope="module")
def still_dike_surface_uncorrected():
    return _still_dike("none", "surface")


def _p_error(still):
    g, dx, r, ref = still
    s = r.snapshot
    sel = s["in_soil"]
    p_fem = ref.pore_pressure_at(s["x"][sel].T, clip=True)
    ok = np.isfinite(p_fem)
    return float(np.sqrt(np.sum((s["p_f"][sel][ok] - p_fem[ok]) ** 2) / np.sum(p_fem[ok] ** 2)))


def test_hydrostatic_limit_nothing_flows(still_dike):
    """No flow: the FEM steady solve on the same description is hydrostatic (p = rho_w g (ground - y)
    below the ground, 1e-6), nothing leaves the SPH dike (outflow and sinks below one particle
    mass over the run) and the pore water's top stays within 1 dx of the ground."""
    g, dx, r, ref = still_dike
    s = r.snapshot
    sel = s["in_soil"]
    p_fem = ref.pore_pressure_at(s["x"][sel].T, clip=True)
    p_exact = 1000.0 * 9.81 * np.maximum(g.foundation_depth - s["x"][sel, 1], 0.0)
    assert np.nanmax(np.abs(p_fem - p_exact)) < 1e-6 * p_exact.max()
    m = 0.4 * 1000.0 * dx * dx
    assert r.history["outflow"][-1][1] < m and r.history["sink_mass"] < m
    top = r.phreatic
    assert np.all(np.abs(top[:, 1] - g.foundation_depth) < dx)


def test_hydrostatic_limit_pore_water_sees_the_soils_porosity(still_dike_surface, still_dike):
    """With the sampler's ``porosity_support="surface"`` the pore water of the still foundation, the
    top row under air and the rows under the dry dike body included, samples the soil's porosity:
    0.4 within the skeleton's own change over the run ((1 - n) eps_v, below 1e-3 here) away from the
    end walls, within 5e-3 in the corners where an end wall meets the surface (c short of 1 by the
    wall's share of the air, 2e-3 on a lattice: tests/test_seepage_sph.py). Truth: the uniform
    soil's porosity. The case's sampler (``"full"``, centred on the surface line) gives 0.54 in the
    top row under air (0.46 on average over the top row), which the same check sees."""
    g, dx = still_dike_surface[0], still_dike_surface[1]
    for still, ok in ((still_dike_surface, True), (still_dike, False)):
        s = still[2].snapshot
        sel = s["in_soil"]
        x, n = s["x"][sel, 0], s["porosity"][sel]
        mid = (x > 2.6 * dx) & (x < g.foundation_width - 2.6 * dx)
        if ok:
            assert np.max(np.abs(n[mid] - 0.4)) < 1e-3, n[mid].max()
            assert np.max(np.abs(n - 0.4)) < 5e-3, n.max()
        else:
            top = s["x"][sel, 1] > g.foundation_depth - dx
            assert n[top & mid].max() > 0.5, n[top & mid].max()         # 0.54 under air (0.4 under the body)


def test_hydrostatic_limit_uncorrected_with_the_soils_porosity_is_hydrostatic(still_dike_surface_uncorrected):
    """Uncorrected, with the soil's porosity sampled (``porosity_support="surface"``): the SPH pore
    water p_f at the last step against the FEM's hydrostatic field within 5% (relative L2, the
    acceptance for p of issue 12; measured 4.6%, the top row's free-surface error of the 3-row
    foundation, +29 Pa against 147 Pa). With the case's sampler it is 10%."""
    assert _p_error(still_dike_surface_uncorrected) < 0.05


@pytest.mark.xfail(strict=True, reason=(
    "measured defect (docs/sph_seepage.md, 'The hydrostatic limit'), two parts: (1) the case's sampler "
    "(porosity_support='full') gives the top row under air n = 0.54 instead of 0.4, and Biot's p_f grad n "
    "carries part of the water's weight: 14% (L2) below hydrostatic; with the soil's porosity "
    "(porosity_support='surface', not the case's default: it doubled the rectangular dam's discharge deficit and destabilised the flowing uncorrected dike) 8.6%, row "
    "means -5 / -46 / -56 Pa against 736 / 441 / 147 Pa; (2) that rest is the corrected water momentum at "
    "the free surface: at t = 0 with the exact hydrostatic field the water pass alone accelerates the top "
    "row by +2.3 m/s^2 upward (the compatible form's p_i L_i sum m_j grad W_ij on a truncated support, "
    "which in the continuum limit needs p = 0 at the top particles instead of dx/2 above them); "
    "uncorrected with the soil's porosity 4.6%"))
def test_hydrostatic_limit_gives_the_fem_hydrostatic_field(still_dike):
    """The SPH pore water p_f at the last step (water particles inside the soil) against the FEM's
    hydrostatic field within 5% (relative L2): the dike case's acceptance for p (issue 12), which the
    no-flow limit must meet with the discretisation's error alone."""
    err = _p_error(still_dike)
    assert err < 0.05, err


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="'k'"):
        ds.run_dike(k=-1.0)
    with pytest.raises(ValueError, match="'dx'"):
        ds.run_dike(dx=0.2)
    with pytest.raises(ValueError, match="'correction'"):
        ds.run_dike(correction="all")
    with pytest.raises(ValueError, match="'t_end'"):
        ds.run_dike(river_fraction=0.0)


@pytest.mark.parametrize("river", ["fixed", "graded"])
def test_river_graded_normal_to_the_bed_tiles_the_transition(river):
    """The dike's river and the pore water of its bed at t = 0 (dx = depth / 2, the run's sampler):
    volumes that tile space have a kernel sum of 1 (eq. 1, partition of unity; 1e-3 on a lattice).
    ``river="graded"`` (``graded_river_water``: layers graded normal to the bed and the riverside slope
    with the sampled porosity) within 2.5% along the bed (measured 0.994-1.002; the spacing changes by
    up to 30% within one h, a second-order quadrature error); the two fixed lattices miss by more than
    5% (measured 0.918 in the top pore row), so the check sees the defect. Both: one particle mass, free
    water above the ground surface and below the river level, pore water inside the soil below the
    starting line."""
    from sph.seepage_interface import InterfacePorosity
    from sph.simulation import Simulation
    from sph import physics
    from sph.config import SPHConfig
    from test_seepage_sph import water_volume_sum
    g = seepage_geometry()
    dx = g.foundation_depth / 2
    sp = SoilParams(E=1e6, nu=0.25, porosity=0.4, k=1.0)
    st = ds.dike_particles(g, dx, sp, c0=26.0, river=river)
    cfg = SPHConfig(dim=2, dx=dx, dt=1e-5, domain_lo=st.lo, domain_hi=st.hi)
    sampler = InterfacePorosity()
    sim = Simulation(st.P, cfg, rate_functions=[sampler, physics.water_rates], log=lambda *_: None)
    sampler(sim.particles, cfg, sim.neighbour_list(), sim.ws, None, 0.0, sim.stats)
    P = sim.particles
    w = np.flatnonzero(P.kind == WATER)
    assert np.allclose(P.m[w], 0.4 * 1000.0 * dx * dx, rtol=1e-14)
    soil = g.contains(P.x[w])
    xf, xp = P.x[w[~soil]], P.x[w[soil]]
    assert np.all(xf[:, 1] >= g.ground_surface_y(xf[:, 0])) and np.all(xf[:, 1] < g.river_level)
    assert np.all(xp[:, 1] < g.water_table_y(xp[:, 0]) + 1e-12)
    bed = w[(P.x[w, 0] > 0.1) & (P.x[w, 0] < 0.4) & (P.x[w, 1] < g.river_level - 2 * cfg.h)]
    dev = np.max(np.abs(water_volume_sum(sim, bed) - 1.0))
    if river == "graded":
        assert dev < 0.025, dev
    else:
        assert dev > 0.05, dev
    with pytest.raises(ValueError, match="'river'"):
        ds.dike_particles(g, dx, sp, c0=26.0, river="smooth")
