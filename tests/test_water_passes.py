"""The water passes of issue 15 against the separate passes they replace: the gather passes
(continuity keeps its pairs, momentum sums over them; ``physics.HALF_PAIRS = False``) bit for bit,
the half-list passes (each water pair once, the default) to round-off.

Reference: ``reference_water_rates`` below is the water evaluation as it was before issue 15,
built from the single-pass kernels ``water.continuity_and_velocity_gradient`` and
``water.water_momentum`` (each walks the whole Verlet list and recomputes r, W'(r)/r and the
per-pair ratios). Both runs start from the same particles and are compared with tolerance 0.0:
the optimisation only changes which pairs are visited (the skin pairs, which contribute exactly
zero, are not) and where per-particle ratios are divided, not the sums' order or arithmetic.
Cases: the 3D dam break of the benchmark (walls, no-slip, viscosity, corrected and uncorrected,
list rebuilds and the Shepard density filter within the run) and a 2D periodic channel (minimum
image) for every momentum correction mode with artificial viscosity on, inviscid.

One exception, measured and explained in docs/performance.md: with fast-math LLVM may associate
a sum or product differently when the loop around it changes (it reorders them by the critical
path of the machine code), and the viscous term of the new momentum loop does come out in another
order in some cases (the 2D channel and a 3D tank with mu > 0: last-bit differences of dv, 1e-15
relative; the dam break is unaffected). The viscous channel is therefore compared at a relative
1e-12 of the largest |dv| after 40 steps: round-off, far below any physical change (the
viscous force itself is ~1e-3 of |dv| there).
"""
import math

import numba
import numpy as np
import pytest

from sph import boundary, correction, eos, physics, water
from sph.config import SPHConfig
from sph.kinds import IS_WALL, WATER
from sph.simulation import Simulation
from verification.cases.dam_break_setup import dam_break_particles, make_config, time_step
from verification.cases.poiseuille import poiseuille_particles


def reference_water_rates(P, cfg, nl, ws, g, damping, stats):
    """physics.water_rates before issue 15 (the single passes, in the same order)."""
    start, index = nl.start, nl.index
    h, box, per = cfg.h, nl.box, nl.periodic
    _, use_gradient = correction.correction_flags(cfg.correction)
    eos.pressure_from_density(P.rho, P.rho0, cfg.p0, cfg.c0, P.kind, WATER, ws.p, ws.c)
    boundary.extrapolate_wall_water(P.x, P.v, P.rho, ws.p, P.kind, P.normal, start, index, h, box, per,
                                    boundary.WATER_WALLS, WATER, g, P.rho0, cfg.p0, P.slip,
                                    ws.p, P.rho, ws.v_ext, ws.c, cfg.c0, boundary.wall_model_code(cfg.wall_model))
    targets = nl.members(WATER)
    water.continuity_and_velocity_gradient(P.x, P.v, P.m, P.rho, P.kind, P.normal, targets, start, index, h, box,
                                           per, WATER, physics.WATER_AND_WALL, IS_WALL, use_gradient, cfg.eig_min,
                                           ws.L, ws.regular, ws.drho, False, ws.grad_v)
    if use_gradient:
        stats["fallbacks"] += physics.count_fallbacks(ws.regular, P.kind, WATER)
    water.water_momentum(P.x, P.v, ws.v_ext, P.m, P.rho, ws.p, P.kind, targets, start, index, h, box, per, WATER,
                         physics.WATER_AND_WALL, ws.L, physics.momentum_mode(cfg, use_gradient), ws.c, cfg.alpha,
                         cfg.beta, cfg.viscosity, ws.dv)
    physics.add_body_force(ws.dv, P.v, P.kind, WATER, g, damping)


reference_water_rates.fields = ()
reference_water_rates.describe = lambda: {"type": "water"}


