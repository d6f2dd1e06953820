"""Checkpoint and resume: N steps straight equal N/2 + resume + N/2, bit for bit."""
import math

import numpy as np

from sph.config import SPHConfig
from sph.simulation import Simulation
from verification.cases.tank import hydrostatic_tank


def _sim(correction="both"):
    H, dx = 0.5, 0.5 / 16
    c0 = 10 * math.sqrt(2 * 9.81 * H)
    P, lo, hi = hydrostatic_tank(2, 0.5, H, dx, 1000.0, c0)
    # A sloshing start (non-hydrostatic free surface) so particles move and the list is rebuilt.
    P.v[P.kind == 0, 0] = 0.6 * np.sin(np.pi * P.x[P.kind == 0, 1] / H)
    cfg = SPHConfig(dim=2, dx=dx, dt=0.2 * 1.3 * dx / c0, domain_lo=lo, domain_hi=hi, c0=c0,
                    correction=correction, density_reinit_every=7)
    return Simulation(P, cfg, log=lambda *_: None)


def test_resume_is_bit_identical(tmp_path):
    n = 200
    a = _sim()
    a.run(n)
    b = _sim()
    b.run(n // 2)
    ck = tmp_path / "run.ckpt.npz"
    b.save_checkpoint(ck)
    c = Simulation.from_checkpoint(ck, log=lambda *_: None)
    c.run(n - n // 2)
    assert c.step_count == a.step_count and c.t == a.t
    assert a.stats["rebuilds"] > 2  # the neighbour list was rebuilt during the run
    for name in ("x", "v", "rho", "ids"):
        np.testing.assert_array_equal(getattr(c.particles, name), getattr(a.particles, name))


def test_same_input_same_numbers():
    a = _sim("none")
    b = _sim("none")
    a.run(40)
    b.run(40)
    np.testing.assert_array_equal(a.particles.x, b.particles.x)
