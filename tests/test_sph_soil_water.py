"""Two-layer soil-water SPH (issue 5): saturated column, Terzaghi, drag balance, mass, particle generator."""
import numpy as np
import pytest

from sph import physics
from sph.config import SPHConfig
from sph.coupling import drag_force_totals
from sph.particles import SOIL, WALL, WATER
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams
from verification.cases.columns import run_column, soil_column
from verification.cases.terzaghi import ramp_scale, ramped_reference, run_terzaghi, terzaghi_U
from verification.geometry import DikeGeometry
from verification.lattice import dike_particles


@pytest.mark.parametrize("correction", ["none", "both"])
def test_drag_forces_are_equal_and_opposite(correction):
    sp = SoilParams(k=1e-3)
    P, lo, hi = soil_column(0.1, 0.05, 0.01, sp, saturated=True)
    rng = np.random.default_rng(3)
    P.v[P.kind != WALL] = rng.normal(scale=1e-3, size=(int(np.sum(P.kind != WALL)), 2))
    P.x[P.kind != WALL] += rng.uniform(-2e-3, 2e-3, size=(int(np.sum(P.kind != WALL)), 2))
    rates = SoilRates(sp)
    cfg = SPHConfig(dim=2, dx=0.01, dt=1e-6, domain_lo=lo, domain_hi=hi, c0=50.0, correction=correction)
    sim = Simulation(P, cfg, rate_functions=[physics.water_rates, rates], wave_speed=rates.wave_speed(cfg))
    sim.neighbour_list()
    sim.evaluate_rates(0.0)
    fw, fs = drag_force_totals(sim.particles, rates.drag)
    assert np.linalg.norm(fw) > 0
    assert np.linalg.norm(fw + fs) < 1e-12 * np.linalg.norm(fw)


def test_terzaghi_series_check_values():
    for tv, ref in ((0.1, 0.3568), (0.2, 0.5041), (0.5, 0.7640), (1.0, 0.9313)):
        assert terzaghi_U(tv) == pytest.approx(ref, abs=1e-4)


def test_ramped_reference_against_finite_differences():
    """The series superposed over the load ramp against an independent Crank-Nicolson solution of
    dp/dt = c_v p_zz + u0 ds/dt, p = 0 at the drained top, dp/dz = 0 at the base (run_terzaghi's values)."""
    H, c_v, u0, t_load = 0.2, 0.0555063, 490.196, 0.0432383
    nz = 200
    dz = H / nz
    A = (np.diag(-2.0 * np.ones(nz)) + np.diag(np.ones(nz - 1), 1) + np.diag(np.ones(nz - 1), -1)) * c_v / dz ** 2
    A[0, 1] *= 2.0                                    # mirror node at the impermeable base
    dt = t_load / 400
    Binv = np.linalg.inv(np.eye(nz) - 0.5 * dt * A)
    step = Binv @ (np.eye(nz) + 0.5 * dt * A)
    z = np.arange(nz + 1) * dz
    p, t = np.zeros(nz), 0.0
    for Tv in (0.1, 0.5):
        t_end = 0.5 * t_load + Tv * H ** 2 / c_v
        while t < t_end - 1e-12:
            p = step @ p + Binv @ np.full(nz, u0 * (ramp_scale(t + dt, t_load) - ramp_scale(t, t_load)))
            t += dt
        pz = np.append(p, 0.0)
        U_ref, u_ref = ramped_reference(t, t_load, c_v, H, u0, np.array([H / 2]))
        assert np.interp(H / 2, z, pz) == pytest.approx(u_ref[0], rel=1e-4)
        assert 1.0 - np.sum(0.5 * (pz[1:] + pz[:-1]) * dz) / H / u0 == pytest.approx(U_ref, abs=1e-4)


