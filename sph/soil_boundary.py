"""Fixed boundary particles for the soil skeleton: fixed base (no-slip), roller sides (free-slip).

Wall particles do not move. Each force evaluation they take a stress and a velocity
extrapolated from the soil around them (Shepard-weighted), in the manner of Adami, Hu & Adams
(2012, JCP 231:7057) for the pressure of a fluid wall, carried over to the stress tensor:

    sigma_w = [ sum_s sigma_s W_ws - I (g - a_w) . sum_s rho_s r_ws W_ws ] / sum_s W_ws,
    r_ws = x_w - x_s,   a_w = 0 (fixed walls),

sigma_s being the skeleton's total stress of eq. (4) (tension positive). The body-force term
continues the geostatic gradient into the wall (it is applied to the normal components, xx, yy
and zz, as Adami's isotropic pressure increment): without it the wall stress lags by
rho g dx/2 and the bottom rows show an even/odd zig-zag (formulas.md, "Measured here").

Which wall is which is read from the wall normal (outward from the soil into the wall):

- base (no-slip, |n_up| >= |n_side|, corners included): velocity mirrored v_w = 2 v_wall - v~_s
  (Takeda et al. 1994; Morris et al. 1997), stress copied;
- sides (free-slip roller): the reflection Q = I - 2 n n of the soil's state,
  v_w = Q v~_s (normal velocity mirrored, tangential copied) and sigma_w = Q sigma~ Q (shear
  mirrored), so the wall carries normal load but no shear traction.

The extrapolated velocity enters the soil's strain rate and artificial viscosity.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import kernel_factor, w_value
from .neighbours import displacement


@njit(cache=True, inline="always")
def is_free_slip(normal, i, dim):
    """True for side walls (normal mostly horizontal), False for the base and corners."""
    up = abs(normal[i, dim - 1])
    side = 0.0
    for a in range(dim - 1):
        side = max(side, abs(normal[i, a]))
    return side > up + 1e-12


@njit(parallel=True, cache=True)
def extrapolate_wall_soil(x, v, rho, sig, kind, normal, start, index, h, box, periodic,
                          wall_kind, soil_kind, gravity, v_ext, nsoil_out):
    """Wall rows of ``sig`` (xx, yy, xy, zz) and ``v_ext`` from soil neighbours (2D).

    Non-wall particles get v_ext = v. A wall particle without soil neighbours gets zero stress
    and its own velocity. ``nsoil_out`` counts the soil neighbours of each wall particle.
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    for i in prange(n):
        if kind[i] != wall_kind:
            for a in range(dim):
                v_ext[i, a] = v[i, a]
            continue
        d = np.empty(dim)
        vs = np.zeros(dim)
        ss = np.zeros(4)
        sw = 0.0
        gr = 0.0
        cnt = 0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if kind[j] != soil_kind:
                continue
            w = w_value(np.sqrt(displacement(x, i, j, box, periodic, d)), h, ad)
            if w == 0.0:
                continue
            cnt += 1
            sw += w
            for c in range(4):
                ss[c] += sig[j, c] * w
            for a in range(dim):
                vs[a] += v[j, a] * w
                gr += rho[j] * gravity[a] * d[a] * w
        nsoil_out[i] = cnt
        if sw == 0.0:
            for c in range(4):
                sig[i, c] = 0.0
            for a in range(dim):
                v_ext[i, a] = v[i, a]
            continue
        for c in range(4):
            ss[c] /= sw
        for a in range(dim):
            vs[a] /= sw
        inc = -gr / sw
        if is_free_slip(normal, i, dim):
            # Q = I - 2 n n applied to the velocity and as Q S Q to the stress (2D in-plane part)
            vn = 0.0
            for a in range(dim):
                vn += (vs[a] - v[i, a]) * normal[i, a]
            for a in range(dim):
                v_ext[i, a] = vs[a] - 2.0 * vn * normal[i, a]
            nx = normal[i, 0]
            ny = normal[i, 1]
            q00 = 1.0 - 2.0 * nx * nx
            q01 = -2.0 * nx * ny
            q11 = 1.0 - 2.0 * ny * ny
            sxx, syy, sxy = ss[0], ss[1], ss[2]
            # (Q S Q)_ab with symmetric Q
            t00 = q00 * sxx + q01 * sxy
            t01 = q00 * sxy + q01 * syy
            t10 = q01 * sxx + q11 * sxy
            t11 = q01 * sxy + q11 * syy
            sig[i, 0] = t00 * q00 + t01 * q01 + inc
            sig[i, 1] = t10 * q01 + t11 * q11 + inc
            sig[i, 2] = t00 * q01 + t01 * q11
            sig[i, 3] = ss[3] + inc
        else:
            for a in range(dim):
                v_ext[i, a] = 2.0 * v[i, a] - vs[a]
            sig[i, 0] = ss[0] + inc
            sig[i, 1] = ss[1] + inc
            sig[i, 2] = ss[2]
            sig[i, 3] = ss[3] + inc