def _run_pair(make, steps, half=False, threads=1):
    """Run the same case with the new and the reference water rates; return both simulations.
    ``half``: the new rates on the half list (physics.HALF_PAIRS), else the gather passes."""
    old, old_half = numba.get_num_threads(), physics.HALF_PAIRS
    numba.set_num_threads(threads)
    physics.HALF_PAIRS = half
    try:
        out = []
        for fn in (physics.water_rates, reference_water_rates):
            P, cfg = make()
            sim = Simulation(P, cfg, rate_functions=[fn], log=lambda *_: None)
            sim.run(steps)
            out.append(sim)
        return out
    finally:
        numba.set_num_threads(old)
        physics.HALF_PAIRS = old_half


def _assert_same(a, b):
    for name in ("x", "v", "rho"):
        np.testing.assert_array_equal(getattr(a.particles, name), getattr(b.particles, name), err_msg=name)
    np.testing.assert_array_equal(a.ws.dv, b.ws.dv)
    np.testing.assert_array_equal(a.ws.drho, b.ws.drho)
    np.testing.assert_array_equal(a.particles.ids, b.particles.ids)
    assert a.stats["fallbacks"] == b.stats["fallbacks"]
    assert a.stats["rebuilds"] == b.stats["rebuilds"]


@pytest.mark.parametrize("corr", ["both", "none"])
def test_dam_break_3d_bit_for_bit(corr):
    def make():
        P, lo, hi, periodic, info = dam_break_particles(n2=2, resolution=6, length=0.3)
        return P, make_config(info, lo, hi, periodic, corr, time_step(2, info["dx"], info["c0"]))

    new, ref = _run_pair(make, 400)
    assert new.stats["rebuilds"] >= 2          # the run crosses list rebuilds (cell sorts)
    assert np.abs(new.particles.v).max() > 0.2  # and the column has started to move
    _assert_same(new, ref)


def _channel(mode, mu):
    return _run_pair(_channel_case(mode, mu), 40)


def _channel_case(mode, mu):
    def make():
        dx = 1e-3 / 10
        P, width = poiseuille_particles(1e-3, dx, 12, 1000.0)
        rng = np.random.default_rng(3)
        w = P.kind == WATER
        P.v[w] = rng.normal(0.0, 0.01, size=(int(w.sum()), 2))     # approaching pairs: viscosity acts
        P.x[w] += rng.uniform(-0.05, 0.05, size=(int(w.sum()), 2)) * dx
        h = 1.3 * dx
        cfg = SPHConfig(dim=2, dx=dx, dt=0.05 * h / 1.0, domain_lo=(0.0, -4 * dx), domain_hi=(width, 1e-3 + 4 * dx),
                        periodic=(True, False), c0=1.0, rho_water=1000.0, viscosity=mu, gravity=(0.1, 0.0),
                        alpha=0.05, correction="both", momentum_correction=mode)
        return P, cfg

    return make


@pytest.mark.parametrize("mode", ["compatible", "symmetric", "particle", "off"])
def test_periodic_channel_2d_every_momentum_mode_bit_for_bit(mode):
    new, ref = _channel(mode, 0.0)
    assert math.isfinite(float(np.abs(new.ws.dv).max())) and np.abs(new.ws.dv).max() > 0
    _assert_same(new, ref)


