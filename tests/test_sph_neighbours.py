"""Cell-linked-list search equals brute force (2D, 3D, periodic, particles on cell edges)."""
import numpy as np
import pytest

from sph.neighbours import brute_force_neighbours, build_neighbour_list, grid_for


def _compare(x, lo, hi, radius, periodic):
    periodic = np.asarray(periodic, dtype=np.bool_)
    cell, ncell = grid_for(lo, hi, radius, periodic)
    box = np.asarray(hi, float) - np.asarray(lo, float)
    start, index, _ = build_neighbour_list(x, np.asarray(lo, float), cell, ncell, radius, box, periodic,
                                        np.zeros(len(x), dtype=np.int8), -1)
    ref = brute_force_neighbours(x, radius, box, periodic)
    for i in range(len(x)):
        np.testing.assert_array_equal(np.sort(index[start[i]:start[i + 1]]), ref[i])


@pytest.mark.parametrize("dim", [2, 3])
def test_random_cloud_matches_brute_force(dim):
    rng = np.random.default_rng(dim)
    lo, hi = np.zeros(dim), np.ones(dim)
    x = rng.uniform(0, 1, size=(600, dim))
    _compare(x, lo, hi, 0.13, [False] * dim)


@pytest.mark.parametrize("dim", [2, 3])
def test_particles_on_cell_edges(dim):
    # Radius 0.1 gives cell edges at multiples of 0.1; a lattice of 0.05 puts particles on
    # every edge and pairs at exactly the radius (excluded: strict r < radius).
    lo, hi = np.zeros(dim), np.ones(dim)
    axes = [np.arange(0, 1.0 + 1e-12, 0.05)] * dim
    x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    if dim == 3:
        x = x[::3]
    _compare(x, lo, hi, 0.1, [False] * dim)


@pytest.mark.parametrize("dim", [2, 3])
def test_periodic_axes(dim):
    rng = np.random.default_rng(10 + dim)
    lo, hi = np.zeros(dim), np.ones(dim)
    x = rng.uniform(0, 1, size=(500, dim))
    periodic = [True] + [False] * (dim - 1)
    _compare(x, lo, hi, 0.15, periodic)


def test_short_periodic_axis_is_rejected():
    with pytest.raises(ValueError, match="periodic axis too short"):
        grid_for([0, 0], [0.2, 1], 0.1, np.array([True, False]))


def test_wall_wall_pairs_are_skipped():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, size=(400, 2))
    kind = np.where(x[:, 0] < 0.5, 2, 0).astype(np.int8)
    per = np.zeros(2, dtype=np.bool_)
    cell, ncell = grid_for([0, 0], [1, 1], 0.1, per)
    start, index, _ = build_neighbour_list(x, np.zeros(2), cell, ncell, 0.1, np.ones(2), per, kind, 2)
    ref = brute_force_neighbours(x, 0.1)
    for i in range(len(x)):
        expect = ref[i] if kind[i] != 2 else ref[i][kind[ref[i]] != 2]
        np.testing.assert_array_equal(np.sort(index[start[i]:start[i + 1]]), expect)


@pytest.mark.parametrize("capacity", [4, 200])
def test_single_pass_build_equals_two_pass(capacity):
    # capacity 4 overflows (falls back to counting), 200 fits: both give the same list.
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 1, size=(500, 3))
    per = np.zeros(3, dtype=np.bool_)
    kind = np.zeros(500, dtype=np.int8)
    cell, ncell = grid_for(np.zeros(3), np.ones(3), 0.15, per)
    a = build_neighbour_list(x, np.zeros(3), cell, ncell, 0.15, np.ones(3), per, kind, -1, 0)
    b = build_neighbour_list(x, np.zeros(3), cell, ncell, 0.15, np.ones(3), per, kind, -1, capacity)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2] > 4


def test_half_list_holds_each_pair_of_targets_once_and_its_chunks_cover_every_row():
    """neighbours.half_list against the full list: every pair of two targets once (in the row of
    the lower index), every other neighbour of a kept kind in the target's row, nothing else; and
    half_chunks: contiguous chunks of the targets, the spill rows reaching every row a chunk adds to."""
    from sph.neighbours import half_chunks, half_list
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, size=(900, 3))
    kind = rng.choice(np.array([0, 1, 2], dtype=np.int8), size=900, p=[0.6, 0.1, 0.3])
    lo, hi, radius = np.zeros(3), np.ones(3), 0.15
    per = np.zeros(3, dtype=np.bool_)
    cell, ncell = grid_for(lo, hi, radius, per)
    start, index, _ = build_neighbour_list(x, lo, cell, ncell, radius, hi - lo, per, np.zeros(900, np.int8), -1)
    seen = np.array([True, False, True])            # kinds 0 and 2 (water and wall) are summed over
    targets = np.flatnonzero(kind == 0)
    hstart, hindex = half_list(start, index, kind, targets, seen, np.int8(0))
    assert hindex.dtype == np.int32
    pairs = set()
    for i in range(900):
        row = hindex[hstart[i]:hstart[i + 1]].tolist()
        if kind[i] != 0:
            assert row == []
            continue
        full = index[start[i]:start[i + 1]].tolist()
        assert row == [j for j in full if (kind[j] == 2) or (kind[j] == 0 and j > i)]   # list order kept
        pairs |= {(i, j) for j in row if kind[j] == 0}
    ww = {(i, j) for i in targets for j in index[start[i]:start[i + 1]] if kind[j] == 0}
    assert pairs == {(i, j) for (i, j) in ww if i < j} and 2 * len(pairs) == len(ww)
    for nchunk in (1, 3, 8):
        tb, own, soff, slen = half_chunks(targets, hstart, hindex, kind, np.int8(0), nchunk)
        assert tb[0] == 0 and tb[-1] == len(targets) and np.all(np.diff(tb) >= 0)
        assert own[0] == 0 and own[-1] == 900 and np.all(np.diff(own) >= 0)
        for c in range(nchunk):
            rows = targets[tb[c]:tb[c + 1]]
            assert np.all((rows >= own[c]) & (rows < own[c + 1]))
            js = [j for i in rows for j in hindex[hstart[i]:hstart[i + 1]] if kind[j] == 0]
            beyond = [j for j in js if j >= own[c + 1]]
            assert all(j - own[c + 1] < slen[c] for j in beyond)
        assert soff[-1] == slen.sum()
