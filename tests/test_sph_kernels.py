"""Cubic spline kernel (eq. 18): normalisation and gradient antisymmetry."""
import numpy as np
import pytest

from sph.kernels import kernel, kernel_gradient


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("h_factor", [2.0, 3.0])
def test_kernel_integrates_to_one_on_a_lattice(dim, h_factor):
    # The lattice sum is a quadrature of the integral of W; with h >= 2 dx it resolves the
    # C2 cubic spline well enough that its error is below 1e-4, so 1e-3 tests eq. (18)'s
    # normalisation a_d. (At the working ratio h = 1.3 dx the sum is 0.99995 in 2D and 0.9973
    # in 3D: a lattice effect, which is what the Shepard normalisation of eq. (20) removes.)
    dx = 0.1
    h = h_factor * dx
    k = np.arange(-int(np.ceil(2 * h / dx)) - 1, int(np.ceil(2 * h / dx)) + 2) * dx
    pts = np.stack([g.ravel() for g in np.meshgrid(*[k] * dim, indexing="ij")], axis=1)
    r = np.linalg.norm(pts, axis=1)
    total = kernel(r, h, dim).sum() * dx ** dim
    assert abs(total - 1.0) < 1e-3


@pytest.mark.parametrize("dim", [2, 3])
def test_kernel_gradient_is_antisymmetric_and_vanishes_outside(dim):
    rng = np.random.default_rng(1)
    h = 0.7
    xij = rng.uniform(-2 * h, 2 * h, size=(500, dim))
    g = kernel_gradient(xij, h)
    np.testing.assert_array_equal(kernel_gradient(-xij, h), -g)
    r = np.linalg.norm(xij, axis=1)
    assert np.all(g[r >= 2 * h] == 0.0)
    # Gradient points from j towards i with a negative slope (W decreases with r).
    inside = (r > 0) & (r < 2 * h)
    assert np.all(np.einsum("ij,ij->i", g[inside], xij[inside]) < 0)


def test_kernel_derivative_matches_finite_difference():
    h = 1.0
    for dim in (2, 3):
        for r in (0.3, 0.99, 1.01, 1.7):
            e = 1e-6
            fd = (kernel(r + e, h, dim) - kernel(r - e, h, dim)) / (2 * e)
            g = kernel_gradient(np.array([r] + [0.0] * (dim - 1)), h)[0]
            assert abs(fd - g) < 1e-7
