"""The fused skeleton passes (sph/soil_passes.py, issue 15) give the same numbers, bit for bit, as
the pass-by-pass kernels they replace (``SoilRates.reference_call``: soil_velocity_gradient,
soil_momentum, coupling.pore_pressure_at_soil / other_layer_kernel_sum / darcy_drag,
correction.correction_matrices, total_stress, artificial_stress).

Tolerance 0.0 on the bit patterns (signed zeros included): the fused kernels are meant to do the
same floating-point operations in the same order; any re-association would show here.
States are disordered, with random velocities and stresses in compression and tension (so the
artificial stress, its pow and its compressive shortcut are all exercised), on columns with walls
and neighbour lists with a skin (pairs beyond the support are listed and skipped).

The default passes (``soil_passes.FAST_ARITHMETIC``: FMA contraction, reciprocal of h, and
``soil_passes.HALF_PAIRS``: pass 2 over the half list of the soil-soil pairs) are a round-off change
of the exact ones; the last tests bound them against the same reference.
"""
import math

import numpy as np
import pytest

from sph import physics, soil_passes
from sph.artificial_stress import artificial_stress, artificial_stress_row
from sph.config import SPHConfig
from sph.kernels import grad_factor, kernel_factor, w_value
from sph.particles import SOIL, WALL, WATER
from sph.simulation import Simulation
from sph.soil import SoilRates
from sph.soil_params import SoilParams
from sph.soil_passes import CUT_MARGIN
from verification.cases.columns import soil_column


class ReferenceSoilRates(SoilRates):
    """SoilRates evaluated pass by pass with the one-idea kernels."""

    def __call__(self, P, cfg, nl, ws, g, damping, stats):
        return self.reference_call(P, cfg, nl, ws, g, damping, stats)


@pytest.fixture(autouse=True)
def exact_passes(monkeypatch):
    """The bit-for-bit tests run the exact passes; the round-off variants (FAST_ARITHMETIC, the
    default) are tested at the end of this file against the same reference."""
    monkeypatch.setattr(soil_passes, "FAST_ARITHMETIC", False)
    monkeypatch.setattr(soil_passes, "HALF_PAIRS", False)


def _bits(a):
    a = np.ascontiguousarray(a)
    return a.view(np.uint64) if a.dtype == np.float64 else a


def assert_same_bits(a, b, what):
    assert a.shape == b.shape, what
    diff = np.flatnonzero(_bits(a).ravel() != _bits(b).ravel())
    assert diff.size == 0, f"{what}: {diff.size} entries differ, first {a.ravel()[diff[0]]!r} vs {b.ravel()[diff[0]]!r}"


def _column_sim(cls, saturated, correction, momentum="compatible", wall_model="adami", damping=0.0):
    sp = SoilParams(E=1e6, k=1e-3, art_eps=0.3)
    P, lo, hi = soil_column(0.1, 0.05, 0.01, sp, saturated=saturated)
    rng = np.random.default_rng(11)
    mov = P.kind != WALL
    P.v[mov] = rng.normal(scale=1e-3, size=(int(mov.sum()), 2))
    P.x[mov] += rng.uniform(-2e-3, 2e-3, size=(int(mov.sum()), 2))
    soil = P.kind == SOIL
    # mostly compressive, about a quarter with a principal stress in tension
    P.stress[soil] = rng.normal(scale=150.0, size=(int(soil.sum()), 4)) + np.array([-200.0, -200.0, 0.0, -200.0])
    rates = cls(sp)
    cfg0 = SPHConfig(dim=2, dx=0.01, dt=1.0, domain_lo=lo, domain_hi=hi, c0=50.0, correction=correction,
                     momentum_correction=momentum, wall_model=wall_model, gravity=(0.0, -9.81),
                     viscosity=1e-3 if saturated else 0.0, density_reinit_every=0 if saturated else 20)
    c = rates.wave_speed(cfg0, with_water=saturated)
    cfg = cfg0.replace(dt=0.1 * cfg0.h / c)
    fns = [physics.water_rates, rates] if saturated else [rates]
    sim = Simulation(P, cfg, rate_functions=fns, wave_speed=c, log=lambda *_: None)
    sim.damping = damping
    return sim, rates


def _evaluated(cls, saturated, correction, **kw):
    sim, rates = _column_sim(cls, saturated, correction, **kw)
    sim.neighbour_list()
    sim.evaluate_rates(0.0)
    return sim, rates