def test_periodic_channel_2d_viscous_to_round_off():
    new, ref = _channel("compatible", 1e-3)
    scale = np.abs(ref.ws.dv).max()
    np.testing.assert_allclose(new.ws.dv, ref.ws.dv, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(new.particles.v, ref.particles.v, rtol=0, atol=1e-12 * np.abs(ref.particles.v).max())
    np.testing.assert_array_equal(new.particles.ids, ref.particles.ids)


# --- The half list (physics.HALF_PAIRS, the default): each water-water pair once -------------
#
# Row i's sums take their terms in another order (its own half row, then the pairs of earlier
# rows, then the chunks' spill rows), so each evaluation differs from the gather passes by
# round-off, about 1e-16 of the largest term (checked per evaluation below at 1e-13), and a run
# carries such a difference along like any last-bit perturbation of its state. Measured on the
# benchmark set-up (L/dx = 21): a random 1-ulp perturbation of the initial water densities gives,
# after 120 steps, max differences of x 2e-16, v 1.4e-13, rho 1.6e-15, p 3.5e-13 relative to the
# field's largest value; the half list against the gather passes, same 120 steps: 1.4e-16,
# 1.2e-13, 1.6e-15, 3.0e-13. So a change of the scheme (a missing or doubled pair, a wrong sign
# or mass) would show orders of magnitude above 1e-12 relative, and round-off stays below it.
HALF_RTOL = 1e-12


def _assert_round_off(a, b, rtol=HALF_RTOL):
    for name in ("x", "v", "rho"):
        ref = getattr(b.particles, name)
        np.testing.assert_allclose(getattr(a.particles, name), ref, rtol=0, atol=rtol * np.abs(ref).max(),
                                   err_msg=name)
    np.testing.assert_allclose(a.ws.p, b.ws.p, rtol=0, atol=rtol * np.abs(b.ws.p).max(), err_msg="p")
    np.testing.assert_array_equal(a.particles.ids, b.particles.ids)
    assert a.stats["fallbacks"] == b.stats["fallbacks"]
    assert a.stats["rebuilds"] == b.stats["rebuilds"]


def _dam(corr, resolution=6):
    def make():
        P, lo, hi, periodic, info = dam_break_particles(n2=2, resolution=resolution, length=0.3)
        return P, make_config(info, lo, hi, periodic, corr, time_step(2, info["dx"], info["c0"]))
    return make


@pytest.mark.parametrize("corr", ["both", "none"])
def test_dam_break_3d_half_list_to_round_off(corr):
    new, ref = _run_pair(_dam(corr), 400, half=True)
    assert new.stats["rebuilds"] >= 2 and np.abs(new.particles.v).max() > 0.2
    assert not np.array_equal(new.particles.v, ref.particles.v)   # the half list is what ran
    _assert_round_off(new, ref)


def test_one_evaluation_half_list_against_gather():
    """One force evaluation of a moving state (after 200 steps): dv, drho and L of the water rows
    within 1e-13 of their largest value (round-off of a sum of ~80 terms is ~1e-16)."""
    P, cfg = _dam("both", 8)()
    sim = Simulation(P, cfg, log=lambda *_: None)
    sim.run(200)
    out = []
    old = physics.HALF_PAIRS
    try:
        for half in (False, True):
            physics.HALF_PAIRS = half
            rho = sim.particles.rho.copy()
            sim.evaluate_rates(sim.t)
            sim.particles.rho[:] = rho                # the walls' extrapolated density, restored
            out.append((sim.ws.dv.copy(), sim.ws.drho.copy(), sim.ws.L.copy()))
    finally:
        physics.HALF_PAIRS = old
    w = sim.particles.kind == WATER
    for k, name in enumerate(("dv", "drho", "L")):
        a, b = out[1][k][w], out[0][k][w]
        assert np.abs(b).max() > 0
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.abs(b).max(), err_msg=name)


@pytest.mark.parametrize("mode", ["compatible", "symmetric", "off"])
def test_periodic_channel_2d_half_list_to_round_off(mode):
    """Minimum image, every antisymmetric momentum mode, viscous (the particle-wise mode gathers)."""
    make = _channel_case(mode, 1e-3)
    new, ref = _run_pair(make, 40, half=True)
    _assert_round_off(new, ref)


def test_half_list_same_numbers_on_one_and_two_threads():
    """The chunks fix the order of every sum: 1 and 2 threads give the same bits. make test runs
    numba on one thread (its pool cannot grow after start-up), so there the test reruns itself in a
    child process with NUMBA_NUM_THREADS=2."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        import os
        import subprocess
        import sys
        env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
        node = f"{__file__}::test_half_list_same_numbers_on_one_and_two_threads"
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", node], env=env,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-3000:] + r.stderr[-2000:]
        return
    runs = []
    for threads in (1, 2):
        new, _ = _run_pair(_dam("both"), 100, half=True, threads=threads)
        runs.append(new)
    _assert_same(runs[0], runs[1])
