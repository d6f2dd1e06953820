"""Bad input raises a clear ValueError naming the parameter, before any stepping."""
import math

import numpy as np
import pytest

from sph.config import SPHConfig
from sph.simulation import Simulation
from verification.cases.tank import hydrostatic_tank

H, DX = 0.5, 0.5 / 10
C0 = 10 * math.sqrt(2 * 9.81 * H)


def _case(**cfg_changes):
    P, lo, hi = hydrostatic_tank(2, 0.5, H, DX, 1000.0, C0)
    kw = dict(dim=2, dx=DX, dt=0.2 * 1.3 * DX / C0, domain_lo=lo, domain_hi=hi, c0=C0)
    kw.update(cfg_changes)
    return P, kw


def test_negative_density():
    P, kw = _case()
    P.rho[3] = -1.0
    with pytest.raises(ValueError, match="'rho' must be finite and > 0"):
        Simulation(P, SPHConfig(**kw))


@pytest.mark.parametrize("bad", [0.0, -0.1])
def test_nonpositive_h(bad):
    P, kw = _case(h_factor=bad)
    with pytest.raises(ValueError, match="'h_factor'"):
        SPHConfig(**kw)
    _, kw = _case(dx=bad)
    with pytest.raises(ValueError, match="'dx'"):
        SPHConfig(**kw)


def test_dt_over_cfl():
    P, kw = _case()
    kw["dt"] = 10 * kw["dt"]
    with pytest.raises(ValueError, match="parameter 'dt' must be <= .* acoustic CFL limit"):
        Simulation(P, SPHConfig(**kw))


def test_particles_outside_domain():
    P, kw = _case()
    P.x[0] = [100.0, 0.0]
    with pytest.raises(ValueError, match="outside the domain"):
        Simulation(P, SPHConfig(**kw))


def test_unknown_correction_name():
    _, kw = _case(correction="normalised")
    with pytest.raises(ValueError, match="'correction' must be one of none, shepard, gradient, both"):
        SPHConfig(**kw)


def test_unstable_run_stops_with_step_and_reason():
    from sph.integrator import SimulationError
    P, kw = _case()
    sim = Simulation(P, SPHConfig(**kw))
    sim.run(2)
    sim.particles.v[sim.particles.kind == 0] = [0.0, 40.0]   # far beyond what c0 allows
    with pytest.raises(SimulationError, match="acoustic CFL limit .* at step 3"):
        sim.run(5)
    sim.particles.v[:] = np.nan
    with pytest.raises(SimulationError, match="NaN"):
        sim.run(1)
