"""Plane Poiseuille flow (Morris et al. 1997): steady profile within 2% of u_max.

dx = L/20; the steady profile differs from the parabola by the kernel's O(h^2) smoothing and
the wall extrapolation (about 0.6% here), so 2% of u_max is a test that a wrong viscous
factor, slip at the wall or a growing even/odd mode would fail.
"""
import pytest

from verification.cases.poiseuille import run_poiseuille


@pytest.mark.parametrize("correction", ["none", "both"])
def test_poiseuille_profile(correction):
    r = run_poiseuille(resolution=20, correction=correction, t_end=1.5)
    assert r.max_rel_err < 0.02, r
