"""Fixed boundary particles for the water layer (Takeda et al. 1994; Morris et al. 1997;
pressure as in Adami, Hu & Adams 2012, JCP 231:7057).

Wall particles do not move. Each stage they take values extrapolated from the water around
them (Shepard-weighted, so a wall particle with few water neighbours still gets a fair value):

- pressure  p_w = [ sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf ] / sum_f W_wf,
  r_wf = x_w - x_f. The body-force term makes the wall continue the hydrostatic gradient;
  without it the error near the bottom is several times larger (formulas.md, measured here).
- density   from the inverse Tait law (eq. 8), so the wall pushes back like water;
- velocity  no-slip:   v_w = 2 v_wall - v~_f (the Takeda/Morris mirror, Shepard-averaged);
            free-slip: the normal component is mirrored, the tangential one copied,
            v_w = v~_f - 2 ((v~_f - v_wall) . n) n.
  The extrapolated velocity enters the viscous strain rate; continuity and artificial
  viscosity see the wall's own (prescribed) velocity.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .eos import tait_density, tait_sound_speed
from .kernels import kernel_factor, w_value
from .vec import load3, pair_vector

NO_SLIP = 0
FREE_SLIP = 1


@njit(parallel=True, cache=True)
def extrapolate_wall_water(x, v, rho, p, kind, normal, start, index, h, box, periodic,
                           wall_kind, water_kind, gravity, rho0_wall, p0, slip,
                           p_wall_out, rho_out, v_ext, c_out, c0):
    """Fill p, rho (in place for walls) and v_ext of wall particles from water neighbours.

    Non-wall particles get v_ext = v. A wall particle without water neighbours keeps
    p = 0, rho = rho0 and v_ext = its own velocity.
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    gx, gy, gz = gravity[0], gravity[1], gravity[2] if dim == 3 else 0.0
    for i in prange(n):
        if kind[i] != wall_kind:
            for a in range(dim):
                v_ext[i, a] = v[i, a]
            continue
        # Shepard sums as scalars: no per-particle array allocation in the time loop
        vsx = vsy = vsz = 0.0
        rsx = rsy = rsz = 0.0
        sw = 0.0
        sp = 0.0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if kind[j] != water_kind:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            w = w_value(np.sqrt(r2), h, ad)
            sw += w
            sp += p[j] * w
            vjx, vjy, vjz = load3(v, j, dim)
            vsx += vjx * w
            vsy += vjy * w
            vsz += vjz * w
            rw = rho[j] * w
            rsx += rw * dx
            rsy += rw * dy
            rsz += rw * dz
        if sw > 0.0:
            pw = (sp + gx * rsx + gy * rsy + gz * rsz) / sw
            vs = (vsx / sw, vsy / sw, vsz / sw)
            if slip == NO_SLIP:
                for a in range(dim):
                    v_ext[i, a] = 2.0 * v[i, a] - vs[a]
            else:
                vn = 0.0
                for a in range(dim):
                    vn += (vs[a] - v[i, a]) * normal[i, a]
                for a in range(dim):
                    v_ext[i, a] = vs[a] - 2.0 * vn * normal[i, a]
        else:
            pw = 0.0
            for a in range(dim):
                v_ext[i, a] = v[i, a]
        p_wall_out[i] = pw
        rho_out[i] = tait_density(pw, rho0_wall[i], p0)
        c_out[i] = tait_sound_speed(rho_out[i], rho0_wall[i], c0)
