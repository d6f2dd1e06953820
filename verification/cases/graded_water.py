"""Water laid out graded normal to a soil face (issue 12; docs/sph_seepage.md, "Water graded normal
to the soil faces"): every water particle has the mass n_s rho_w dx^2, so where the sampled porosity
is n its spacing is sqrt(n_s / n) dx in both directions, and the water's volumes tile the
free-water / soil transition (volume sum 1) where two fixed lattices (dx in the soil, sqrt(n_s) dx
outside) leave gaps and overlaps. Used by the rectangular dam (``seepage_sph``, ``graded=True``),
the standing bed and the dike's river (``dike_seepage_setup``). SI units.
"""
from __future__ import annotations

import math

import numpy as np


def graded_water_rows(soil, dx, porosity, y_top, face_sum=1.0, h_factor=1.3):
    """Heights and porosities of water rows graded with the sampler's porosity across a horizontal
    soil surface: from the soil's lowest row upwards, each row's spacing sqrt(n_s / n) dx with n the
    sampled porosity (``InterfacePorosity``'s c = S_soil / face_sum, the soil continued below its
    base as the walls complete it) midway to the next row, so that a particle's volume
    m / (n rho_w) (m = n_s rho_w dx^2) tiles the row it sits in; up to the last whole row below
    ``y_top``. Returns [(y, n), ...]."""
    from sph.kernels import kernel
    h = h_factor * dx
    lo = soil[:, 1].min()
    bottom = soil[np.abs(soil[:, 1] - lo) < 1e-9]
    ext = np.vstack([soil] + [bottom - [0.0, k * dx] for k in range(1, 5)])
    xm = 0.5 * (soil[:, 0].min() + soil[:, 0].max())
    xs = xm + np.linspace(-0.5, 0.5, 21) * dx

    def n_at(y):
        S = np.mean([np.sum(dx * dx * kernel(np.hypot(ext[:, 0] - x, ext[:, 1] - y), h, 2)) for x in xs])
        return 1.0 - min(S / face_sum, 1.0) * (1.0 - porosity)

    rows, y = [], lo
    while True:
        n = n_at(y)
        rows.append((y, n))
        d = math.sqrt(porosity / n) * dx
        for _ in range(5):
            d = math.sqrt(porosity / n_at(y + 0.5 * d)) * dx
        if y + d + 0.5 * math.sqrt(porosity / n_at(y + d)) * dx > y_top:
            return rows
        y += d


# ----------------------------------------------------------------------------- water graded normal to a soil face
def face_porosity_profile(dx, porosity, face_sum=1.0, h_factor=1.3):
    """n(d): the porosity ``InterfacePorosity`` samples at signed distance d (m, positive into the
    free water) from a plane face of a square soil lattice of spacing dx (rows at d = -(j + 1/2) dx,
    the soil continued as far as the kernel reaches: walls complete a truncated support),
    averaged along the face: n = 1 - min(S / face_sum, 1) (1 - n_s), S the lattice's kernel sum
    of volumes dx^2 (eq. 1). Returns a vectorised callable (a table on a 1e-3 dx grid)."""
    from sph.kernels import kernel
    h = h_factor * dx
    rows = -(np.arange(int(math.ceil(2 * h / dx)) + 2) + 0.5) * dx
    cols = (np.arange(-int(math.ceil(2 * h / dx)) - 2, int(math.ceil(2 * h / dx)) + 3)) * dx
    offs = np.linspace(-0.5, 0.5, 21)[:-1] * dx
    d_tab = np.arange(-2 * h - dx, 2 * h + dx, 1e-3 * dx)
    X, Y = np.meshgrid(cols, rows)
    S = np.zeros_like(d_tab)
    for o in offs:
        r = np.hypot((X.ravel() - o)[None, :], d_tab[:, None] - Y.ravel()[None, :])
        S += dx * dx * kernel(r, h, 2).sum(axis=1)
    S /= len(offs)
    n_tab = 1.0 - np.minimum(S / face_sum, 1.0) * (1.0 - porosity)

    def n_of_d(d):
        return np.interp(d, d_tab, n_tab, left=porosity, right=1.0)
    return n_of_d


