"""Frictional strength of the SPH Drucker-Prager skeleton in *flow* against exact truths
(verification/cases/infinite_slope.py; derivations and figures in docs/sph_plasticity.md,
"Truth tests in flow"). Issue 13's material: c = 0, psi = 0, nu = 0.3, E = 0.84 MPa, dx = H/10,
H = 0.1 m, periodic layer of 12 dx on a rough (no-slip) base, artificial viscosity alpha = 0.1.

Truths (stress tension positive):
- an infinite slope of the psi = 0 cone can flow steadily only at tan(theta_c) = 3 alpha_phi
  (steady plastic simple shear: equal normal stresses, |s_xy| / -s_yy = 3 alpha_phi; 18.39 deg
  at phi = 19.8, 25.66 deg at phi = 30): it must stand 1 deg below and flow 1 deg above;
- a flowing layer (or a layer sliding on a horizontal rough floor) has its centre of mass
  accelerated by g cos(theta) (tan(theta) - 3 alpha_phi): the friction it mobilises,
  tan(theta) - a / (g cos theta), is 3 alpha_phi;
- in that flow the normal stresses are equal (s_zz = p, s_xx = s_yy) and tau / sigma_n = 3 alpha_phi
  inside the layer.

Tolerances (measured figures in the doc):
- friction mobilised in flow: -5% / +8% of 3 alpha_phi. The artificial viscosity only adds
  resistance, growing with speed (+4.5% at theta = 25 deg, phi = 19.8, v ~ 0.34 m/s, +8.9% at
  30 deg); the rough wall's shear stress is copied from the soil without the body-force
  increment its normal stress gets (soil_boundary.py), a first-order error under gravity tilted
  against the wall: -6.4% at H/5, -2.6% (phi 19.8) to -4.0% (phi 30) at H/10, -0.5% at H/20
  near theta_c. The Mohr-Coulomb alternative tan(phi) is +8.3% (phi 19.8) and +20% (phi 30)
  away from 3 alpha_phi, a cone matched in triaxial compression
  (alpha = 2 sin phi / (sqrt 3 (3 - sin phi))) +33% and +44%: outside the band;
- interior tau / sigma_n within 3%: the accelerating layer's s_xx - s_yy reaches 0.13 sqrt(J2)
  (measured), which moves tau / -s_yy at yield by up to 2%. This also separates the cone matched
  in triaxial extension (alpha = 2 sin phi / (sqrt 3 (3 + sin phi))), +5.7% at phi = 19.8 deg;
- standing: fitted acceleration over the last half of the run within 0.02 m/s^2 (10% of the exact
  acceleration 1 deg above theta_c, 0.18-0.19 m/s^2) and |v| < 5 mm/s at the end.

The one known failure: phi = 30 deg from the elastic at-rest state K0 = nu / (1 - nu) (the
column's state behind its gate), 1 deg below theta_c, creeps (friction 0.455 against
3 alpha_phi = 0.480) because of the wall's shear lag above; with the increment added to the
wall's shear stress (diagnostic in the doc) it stands. Marked xfail(strict): a fix makes it pass
and then the mark must go.
"""
import math

import numba
import pytest

from sph.materials import DruckerPrager
from sph.soil_params import SoilParams
from verification.cases.infinite_slope import critical_angle, flow_friction, run_infinite_slope


@pytest.fixture(autouse=True)
def one_thread():
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


_cache = {}


def _run(theta, **kw):
    key = (round(theta, 6),) + tuple(sorted(kw.items()))
    if key not in _cache:
        _cache[key] = run_infinite_slope(theta, **kw)
    return _cache[key]


def test_flow_friction_is_the_cone_in_steady_simple_shear():
    """3 alpha_phi from the material's own constants; the steady-flow state (equal normal
    stresses, tau = 3 alpha_phi sigma) lies on the cone, a larger tau outside it."""
    sp = SoilParams(E=0.84e6, nu=0.3)
    for phi, mu in ((19.8, 0.33244), (30.0, 0.48038)):
        mat = DruckerPrager.from_params(sp, c=0.0, phi=phi)
        assert flow_friction(phi) == pytest.approx(3.0 * mat.alpha_phi, rel=1e-14)
        assert flow_friction(phi) == pytest.approx(mu, abs=1e-5)
        assert flow_friction(phi) < math.tan(math.radians(phi))
        sig = 1000.0
        on = [-sig, -sig, flow_friction(phi) * sig, -sig]
        out = [-sig, -sig, 1.01 * flow_friction(phi) * sig, -sig]
        assert abs(mat.yield_function(on)) < 1e-9 * sig
        assert mat.yield_function(out) > 0.0
    assert critical_angle(19.8) == pytest.approx(18.389, abs=1e-3)
    assert critical_angle(30.0) == pytest.approx(25.659, abs=1e-3)


