"""The normalized correction (eqs. 20, 21): linear consistency and Shepard exactness."""
import numpy as np
import pytest

from sph.correction import correction_matrices, shepard_interpolate, sph_gradient
from sph.neighbours import build_neighbour_list, grid_for
from sph.particles import lattice
from verification.cases.tank import box_walls


def _block_with_walls(dim, n=12, layers=3):
    """Water block with a free top and wall particles on the other sides (lattice dx = 1/n)."""
    dx = 1.0 / n
    hi = np.ones(dim)
    water = lattice(np.zeros(dim), hi, dx)
    walls, _ = box_walls(np.zeros(dim), hi, dx, layers, open_top=True)
    x = np.vstack([water, walls])
    kind = np.r_[np.zeros(len(water)), 2 * np.ones(len(walls))].astype(np.int8)
    return x, kind, dx


def _neighbours(x, h):
    lo = x.min(axis=0) - 1e-9
    hi = x.max(axis=0) + 1e-9
    per = np.zeros(x.shape[1], dtype=np.bool_)
    cell, ncell = grid_for(lo, hi, 2 * h, per)
    start, index, _ = build_neighbour_list(x, lo, cell, ncell, 2 * h, hi - lo, per, np.zeros(len(x), dtype=np.int8), -1)
    return start, index, hi - lo, per


@pytest.mark.parametrize("dim", [2, 3])
def test_corrected_gradient_of_linear_field_is_exact(dim):
    x, kind, dx = _block_with_walls(dim, n=12 if dim == 2 else 8)
    # Perturb the lattice so exactness is not a lattice symmetry.
    rng = np.random.default_rng(0)
    x = x + rng.uniform(-0.15 * dx, 0.15 * dx, size=x.shape)
    h = 1.3 * dx
    start, index, box, per = _neighbours(x, h)
    n = len(x)
    m = np.full(n, 1000.0 * dx ** dim)
    rho = np.full(n, 1000.0)
    grad = np.array([0.7, -1.3, 2.1][:dim])
    f = 3.0 + x @ grad
    L = np.zeros((n, dim, dim))
    regular = np.zeros(n, dtype=np.bool_)
    mask = np.array([True, True, True])
    correction_matrices(x, m, rho, kind, start, index, h, box, per, 0, mask, 1e-2, L, regular)
    water = kind == 0
    out = np.zeros((n, dim))
    sph_gradient(x, m / rho, f, start, index, h, box, per, L, True, out)
    err = np.abs(out - grad).max(axis=1)
    ok = water & regular
    assert ok.sum() == water.sum()  # every water particle, free surface included, is regular
    assert err[ok].max() < 1e-10
    # Uncorrected: sizeable error at the free surface (truncated support), small inside.
    sph_gradient(x, m / rho, f, start, index, h, box, per, L, False, out)
    err0 = np.abs(out - grad).max(axis=1)
    top = water & (x[:, -1] > 1.0 - dx)
    assert err0[top].mean() > 0.3 * np.abs(grad).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_shepard_interpolation_of_constant_is_exact(dim):
    x, kind, dx = _block_with_walls(dim, n=10 if dim == 2 else 7)
    rng = np.random.default_rng(1)
    x = x[rng.permutation(len(x))[: len(x) * 3 // 4]]  # holes and ragged edges
    h = 1.3 * dx
    start, index, box, per = _neighbours(x, h)
    vol = np.full(len(x), dx ** dim) * rng.uniform(0.8, 1.2, len(x))
    f = np.full(len(x), 4.2)
    out = np.zeros(len(x))
    shepard_interpolate(x, vol, f, start, index, h, box, per, True, out)
    assert np.abs(out - 4.2).max() < 1e-12 * 4.2
    shepard_interpolate(x, vol, f, start, index, h, box, per, False, out)
    assert np.abs(out - 4.2).max() > 0.1  # the plain sum is not exact at edges