def graded_layers(n_of_d, dx, porosity, d_start, d_end):
    """Layers parallel to a soil face graded with the sampled porosity n(d) (``face_porosity_profile``):
    from d_start upwards, each layer's distance to the next a = sqrt(n_s / n) dx with n taken midway
    (fixed point), so that a particle of volume m / (n rho_w) (m = n_s rho_w dx^2) on a layer with
    the along-layer spacing sqrt(n_s / n(d_k)) dx tiles its strip; up to the last layer whose strip
    ends below d_end. The 1D construction of ``graded_water_rows``, for any face. Returns [(d, n), ...]."""
    out, d = [], float(d_start)
    while True:
        n = float(n_of_d(d))
        out.append((d, n))
        a = math.sqrt(porosity / n) * dx
        for _ in range(5):
            a = math.sqrt(porosity / float(n_of_d(d + 0.5 * a))) * dx
        a_next = math.sqrt(porosity / float(n_of_d(d + a))) * dx
        if d + a + 0.5 * a_next > d_end + 1e-12:
            return out
        d += a


def offset_points(vertices, d, spacing, side=1.0):
    """Points every ``spacing`` (the first spacing/2 from the start) along the curve at distance |d|
    from the open polyline ``vertices`` on the side ``sign(side d)`` (+: left of the direction of
    travel): offset segments, trimmed at their intersection on the inside of a turn, joined by an arc
    of radius |d| around the vertex on the outside (the curve of points at distance |d|)."""
    v = np.asarray(vertices, float)
    off = side * d
    pieces = []
    segs = []
    for a, b in zip(v[:-1], v[1:]):
        u = (b - a) / np.linalg.norm(b - a)
        nl = np.array([-u[1], u[0]])
        segs.append((a + off * nl, b + off * nl, u, nl))
    cur = segs[0][0]
    for k, (a, b, u, nl) in enumerate(segs):
        end = b
        if k + 1 < len(segs):
            a2, b2, u2, nl2 = segs[k + 1]
            turn = u[0] * u2[1] - u[1] * u2[0]
            if turn * off > 0:          # inside of the turn: the offset lines intersect
                A = np.column_stack([u, -u2])
                t = np.linalg.solve(A, a2 - a)
                end = a + t[0] * u
                pieces.append(np.vstack([cur, end]))
                cur = end
                segs[k + 1] = (end, b2, u2, nl2)
                continue
            pieces.append(np.vstack([cur, end]))
            # outside: an arc around the vertex from this normal to the next
            c = v[k + 1]
            a0 = math.atan2(off * nl[1], off * nl[0])
            a1 = math.atan2(off * nl2[1], off * nl2[0])
            da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
            ang = a0 + da * np.linspace(0, 1, 33)
            pieces.append(c + abs(off) * np.column_stack([np.cos(ang), np.sin(ang)]))
            cur = a2
            continue
        pieces.append(np.vstack([cur, end]))
    curve = np.vstack(pieces)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))]
    at = (np.arange(int(math.floor(s[-1] / spacing))) + 0.5) * spacing
    return np.column_stack([np.interp(at, s, curve[:, 0]), np.interp(at, s, curve[:, 1])])


def graded_water(vertices, dx, porosity, d_start, d_end, face_sum=1.0, side=1.0, h_factor=1.3):
    """Water points on layers graded normal to the soil face ``vertices`` (open polyline; the water on
    its ``side``, +1 left of the direction of travel), from the signed distance d_start (< 0, in the
    soil) to d_end, each layer's points at the spacing sqrt(n_s / n(d)) dx along it
    (``graded_layers``, ``offset_points``). Returns (points, d of each point)."""
    n_of_d = face_porosity_profile(dx, porosity, face_sum, h_factor)
    pts, ds = [], []
    for d, n in graded_layers(n_of_d, dx, porosity, d_start, d_end):
        p = offset_points(vertices, d, math.sqrt(porosity / n) * dx, side)
        pts.append(p)
        ds.append(np.full(len(p), d))
    return np.vstack(pts), np.concatenate(ds)