@pytest.mark.parametrize("correction", ["none", "both"])
def test_saturated_column(correction):
    r = run_column(E=10e6, resolution=20, correction=correction, saturated=True)
    assert r.converged
    assert r.p_rms_rel_err < 0.01
    assert r.syy_rms_rel_err < 0.02
    assert r.mass_change_soil == 0.0 and r.mass_change_water == 0.0
    assert r.drag_sum < 1e-10


def test_terzaghi_coarse():
    """Coarse (H/10) and short check; make verify runs H/20 against the 3% tolerance."""
    r = run_terzaghi(resolution=10, correction="both")
    assert r.U_max_abs_err < 0.05
    assert r.p_mid_max_rel_err < 0.08
    assert r.mass_change_water == 0.0 and r.drag_sum < 1e-10


def test_terzaghi_side_walls_end_at_the_soil_top():
    """Wall particles above a loaded surface take its stress and press on it (run_terzaghi docstring)."""
    sp = SoilParams(E=0.1e6)
    P, _, _ = soil_column(0.2, 0.08, 0.01, sp, saturated=True, top_extra=0.0)
    assert P.x[P.kind == WALL, 1].max() < 0.2
    P, _, _ = soil_column(0.2, 0.08, 0.01, sp, saturated=True)
    assert P.x[P.kind == WALL, 1].max() > 0.2 + 0.01       # the other columns keep 2 dx


def test_terzaghi_periodic_column_carries_the_load():
    """Without side walls the corrected column carries q at mid-depth (u0 right) and follows the
    series solution; measured at H/10: load 0.995-0.998 q, p_mid -2.2%, U +1.2%."""
    r = run_terzaghi(resolution=10, correction="both", lateral="periodic")
    assert r.load_mid_max_rel_err < 0.01
    assert r.p_mid_max_rel_err < 0.03
    assert r.U_max_abs_err < 0.02
    assert r.mass_change_water == 0.0 and r.drag_sum < 1e-10
    with pytest.raises(ValueError, match="'lateral'"):
        run_terzaghi(resolution=10, lateral="open")


def test_dike_particles_from_the_geometry():
    g = DikeGeometry()
    P, lo, hi, counts = dike_particles(g, SoilParams(E=0.1e6))
    assert counts["soil"] == P.count(SOIL) and counts["water"] == P.count(WATER) and counts["wall"] == P.count(WALL)
    assert abs(counts["soil"] - 4885) / 4885 < 0.05 and abs(counts["water"] - 2211) / 2211 < 0.05
    assert g.contains(P.x[P.kind == SOIL]).all()
    assert g.contains(P.x[P.kind == WATER], "saturated").all()
    walls = P.x[P.kind == WALL]
    assert walls[:, 1].min() == pytest.approx(-2.5 * g.particle_spacing)   # three layers under the base
    assert not g.contains(walls).any()
    dry = dike_particles(g.without_water(), SoilParams())[3]
    assert dry["water"] == 0 and dry["soil"] == counts["soil"]
    with pytest.raises(ValueError, match="'dx'"):
        dike_particles(g, SoilParams(), dx=-1.0)


def test_section_sampling_and_vtu(tmp_path):
    from sph.soil_output import COLUMNS, section_profile, write_soil_vtu
    r = run_column(E=10e6, resolution=20, correction="none", saturated=True)
    P, rates, H, dx = r.sim.particles, r.rates, r.H, r.dx
    df = section_profile(P, rates, x=0.5 * 8 * dx, y_bottom=2 * dx, y_top=H - 2 * dx, h=r.sim.config.h, n=11)
    assert list(df.columns[1:]) == COLUMNS or list(df.columns) == COLUMNS
    p_ref = 1000 * 9.81 * (H - df.y)
    assert np.max(np.abs(df.p - p_ref)) < 0.03 * 1000 * 9.81 * H
    np.testing.assert_allclose(df.syy, df.syy_eff - df.p)
    write_soil_vtu(tmp_path / "soil.vtu", P, rates)
    assert (tmp_path / "soil.vtu").stat().st_size > 0
