"""Acceptance checks of the FEM reference (issue 3).

Tolerances:
- 1e-10 (relative) where the exact solution lies in the P2 space: a layer on rollers under
  gravity has u_y quadratic in y and u_x = 0, also with a water table on a mesh line (density
  and the slope of p jump on element edges). What is left is round-off of a sparse direct
  solve, ~1e-14; 1e-10 leaves margin but catches any wrong load, BC or stress recovery.
- 0.5% for Terzaghi (issue 3): backward Euler is first order in time and P1 pressure second
  order in space; at dT_v = 2.5e-4 and 40 elements the errors measure ~0.07% (p) and
  ~1e-4 (U), so a real defect (wrong c_v, coupling sign, BC) fails by far.
- 0.1% mesh change between the last two refinements (issue 3) for the dike sections.
"""
import meshio
import numpy as np
import pytest

from fem_reference.biot import BiotProblem, BiotSolver
from fem_reference.dike import SoilParameters, section_profiles, solve_dike
from fem_reference.convergence import converge
from fem_reference.elasticity import solve_self_weight
from fem_reference.groundwater import densities, solve_groundwater
from fem_reference.mesh import mesh_outline, rectangle_outline
from fem_reference.output import write_vtu
from fem_reference.sampling import COLUMNS
from fem_reference.terzaghi import series_degree, terzaghi_column
from verification.geometry import DikeGeometry

E, NU, G = 1.0e5, 0.25, 9.81
K0 = NU / (1 - NU)
W, H, YW = 2.0, 1.0, 0.4
RHO_D, RHO_S = densities(2644.0, 0.4)
GW = 1000.0 * G


@pytest.fixture(scope="module")
def layer_mesh():
    return mesh_outline(rectangle_outline(W, H), 0.2)


@pytest.fixture(scope="module")
def layer_wt_mesh():
    return mesh_outline(rectangle_outline(W, H, water_table=YW), 0.15)


def random_points(n=400, seed=1):
    rng = np.random.default_rng(seed)
    return np.vstack([rng.uniform(0, W, n), rng.uniform(0, H, n)])


def test_mesh_groups_and_water_line_on_element_edges(layer_wt_mesh):
    m = layer_wt_mesh
    assert {"bottom", "left", "right", "ground_surface", "water_table"} <= set(m.boundaries)
    y = m.p[1, m.facets[:, m.boundaries["water_table"]]]
    assert np.allclose(y, YW, atol=1e-12)
    # the line spans the width: its facets add up to W
    x = m.p[0, m.facets[:, m.boundaries["water_table"]]]
    assert np.abs(x[1] - x[0]).sum() == pytest.approx(W, rel=1e-12)


def test_plain_layer_dry_p2_exact(layer_mesh):
    sol = solve_self_weight(layer_mesh, E, NU, RHO_D, G)
    P = random_points()
    s = sol.stress_at(P)
    syy = -RHO_D * G * (H - P[1])
    scale = RHO_D * G * H
    assert np.max(np.abs(s["syy"] - syy)) / scale < 1e-10
    assert np.max(np.abs(s["sxx"] - K0 * syy)) / scale < 1e-10
    assert np.max(np.abs(s["sxy"])) / scale < 1e-10
    assert np.max(np.abs(s["szz"] - NU * (s["sxx"] + s["syy"]))) / scale < 1e-12


def test_p1_option_runs_and_is_only_approximate(layer_mesh):
    sol = solve_self_weight(layer_mesh, E, NU, RHO_D, G, order=1)
    s = sol.stress_at(random_points())
    err = np.max(np.abs(s["syy"] + RHO_D * G * (H - random_points()[1]))) / (RHO_D * G * H)
    assert 1e-6 < err < 0.3  # constant-strain triangles: O(h) stress error, not exact


def test_base_reaction_equals_weight(layer_mesh):
    sol = solve_self_weight(layer_mesh, E, NU, RHO_D, G)
    Rx, Ry = sol.base_reaction()
    weight = RHO_D * G * W * H
    assert abs(Ry - weight) / weight < 1e-10
    assert abs(Rx) / weight < 1e-10
    assert sol.total_body_force()[1] == pytest.approx(-weight, rel=1e-12)


def test_dike_base_reaction_equals_weight():
    g = DikeGeometry()
    sol = solve_dike(g.outline(), g.element_size, groundwater=False)
    area = g.foundation_width * g.foundation_depth + g.dike_height * 0.5 * (
        g.crest_width + g.base_width)
    weight = SoilParameters().rho_dry * G * area
    assert abs(sol.skeleton.base_reaction()[1] - weight) / weight < 1e-10


def test_plain_layer_water_table_total_and_effective(layer_wt_mesh):
    sol = solve_groundwater(layer_wt_mesh, E, NU, [[0, YW], [W, YW]], RHO_D, RHO_S)
    P = random_points()
    y = P[1]
    s = sol.stress_at(P)
    syy = np.where(y > YW, -RHO_D * G * (H - y), -RHO_D * G * (H - YW) - RHO_S * G * (YW - y))
    p = GW * np.maximum(YW - y, 0)
    eff = syy + p
    scale = -syy.min()
    for key, exact in [("syy", syy), ("p", p), ("syy_eff", eff), ("sxx_eff", K0 * eff),
                       ("sxx", K0 * eff - p), ("szz_eff", NU * (1 + K0) * eff),
                       ("szz", NU * (1 + K0) * eff - p), ("sxy", 0 * y)]:
        assert np.max(np.abs(s[key] - exact)) / scale < 1e-10, key
    # effective base reaction plus the pore-water force on the base = total weight
    weight = G * W * (RHO_D * (H - YW) + RHO_S * YW)
    Ry = sol.skeleton.base_reaction()[1] + GW * YW * W
    assert abs(Ry - weight) / weight < 1e-10


