"""Cell-linked-list neighbour search (Hockney & Eastwood 1988; Monaghan 1992), 2D and 3D.

Cells have half the size of the list radius (kernel support 2h plus a Verlet skin), so every
neighbour of a particle lies within two cells of its own: the search is O(N).
The result is a compressed neighbour list (CSR): the neighbours of particle i are
``index[start[i]:start[i + 1]]``, in a fixed order (cells scanned in a fixed order, particles
within a cell in index order), so every sum over neighbours is deterministic. Pairs of two
particles of a skipped kind (walls) are not listed, and cells holding only such particles are
not even visited from a particle of that kind.

Periodic axes use the minimum-image convention (``sph.vec.pair_vector``); such an axis needs at least
three cells so that no cell is visited twice.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .vec import pair_vector

# Cells of radius / REACH: a particle scans (2 REACH + 1)^d cells. REACH = 2 scans a volume of
# (2.5 r)^3 instead of (3 r)^3 in 3D (42% fewer candidate pairs), for more, smaller cells.
REACH = 2


@njit(cache=True)
def cell_keys(x, lo, cell, ncell):
    """Linear cell index of every particle (x fastest); clamps to the grid."""
    n, dim = x.shape
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        key = 0
        stride = 1
        for a in range(dim):
            c = int(np.floor((x[i, a] - lo[a]) / cell[a]))
            if c < 0:
                c = 0
            elif c >= ncell[a]:
                c = ncell[a] - 1
            key += c * stride
            stride *= ncell[a]
        keys[i] = key
    return keys


@njit(cache=True)
def _cell_lists(keys, ncells):
    """Counting sort of particles by cell: (cell_start, cell_particles)."""
    counts = np.zeros(ncells + 1, dtype=np.int64)
    for k in keys:
        counts[k + 1] += 1
    for c in range(ncells):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(keys.shape[0], dtype=np.int64)
    for i in range(keys.shape[0]):
        k = keys[i]
        order[fill[k]] = i
        fill[k] += 1
    return counts, order


@njit(cache=True, inline="always")
def _wrap_cell(c, n, periodic):
    """Cell index along one axis, wrapped on a periodic axis; -1 if off the grid."""
    if c < 0 or c >= n:
        if periodic:
            return c % n
        return -1
    return c


@njit(cache=True)
def _scan(i, x, keys, cell_start, cell_particles, cell_useful, ncell, radius2, box, periodic, kind, skip_kind,
          out, write, room):
    """Visit the (2 reach + 1)^d cells around particle i; count its neighbours, and store them
    at out[write:] (write >= 0) while fewer than ``room`` have been found."""
    dim = x.shape[1]
    reach = REACH
    span = 2 * reach + 1
    key = keys[i]
    cx = key % ncell[0]
    cy = (key // ncell[0]) % ncell[1]
    cz = key // (ncell[0] * ncell[1]) if dim == 3 else 0
    nz = span if dim == 3 else 1
    skip_self_kind = kind[i] == skip_kind
    count = 0
    for oz in range(nz):
        if dim == 3:
            kz = _wrap_cell(cz + oz - reach, ncell[2], periodic[2])
            if kz < 0:
                continue
        else:
            kz = 0
        for oy in range(span):
            ky = _wrap_cell(cy + oy - reach, ncell[1], periodic[1])
            if ky < 0:
                continue
            for ox in range(span):
                kx = _wrap_cell(cx + ox - reach, ncell[0], periodic[0])
                if kx < 0:
                    continue
                c = kx + ncell[0] * (ky + ncell[1] * kz)
                if skip_self_kind and not cell_useful[c]:
                    continue
                for p in range(cell_start[c], cell_start[c + 1]):
                    j = cell_particles[p]
                    if j == i:
                        continue
                    if skip_self_kind and kind[j] == skip_kind:
                        continue
                    dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
                    if r2 < radius2:
                        if write >= 0 and count < room:
                            out[write + count] = j
                        count += 1
    return count


@njit(parallel=True, cache=True)
def build_neighbour_list(x, lo, cell, ncell, radius, box, periodic, kind, skip_kind, capacity=0):
    """CSR neighbour list of all pairs closer than ``radius`` (self excluded).

    Pairs of two particles of ``kind == skip_kind`` are left out (wall-wall pairs carry no
    physics); pass skip_kind = -1 to keep every pair. With ``capacity`` > 0 the search runs once
    into a buffer of ``capacity`` slots per particle (the count and the fill are the same scan,
    so this halves the cost); if any particle has more neighbours, it falls back to counting
    first. Returns (start, index, largest neighbour count).
    """
    n = x.shape[0]
    ncells = 1
    for a in range(ncell.shape[0]):
        ncells *= ncell[a]
    keys = cell_keys(x, lo, cell, ncell)
    cell_start, cell_particles = _cell_lists(keys, ncells)
    radius2 = radius * radius
    cell_useful = np.zeros(ncells, dtype=np.bool_)
    for i in range(n):
        if kind[i] != skip_kind:
            cell_useful[keys[i]] = True
    counts = np.empty(n, dtype=np.int64)
    dummy = np.empty(1, dtype=np.int64)
    if capacity > 0:
        buf = np.empty(n * capacity, dtype=np.int64)
        for i in prange(n):
            counts[i] = _scan(i, x, keys, cell_start, cell_particles, cell_useful, ncell, radius2, box, periodic,
                              kind, skip_kind, buf, i * capacity, capacity)
        largest = counts.max() if n > 0 else 0
        if largest <= capacity:
            start = np.empty(n + 1, dtype=np.int64)
            start[0] = 0
            for i in range(n):
                start[i + 1] = start[i] + counts[i]
            index = np.empty(start[n], dtype=np.int64)
            for i in prange(n):
                index[start[i]:start[i + 1]] = buf[i * capacity:i * capacity + counts[i]]
            return start, index, largest
    for i in prange(n):
        counts[i] = _scan(i, x, keys, cell_start, cell_particles, cell_useful, ncell, radius2, box, periodic,
                          kind, skip_kind, dummy, -1, 0)
    start = np.empty(n + 1, dtype=np.int64)
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    index = np.empty(start[n], dtype=np.int64)
    for i in prange(n):
        _scan(i, x, keys, cell_start, cell_particles, cell_useful, ncell, radius2, box, periodic,
              kind, skip_kind, index, start[i], start[i + 1] - start[i])
    largest = counts.max() if n > 0 else 0
    return start, index, largest


@njit(parallel=True, cache=True)
def half_list(start, index, kind, targets, neighbour_kinds, self_kind):
    """Each pair of the list once, for the rows of ``targets`` (issue 15's half list).

    Row i (a particle of ``targets``, all of kind ``self_kind``) keeps its neighbours j of
    ``neighbour_kinds`` that are not of ``self_kind`` (walls: the pair is in no other target
    row) and those of ``self_kind`` with j > i (the pair i-j, j > i, is in row i only, not in
    row j). The full list is symmetric (both directions are the same test of the same r^2), so
    every pair of two targets appears exactly once. Order within a row: the full list's. Returns
    (hstart, hindex) as CSR over all particles (rows of other particles empty), hindex as int32.
    """
    n = start.shape[0] - 1
    counts = np.zeros(n, dtype=np.int64)
    for t in prange(targets.shape[0]):
        i = targets[t]
        c = 0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            k = kind[j]
            if neighbour_kinds[k] and (k != self_kind or j > i):
                c += 1
        counts[i] = c
    hstart = np.empty(n + 1, dtype=np.int64)
    hstart[0] = 0
    for i in range(n):
        hstart[i + 1] = hstart[i] + counts[i]
    hindex = np.empty(hstart[n], dtype=np.int32)
    for t in prange(targets.shape[0]):
        i = targets[t]
        w = hstart[i]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            k = kind[j]
            if neighbour_kinds[k] and (k != self_kind or j > i):
                hindex[w] = j
                w += 1
    return hstart, hindex


@njit(cache=True)
def half_chunks(targets, hstart, hindex, kind, self_kind, nchunk):
    """Split the rows of a half list into ``nchunk`` contiguous chunks of about equal pair count,
    and lay out where each chunk puts its contributions to rows beyond its own.

    Chunk c owns the targets ``targets[tb[c]:tb[c + 1]]`` and the particle index range
    [own[c], own[c + 1]) (own[nchunk] = n). A pair i-j of the half list adds to row j > i: inside
    the chunk's own range it adds there, beyond it (j >= own[c + 1]) into the chunk's spill rows
    ``n + soff[c] + (j - own[c + 1])``, of which there are ``slen[c]``. Returns (tb, own, soff, slen).
    Each chunk is processed by one thread in row order and the spills are added afterwards in
    chunk order, so the sums are deterministic and do not depend on the number of threads.
    """
    n = hstart.shape[0] - 1
    nt = targets.shape[0]
    total = 0
    for t in range(nt):
        i = targets[t]
        total += hstart[i + 1] - hstart[i]
    tb = np.empty(nchunk + 1, dtype=np.int64)
    tb[0] = 0
    c = 1
    acc = 0
    for t in range(nt):
        if c >= nchunk:
            break
        while c < nchunk and acc * nchunk >= c * total:
            tb[c] = t
            c += 1
        i = targets[t]
        acc += hstart[i + 1] - hstart[i]
    while c < nchunk:
        tb[c] = nt
        c += 1
    tb[nchunk] = nt
    own = np.empty(nchunk + 1, dtype=np.int64)
    for c in range(nchunk):
        own[c] = targets[tb[c]] if tb[c] < nt else n
    own[nchunk] = n
    for c in range(nchunk - 1, 0, -1):    # empty chunks own nothing
        if own[c] > own[c + 1]:
            own[c] = own[c + 1]
    own[0] = 0
    slen = np.zeros(nchunk, dtype=np.int64)
    for c in range(nchunk):
        top = -1
        for t in range(tb[c], tb[c + 1]):
            i = targets[t]
            for q in range(hstart[i], hstart[i + 1]):
                j = hindex[q]
                if kind[j] == self_kind and j > top:
                    top = j
        if top >= own[c + 1]:
            slen[c] = top - own[c + 1] + 1
    soff = np.zeros(nchunk + 1, dtype=np.int64)
    for c in range(nchunk):
        soff[c + 1] = soff[c] + slen[c]
    return tb, own, soff, slen


def cell_sort_order(x, lo, cell, ncell):
    """Stable permutation that sorts particles by cell, so neighbours are close in memory."""
    keys = cell_keys(x, lo, cell, ncell)
    return np.argsort(keys, kind="stable")


def grid_for(lo, hi, radius, periodic):
    """Per-axis cell sizes (>= radius / REACH) and counts covering [lo, hi].

    A periodic axis is tiled exactly; it must hold at least 2 REACH + 1 cells, i.e. be at
    least about three list radii long.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    periodic = np.asarray(periodic, dtype=np.bool_)
    span = hi - lo
    size = radius / REACH
    nper = np.maximum(1, np.floor(span / size)).astype(np.int64)
    cell = np.where(periodic, span / nper, size).astype(np.float64)
    ncell = np.where(periodic, nper, np.ceil(span / size)).astype(np.int64)
    ncell = np.maximum(ncell, 1)
    if np.any(periodic & (ncell < 2 * REACH + 1)):
        raise ValueError("periodic axis too short: needs a length of at least 3 list radii "
                         f"(3 x {radius:g} m); got spans {span.tolist()}")
    return cell, ncell


def brute_force_neighbours(x, radius, box=None, periodic=None):
    """Reference O(N^2) search for tests: list of sorted neighbour arrays."""
    x = np.asarray(x, dtype=np.float64)
    d = x[:, None, :] - x[None, :, :]
    if periodic is not None:
        box = np.asarray(box, dtype=np.float64)
        per = np.asarray(periodic, dtype=bool)
        d[..., per] -= box[per] * np.floor(d[..., per] / box[per] + 0.5)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    np.fill_diagonal(r2, np.inf)
    return [np.flatnonzero(row < radius * radius) for row in r2]