@pytest.mark.parametrize("saturated", [False, True])
@pytest.mark.parametrize("correction", ["none", "shepard", "gradient", "both"])
def test_one_evaluation_is_bit_identical_to_the_pass_by_pass_kernels(saturated, correction):
    a_sim, a = _evaluated(SoilRates, saturated, correction, damping=3.0)
    b_sim, b = _evaluated(ReferenceSoilRates, saturated, correction, damping=3.0)
    assert np.any(a.R != 0.0) and np.any(a.R == 0.0)          # both branches of the artificial stress
    if saturated:
        assert np.abs(a.drag).max() > 0
    for name in ("dv", "drho", "dstress", "L", "regular"):
        x = a_sim.ws.dv if name == "dv" else a_sim.ws.drho if name == "drho" else \
            a_sim.ws.dstress if name == "dstress" else getattr(a_sim.ws, name)
        y = b_sim.ws.dv if name == "dv" else b_sim.ws.drho if name == "drho" else \
            b_sim.ws.dstress if name == "dstress" else getattr(b_sim.ws, name)
        assert_same_bits(x, y, name)
    for name in ("sig", "pore_pressure", "drag", "R", "S", "v_ext", "grad_v", "nsoil"):
        assert_same_bits(getattr(a, name), getattr(b, name), name)
    assert a_sim.stats["fallbacks"] == b_sim.stats["fallbacks"]


@pytest.mark.parametrize("momentum", ["symmetric", "particle", "off"])
def test_other_momentum_forms_are_bit_identical(momentum):
    a_sim, _ = _evaluated(SoilRates, True, "both", momentum=momentum)
    b_sim, _ = _evaluated(ReferenceSoilRates, True, "both", momentum=momentum)
    assert_same_bits(a_sim.ws.dv, b_sim.ws.dv, "dv")
    assert_same_bits(a_sim.ws.dstress, b_sim.ws.dstress, "dstress")


@pytest.mark.parametrize("wall_model", ["paper", "shepard"])
def test_other_wall_models_are_bit_identical(wall_model):
    a_sim, _ = _evaluated(SoilRates, False, "both", wall_model=wall_model)
    b_sim, _ = _evaluated(ReferenceSoilRates, False, "both", wall_model=wall_model)
    assert_same_bits(a_sim.ws.dv, b_sim.ws.dv, "dv")


@pytest.mark.parametrize("saturated, correction", [(False, "both"), (True, "both"), (True, "none")])
def test_a_run_is_bit_identical(saturated, correction):
    """30 RK2 steps (60 evaluations, a list rebuild with cell sort on the way): same state."""
    a_sim, _ = _column_sim(SoilRates, saturated, correction, damping=5.0)
    b_sim, _ = _column_sim(ReferenceSoilRates, saturated, correction, damping=5.0)
    a_sim.run(30)
    b_sim.run(30)
    assert a_sim.stats["rebuilds"] >= 1
    for name in ("x", "v", "rho", "stress", "ids"):
        assert_same_bits(getattr(a_sim.particles, name), getattr(b_sim.particles, name), name)
    assert np.abs(a_sim.particles.x - a_sim.particles.x0).max() > 1e-7    # it did move