def test_biot_steady_state_equals_effective_stress(layer_mesh):
    """Saturated layer drained at the top: steady Biot (hydrostatic seepage) = effective
    stress solve with p = gamma_w (H - y); and the transient run converges to it."""
    pr = BiotProblem(layer_mesh, E, NU, k=1e-4, gamma_w=GW, rho_sat=RHO_S, g=G)
    eff = solve_groundwater(layer_mesh, E, NU, [[0, H], [W, H]], RHO_S, RHO_S)
    P = random_points(200)
    u_ref = eff.displacement_at(P)
    scale = np.max(np.abs(u_ref))
    cv = 1e-4 * E * (1 - NU) / ((1 + NU) * (1 - 2 * NU)) / GW
    solver = BiotSolver(pr, dt=1.0 * H ** 2 / cv)  # one T_v per step
    st = solver.steady()
    assert np.max(np.abs(solver.displacement_at(st, P) - u_ref)) / scale < 1e-10
    assert np.max(np.abs(solver.pressure_at(st, P) - GW * (H - P[1]))) / (GW * H) < 1e-10
    # backward Euler damps the slowest mode by 1/(1 + (pi/2)^2 dT) per step: 12 steps of
    # dT_v = 1 leave < 1e-5 of the initial excess
    state = solver.run(solver.undrained(), 12)
    assert np.max(np.abs(solver.displacement_at(state, P) - u_ref)) / scale < 1e-5


def test_terzaghi_series_check_values():
    # formulas.md: U = 0.3568 at T_v = 0.1, 0.5041 at 0.2, 0.7640 at 0.5, 0.9313 at 1.0
    for T, U in [(0.1, 0.3568), (0.2, 0.5041), (0.5, 0.7640), (1.0, 0.9313)]:
        assert series_degree(T) == pytest.approx(U, abs=1e-4)


def test_terzaghi_isochrones_and_degree_of_consolidation():
    r = terzaghi_column(T_checks=(0.05, 0.2, 0.5))
    assert r["T_v"] == pytest.approx([0.05, 0.2, 0.5])
    for T, e in zip(r["T_v"], r["max_abs_err_p"]):
        assert e < 0.005, (T, e)  # 0.5% of the load q
    for T, Uf, Us in zip(r["T_v"], r["U_fem"], r["U_series"]):
        assert abs(Uf - Us) / Us < 0.005, (T, Uf, Us)


@pytest.mark.parametrize("groundwater", [False, True], ids=["dry", "groundwater"])
def test_dike_sections_converge(groundwater):
    g = DikeGeometry()
    r = converge(g.outline(), h0=0.04, groundwater=groundwater, tol=1e-3, max_levels=3)
    assert r.converged, r.levels
    assert max(r.final_change().values()) < 1e-3
    assert list(r.profiles.columns[1:]) == COLUMNS
    prof = r.profiles[r.profiles.section == "1"]
    # depth runs from the ground surface down; syy grows (compression) with depth
    assert prof.depth.iloc[0] == pytest.approx(0.0, abs=1e-6)
    assert prof.depth.iloc[-1] == pytest.approx(g.crest_level, rel=1e-6)
    assert prof.syy.iloc[-1] < prof.syy.iloc[len(prof) // 2] < 0


def test_default_dike_solution_outputs(tmp_path):
    g = DikeGeometry()
    sol = solve_dike(g.outline(), g.element_size, groundwater=True)
    prof = section_profiles(sol, g.outline())
    wet = prof.p > 0
    assert wet.any() and (~wet).any()
    # effective = total + p on the diagonal, shear untouched
    assert np.allclose(prof.syy_eff, prof.syy + prof.p)
    assert np.allclose(prof.sxy_eff, prof.sxy)
    path = write_vtu(tmp_path / "dike.vtu", sol)
    m = meshio.read(path)
    for k in ("displacement", "sxx", "syy", "sxy", "szz", "p", "syy_eff"):
        assert k in m.point_data
    assert np.nanmax(m.point_data["p"]) == pytest.approx(GW * g.river_level, rel=1e-9)


def test_fem_checks_rows_and_profiles(tmp_path):
    from verification.cases.fem_checks import run
    from verification.results import COLUMNS as METRIC_COLUMNS

    rows = run(quick=True, out_dir=tmp_path)
    assert all(set(r) == set(METRIC_COLUMNS) for r in rows)
    by = {(r["case"], r["quantity"], r["section"], r["metric"]): r["value"] for r in rows}
    assert by[("fem_plain_layer", "syy_dry", "", "max_rel_err")] < 1e-10
    assert by[("fem_plain_layer", "syy_eff_wt", "", "max_rel_err")] < 1e-10
    assert by[("fem_terzaghi", "p", "", "max_abs_err_p")] < 0.005
    for case in ("dike_dry", "dike_groundwater"):
        for sec in "123":
            assert by[(case, "stress", sec, "mesh_rel_change")] < 1e-3
        assert by[(case, "default_mesh", "", "solve_s")] > 0
        assert (tmp_path / f"{case}_fem_sections.csv").exists()
    assert not (tmp_path / "metrics.csv").exists()
