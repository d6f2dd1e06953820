"""Values and gradients of finite-element fields at arbitrary points.

The element containing each point is found with matplotlib's trapezoid-map triangle finder
(points outside the mesh get NaN rather than an error), then the reference coordinates come
from the element mapping and the basis functions are evaluated there, as in
``skfem.CellBasis.probes`` but with gradients too.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix


def locate(mesh, x: np.ndarray) -> np.ndarray:
    """Element index of each point ``x`` (shape (2, N)); -1 outside the mesh."""
    import matplotlib.tri as mtri

    finder = getattr(mesh, "_sphfem_trifinder", None)
    if finder is None:
        tri = mtri.Triangulation(mesh.p[0], mesh.p[1], mesh.t.T)
        finder = tri.get_trifinder()
        object.__setattr__(mesh, "_sphfem_trifinder", finder)
    return np.asarray(finder(x[0], x[1]), dtype=np.int64)


def probe_matrices(basis, x: np.ndarray):
    """Sparse matrices V, Dx, Dy (N_points x N_dofs) of a scalar basis at points ``x``.

    ``V @ u`` gives the values, ``Dx @ u`` and ``Dy @ u`` the derivatives; rows of points
    outside the mesh are empty, flagged False in the returned mask.
    """
    x = np.atleast_2d(np.asarray(x, float))
    if x.shape[0] != 2:
        raise ValueError(f"points must have shape (2, N), got {x.shape}")
    cells = locate(basis.mesh, x)
    ok = cells >= 0
    idx = np.nonzero(ok)[0]
    c = cells[ok]
    shape = (x.shape[1], basis.N)
    if len(idx) == 0:
        empty = coo_matrix(shape).tocsr()
        return empty, empty, empty, ok
    X = basis.mapping.invF(x[:, ok][:, :, None], tind=c)
    vals, dxs, dys, cols = [], [], [], []
    for k in range(basis.Nbfun):
        phi = basis.elem.gbasis(basis.mapping, X, k, tind=c)[0]
        vals.append(np.asarray(phi)[:, 0])
        dxs.append(phi.grad[0][:, 0])
        dys.append(phi.grad[1][:, 0])
        cols.append(basis.element_dofs[k, c])
    rows = np.tile(idx, basis.Nbfun)
    cols = np.concatenate(cols)
    mats = [coo_matrix((np.concatenate(d), (rows, cols)), shape=shape).tocsr()
            for d in (vals, dxs, dys)]
    return mats[0], mats[1], mats[2], ok


def values_and_gradients(basis, u: np.ndarray, x: np.ndarray):
    """(value, d/dx, d/dy) of scalar field ``u`` at ``x``; NaN outside the mesh."""
    V, Dx, Dy, ok = probe_matrices(basis, x)
    out = [M @ u for M in (V, Dx, Dy)]
    for a in out:
        a[~ok] = np.nan
    return tuple(out)