def test_artificial_stress_row_is_the_kernel_bit_for_bit():
    """The compressive shortcut of artificial_stress_row against the rotation formula of the kernel,
    on stresses in compression, tension, mixed, near zero and with signed zeros."""
    rng = np.random.default_rng(5)
    n = 20000
    sig = rng.normal(size=(n, 4)) * 10.0 ** rng.uniform(-3, 4, size=(n, 1))
    sig[: n // 2, :2] -= 3.0 * np.abs(sig[: n // 2, 2:3])          # many clearly compressive states
    sig[n // 4: n // 2, 2] *= 1e-9                                   # near-diagonal ones
    special = np.array([[0.0, 0.0, 0.0, 0.0], [-0.0, -0.0, -0.0, 0.0], [-1.0, -1.0, 0.0, 0.0],
                        [-1.0, -1.0, -0.0, 0.0], [-1.0, -2.0, 1e-300, 0.0], [-1.0, -2.0, -1e-300, 0.0],
                        [-1.0, 1e-20, 0.0, 0.0], [-1e-20, -1e-20, 1e-20, 0.0], [-2.0, -1.0, -0.0, 0.0]])
    sig = np.vstack([sig, special])
    rho = rng.uniform(1000.0, 2000.0, len(sig))
    R = np.zeros((len(sig), 3))
    artificial_stress(sig, rho, np.ones(len(sig), dtype=np.int8), np.int8(1), 0.3, R)
    row = np.array([artificial_stress_row(s[0], s[1], s[2], r, 0.3) for s, r in zip(sig, rho)])
    assert_same_bits(row, R, "R")
    shortcut = sum(1 for s in sig if 0.5 * (s[0] + s[1]) + math.hypot(0.5 * (s[0] - s[1]), s[2]) < 0)
    assert shortcut > n // 3
    assert np.any(np.signbit(R[:, 2]) & (R[:, 2] == 0.0))              # a negative zero was reproduced


def test_pairs_skipped_before_the_root_have_a_zero_kernel():
    """r^2 > (2h)^2 (1 + CUT_MARGIN) must give W = grad W = 0 exactly (else the skip changes sums)."""
    for h in (1.3e-2, 0.013 / 3, 1.0, 7.77e-5):
        ad = kernel_factor(h, 2)
        cut = 4.0 * h * h * (1.0 + CUT_MARGIN)
        for r2 in np.nextafter(cut, np.inf) * (1.0 + np.linspace(0.0, 1e-12, 50)):
            assert w_value(np.sqrt(r2), h, ad) == 0.0 and grad_factor(np.sqrt(r2), h, ad) == 0.0
        # and the cut is tight: a pair just inside the support is kept
        assert w_value(np.sqrt(4.0 * h * h * (1 - 1e-6)), h, ad) > 0.0


# The round-off variants (soil_passes.FAST_ARITHMETIC). Each fused multiply-add or reciprocal
# multiplication rounds once where the exact pass rounds twice: at most a few ulp per operation,
# ~1e-16 of the largest term, times the ~30 terms of a row's sum. Tolerance 1e-13 of each field's
# largest magnitude, for one evaluation and for a 30-step run (measured: <= 5.4e-16 and <= 3e-16,
# docs/performance.md): a margin of 200x for cancellation in the sums, while a wrong term, sign or
# pair would show at 1e-3 or more.
ROUND_OFF = 1e-13


def _close(a, b, what, tol=ROUND_OFF):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    scale = max(float(np.abs(b).max()), 1e-300)
    err = float(np.abs(a - b).max()) / scale
    assert err <= tol, f"{what}: max |difference| / max |value| = {err:.3g} > {tol:g}"
    return err


@pytest.mark.parametrize("saturated", [False, True])
@pytest.mark.parametrize("correction", ["none", "both"])
def test_fast_arithmetic_evaluation_is_the_reference_to_round_off(monkeypatch, saturated, correction):
    monkeypatch.setattr(soil_passes, "FAST_ARITHMETIC", True)
    a_sim, a = _evaluated(SoilRates, saturated, correction, damping=3.0)
    b_sim, b = _evaluated(ReferenceSoilRates, saturated, correction, damping=3.0)
    for name in ("dv", "drho", "dstress", "L"):
        _close(getattr(a_sim.ws, name), getattr(b_sim.ws, name), name)
    assert np.array_equal(a_sim.ws.regular, b_sim.ws.regular)
    for name in ("sig", "pore_pressure", "drag", "R", "S", "v_ext", "grad_v"):
        _close(getattr(a, name), getattr(b, name), name)
    assert a_sim.stats["fallbacks"] == b_sim.stats["fallbacks"]


@pytest.mark.parametrize("saturated, correction", [(False, "both"), (True, "both"), (True, "none")])
def test_fast_arithmetic_run_is_the_reference_to_round_off(monkeypatch, saturated, correction):
    monkeypatch.setattr(soil_passes, "FAST_ARITHMETIC", True)
    a_sim, _ = _column_sim(SoilRates, saturated, correction, damping=5.0)
    b_sim, _ = _column_sim(ReferenceSoilRates, saturated, correction, damping=5.0)
    a_sim.run(30)
    b_sim.run(30)
    assert np.array_equal(a_sim.particles.ids, b_sim.particles.ids)
    for name in ("v", "rho", "stress"):
        _close(getattr(a_sim.particles, name), getattr(b_sim.particles, name), name)
    # positions: relative to the motion, not to the coordinates (which would hide a wrong step)
    _close(a_sim.particles.x - a_sim.particles.x0, b_sim.particles.x - b_sim.particles.x0, "x - x0")


# The half list of pass 2 (soil_passes.HALF_PAIRS): each soil-soil pair is evaluated once and its
# exactly antisymmetric terms added to both rows, so a row's sum adds the same terms in another
# order (plus the FMA contraction of FAST_ARITHMETIC): round-off, the same bound ROUND_OFF.
@pytest.mark.parametrize("fast", [False, True])
@pytest.mark.parametrize("saturated", [False, True])
@pytest.mark.parametrize("correction", ["none", "both"])
def test_half_list_evaluation_is_the_reference_to_round_off(monkeypatch, fast, saturated, correction):
    monkeypatch.setattr(soil_passes, "FAST_ARITHMETIC", fast)
    monkeypatch.setattr(soil_passes, "HALF_PAIRS", True)
    a_sim, a = _evaluated(SoilRates, saturated, correction, damping=3.0)
    b_sim, b = _evaluated(ReferenceSoilRates, saturated, correction, damping=3.0)
    soil = a_sim.particles.kind == SOIL
    monkeypatch.setattr(soil_passes, "HALF_PAIRS", False)
    _, full = _evaluated(SoilRates, saturated, correction, damping=3.0)
    assert 0 < a.n_front[soil].sum() < 0.75 * full.n_front[soil].sum()    # it ran over a half list
    for name in ("dv", "drho", "dstress", "L"):
        _close(getattr(a_sim.ws, name), getattr(b_sim.ws, name), name)
    for name in ("drag", "grad_v"):
        _close(getattr(a, name), getattr(b, name), name)
    # pass 1's moments over the half list (skeleton_pass_1_half): L above, the fallback flags here
    assert np.array_equal(a_sim.ws.regular[soil], b_sim.ws.regular[soil])


@pytest.mark.parametrize("momentum", ["symmetric", "off", "particle"])
def test_half_list_other_momentum_forms(monkeypatch, momentum):
    """Symmetric and plain forms are antisymmetric (half list, round-off); the particle-wise form
    (L_i on both sides) is not and keeps the gather pass (bit for bit)."""
    monkeypatch.setattr(soil_passes, "HALF_PAIRS", True)
    a_sim, _ = _evaluated(SoilRates, True, "both", momentum=momentum)
    b_sim, _ = _evaluated(ReferenceSoilRates, True, "both", momentum=momentum)
    if momentum == "particle":
        assert_same_bits(a_sim.ws.dv, b_sim.ws.dv, "dv")
    else:
        _close(a_sim.ws.dv, b_sim.ws.dv, "dv")
    _close(a_sim.ws.dstress, b_sim.ws.dstress, "dstress")


@pytest.mark.parametrize("saturated, correction", [(False, "both"), (True, "both")])
def test_half_list_run_is_the_reference_to_round_off(monkeypatch, saturated, correction):
    """30 steps with a list rebuild (new chunks): the state to round-off."""
    monkeypatch.setattr(soil_passes, "FAST_ARITHMETIC", True)
    monkeypatch.setattr(soil_passes, "HALF_PAIRS", True)
    a_sim, _ = _column_sim(SoilRates, saturated, correction, damping=5.0)
    b_sim, _ = _column_sim(ReferenceSoilRates, saturated, correction, damping=5.0)
    a_sim.run(30)
    b_sim.run(30)
    assert a_sim.stats["rebuilds"] >= 1
    assert np.array_equal(a_sim.particles.ids, b_sim.particles.ids)
    for name in ("v", "rho", "stress"):
        _close(getattr(a_sim.particles, name), getattr(b_sim.particles, name), name)
    _close(a_sim.particles.x - a_sim.particles.x0, b_sim.particles.x - b_sim.particles.x0, "x - x0")


def test_half_list_sums_do_not_depend_on_the_thread_count(monkeypatch):
    """Fixed chunks: 1 thread and 2 threads give the same bits. make test pins numba to one thread
    (its pool cannot grow after start-up), so there the test reruns itself in a child process with
    NUMBA_NUM_THREADS=2."""
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        import os
        import subprocess
        import sys
        env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
        node = f"{__file__}::test_half_list_sums_do_not_depend_on_the_thread_count"
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", node], env=env,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-3000:] + r.stderr[-2000:]
        return
    monkeypatch.setattr(soil_passes, "HALF_PAIRS", True)
    out = []
    for nt in (1, 2):
        numba.set_num_threads(nt)
        try:
            s, _ = _evaluated(SoilRates, True, "both")
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        out.append((s.ws.dv.copy(), s.ws.drho.copy()))
    assert_same_bits(out[0][0], out[1][0], "dv")
    assert_same_bits(out[0][1], out[1][1], "drho")