STAND_CASES = [(19.8, "isotropic"), (19.8, "k0"), (30.0, "isotropic"),
               pytest.param(30.0, "k0", marks=pytest.mark.xfail(
                   strict=True, reason="rough wall's shear stress lags under tilted gravity (docs/sph_plasticity.md)"))]


@pytest.mark.parametrize("phi,init", STAND_CASES)
def test_slope_stands_one_degree_below_critical(phi, init):
    r = _run(critical_angle(phi) - 1.0, phi=phi, init=init, t_end=0.5, fit_from=0.25)
    assert abs(r.accel) < 0.02, r
    assert abs(r.v_end) < 0.005, r


@pytest.mark.parametrize("phi,init", [(19.8, "isotropic"), (19.8, "k0"), (30.0, "isotropic"), (30.0, "k0")])
def test_slope_flows_one_degree_above_critical(phi, init):
    r = _run(critical_angle(phi) + 1.0, phi=phi, init=init)
    assert r.accel_exact > 0.17
    assert r.accel > 0.5 * r.accel_exact, r
    assert r.v_end > 0.5 * r.accel_exact * 0.3, r
    # the friction it mobilises: not below the cone by more than the wall's first-order lag
    assert r.effective_friction > 0.95 * r.flow_friction, r


@pytest.mark.parametrize("phi,theta,correction", [(19.8, 25.0, "none"), (30.0, 30.0, "none"),
                                                  (19.8, 25.0, "both")])
def test_flowing_layer_carries_the_cone_friction(phi, theta, correction):
    r = _run(theta, phi=phi, correction=correction)
    mu = r.flow_friction
    assert 0.95 * mu < r.effective_friction < 1.08 * mu, r
    assert abs(r.interior_ratio / mu - 1.0) < 0.03, r
    assert abs(r.interior_szz_dev) < 0.05, r
    assert abs(r.interior_sxx_syy) < 0.15, r


@pytest.mark.parametrize("resolution", [10, 2, pytest.param(1, marks=pytest.mark.xfail(
    strict=True, reason="a one-row layer mobilises 0.26 (-21%): the rough wall copies the shear stress "
                        "while its normal stress grows into the wall (docs/sph_plasticity.md)"))])
def test_layer_sliding_on_the_rough_floor_decelerates_at_the_cone_friction(resolution):
    """Vertical gravity, horizontal floor (the column collapse's floor): a layer H = 0.1 m (H/10)
    or two particle rows thick, started at 0.5 m/s, decelerates at g 3 alpha_phi. A single row
    (the collapse deposit's tail) does not: known wall defect, strict xfail."""
    r = _run(0.0, resolution=resolution, H=0.01 * resolution, v0=0.5, t_end=0.12, fit_from=0.02)
    mu = r.flow_friction
    assert r.accel_exact == pytest.approx(-9.81 * mu)
    assert 0.97 * mu < -r.accel / 9.81 < 1.08 * mu, r


@pytest.mark.parametrize("kw,name", [({"theta_deg": 70.0}, "theta_deg"), ({"theta_deg": 10.0, "init": "k1"}, "init"),
                                     ({"theta_deg": 10.0, "resolution": 0}, "resolution"),
                                     ({"theta_deg": 10.0, "v0": -1.0}, "v0"),
                                     ({"theta_deg": 10.0, "fit_from": 0.5, "t_end": 0.3}, "fit_from")])
def test_bad_input_is_refused_by_name(kw, name):
    with pytest.raises(ValueError, match=name):
        run_infinite_slope(**kw)


def test_layer_spreading_on_a_smooth_floor_follows_the_active_state():
    """Extension (the column collapse's kinematics): a layer 6 H long released against a smooth
    wall on a smooth floor spreads as Savage & Hutter's shallow dam break with K = K_a
    (verification/cases/spreading_layer.py). Fitted K / K_a measured 0.93-0.95 (phi 30, H/10;
    0.85-0.91 at H/20, 0.84-0.91 corrected): the shallow theory neglects the vertical
    accelerations that slow a deep release, so K below K_a is the approximation's; K above K_a by
    more than 5% would be a skeleton weaker in extension than the cone's active state. A fluid
    (K = 1) and the elastic at-rest state (K0 = 0.43, +22%) are outside [0.8, 1.05] K_a."""
    from verification.cases.spreading_layer import active_coefficient, run_spreading
    r = run_spreading(phi=30.0, resolution=10, times=(0.35, 0.5))
    assert r.K_a == pytest.approx(active_coefficient(30.0))
    assert r.K_a == pytest.approx(0.35100, abs=1e-5)
    for k in r.K_fit:
        assert 0.8 * r.K_a < k < 1.05 * r.K_a, r
