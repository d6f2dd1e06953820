"""Fixed boundary particles for the water layer (Takeda et al. 1994; Morris et al. 1997;
pressure as in Adami, Hu & Adams 2012, JCP 231:7057), and the Shepard sums both layers' walls
share (soil_boundary.py uses ``shepard_sums`` and ``mirror_velocity``).

Wall particles do not move. Each stage they take values from the water around them
(Shepard-weighted, so a wall particle with few water neighbours still gets a fair value).
Two wall models (``cfg.wall_model``):

``"adami"`` (default)
  pressure  p_w = [ sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf ] / sum_f W_wf,
  r_wf = x_w - x_f, a_w = 0. The body-force term makes the wall continue the hydrostatic
  gradient; without it the error near the bottom is several times larger (formulas.md);
  density from the inverse Tait law (eq. 8), so the wall pushes back like water.
``"paper"``
  the paper's fixed boundary particles read literally (Takeda 1994; Morris 1997; model.md
  section 3: only the velocity is extrapolated): the wall keeps its own state, pressure from its
  own (fixed) density by eq. (8), nothing extrapolated. A wall at rho0 has p = 0, so it supports
  the water only through the water particle's own pressure term in eq. (7): half the support of
  a wall at the water's pressure.
``"shepard"``
  the Takeda-style extrapolation without the body-force term: p_w = sum_f p_f W_wf / sum_f W_wf
  (a zero-gradient wall, formulas.md "Measured here"), density from the inverse Tait law.

Velocity (both models), per wall particle from ``slip`` (``Particles.slip``, set by the case):
  no-slip   (kinds.NO_SLIP):   v_w = 2 v_wall - v~_f (the Takeda/Morris mirror, Shepard-averaged);
  free-slip (kinds.FREE_SLIP): the normal component is mirrored, the tangential one copied,
            v_w = v~_f - 2 ((v~_f - v_wall) . n) n.
  (UNSET is resolved to ``cfg.wall_slip`` by Simulation; a kernel reads anything but FREE_SLIP
  as no-slip.) The extrapolated velocity enters the viscous strain rate; continuity and
  artificial viscosity see the wall's own (prescribed) velocity.

Only kinds with ``wall_mask[kind]`` are filled: the water call passes ``WATER_WALLS`` (walls the
water sees), so a POROUS_WALL particle (soil-only wall) gets no water extrapolation.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .eos import tait_density, tait_pressure, tait_sound_speed
from .kernels import kernel_factor, w_value
from .kinds import FREE_SLIP, IS_WALL, NO_SLIP, WATER_NEIGHBOURS  # noqa: F401  (NO_SLIP re-exported)
from .vec import load3, pair_vector

WALL_MODELS = ("adami", "paper", "shepard")
ADAMI = 0
PAPER = 1
SHEPARD = 2
WATER_WALLS = IS_WALL & WATER_NEIGHBOURS   # walls the water layer extrapolates onto


def wall_model_code(name: str) -> int:
    """Kernel code of a ``cfg.wall_model`` name (ValueError naming the parameter otherwise)."""
    if name not in WALL_MODELS:
        raise ValueError(f"parameter 'wall_model' must be one of {', '.join(WALL_MODELS)} (got {name!r})")
    return WALL_MODELS.index(name)


@njit(cache=True, inline="always")
def shepard_sums(x, v, rho, f, nf, kind, source_kind, i, start, index, h, ad, box, periodic, dim):
    """Unnormalised sums over the ``source_kind`` neighbours j of wall particle i, as scalars.

    Returns (sw, cnt, vx, vy, vz, rx, ry, rz, f0, f1, f2, f3): sw = sum W_ij, cnt the number of
    neighbours with W_ij > 0, v = sum v_j W_ij, r = sum rho_j r_ij W_ij (r_ij = x_i - x_j, for
    the body-force term g . r / sw), f_c = sum f[j, c] W_ij for the first ``nf`` (<= 4) columns.
    """
    sw = 0.0
    cnt = 0
    vx = vy = vz = 0.0
    rx = ry = rz = 0.0
    f0 = f1 = f2 = f3 = 0.0
    for q in range(start[i], start[i + 1]):
        j = index[q]
        if kind[j] != source_kind:
            continue
        dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
        w = w_value(np.sqrt(r2), h, ad)
        if w == 0.0:
            continue
        cnt += 1
        sw += w
        vjx, vjy, vjz = load3(v, j, dim)
        vx += vjx * w
        vy += vjy * w
        vz += vjz * w
        rw = rho[j] * w
        rx += rw * dx
        ry += rw * dy
        rz += rw * dz
        f0 += f[j, 0] * w
        if nf > 1:
            f1 += f[j, 1] * w
        if nf > 2:
            f2 += f[j, 2] * w
        if nf > 3:
            f3 += f[j, 3] * w
    return sw, cnt, vx, vy, vz, rx, ry, rz, f0, f1, f2, f3


@njit(cache=True, inline="always")
def mirror_velocity(v, normal, i, dim, free_slip, vsx, vsy, vsz, v_ext):
    """v_ext[i] from the Shepard-averaged neighbour velocity v~ = (vsx, vsy, vsz).

    No-slip: v_w = 2 v_wall - v~; free-slip: v_w = v~ - 2 ((v~ - v_wall) . n) n.
    """
    vwx, vwy, vwz = load3(v, i, dim)
    if free_slip:
        nx, ny, nz = load3(normal, i, dim)
        vn = (vsx - vwx) * nx + (vsy - vwy) * ny + (vsz - vwz) * nz
        v_ext[i, 0] = vsx - 2.0 * vn * nx
        v_ext[i, 1] = vsy - 2.0 * vn * ny
        if dim == 3:
            v_ext[i, 2] = vsz - 2.0 * vn * nz
    else:
        v_ext[i, 0] = 2.0 * vwx - vsx
        v_ext[i, 1] = 2.0 * vwy - vsy
        if dim == 3:
            v_ext[i, 2] = 2.0 * vwz - vsz


@njit(cache=True, inline="always")
def copy_velocity(v, i, dim, v_ext):
    for a in range(dim):
        v_ext[i, a] = v[i, a]


@njit(parallel=True, cache=True)
def extrapolate_wall_water(x, v, rho, p, kind, normal, start, index, h, box, periodic,
                           wall_mask, water_kind, gravity, rho0_wall, p0, slip,
                           p_wall_out, rho_out, v_ext, c_out, c0, model):
    """Fill p, rho (in place for walls) and v_ext of wall particles from water neighbours.

    ``wall_mask[kind]``: kinds to fill (``WATER_WALLS``); ``slip[i]``: the wall's boundary type;
    ``model``: ADAMI, PAPER or SHEPARD (module docstring). Other particles get v_ext = v. An Adami wall
    particle without water neighbours gets p = 0, rho = rho0 and v_ext = its own velocity.
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    gx, gy, gz = gravity[0], gravity[1], gravity[2] if dim == 3 else 0.0
    pcol = p.reshape((n, 1))       # a view: the Shepard helper sums columns of a 2D field
    for i in prange(n):
        if not wall_mask[kind[i]]:
            copy_velocity(v, i, dim, v_ext)
            continue
        sw, cnt, vsx, vsy, vsz, rsx, rsy, rsz, sp, _, _, _ = shepard_sums(
            x, v, rho, pcol, 1, kind, water_kind, i, start, index, h, ad, box, periodic, dim)
        if sw > 0.0:
            pw = sp / sw if model == SHEPARD else (sp + gx * rsx + gy * rsy + gz * rsz) / sw
            mirror_velocity(v, normal, i, dim, slip[i] == FREE_SLIP, vsx / sw, vsy / sw, vsz / sw, v_ext)
        else:
            pw = 0.0
            copy_velocity(v, i, dim, v_ext)
            if model != PAPER:
                # No water within 2h (most wall particles of a tank): p = 0 gives rho = rho0 (the
                # inverse Tait law's pow of 1 is exactly 1) and c = c0, without the pow per particle.
                p_wall_out[i] = 0.0
                rho_out[i] = rho0_wall[i]
                c_out[i] = c0
                continue
        if model == PAPER:
            # own (fixed) state: pressure from the wall's own density, nothing extrapolated
            p_wall_out[i] = tait_pressure(rho[i], rho0_wall[i], p0)
            c_out[i] = tait_sound_speed(rho[i], rho0_wall[i], c0)
        else:
            p_wall_out[i] = pw
            rho_out[i] = tait_density(pw, rho0_wall[i], p0)
            c_out[i] = tait_sound_speed(rho_out[i], rho0_wall[i], c0)
