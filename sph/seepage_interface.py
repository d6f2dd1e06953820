"""The free-water / pore-water transition of the seepage runs (issue 12).

``interface_porosity``: The water layer's porosity
follows the soil it is in (sph/pore_water.py derives the Biot pore water for a porosity
sampled onto the water: eq. (8) on the intrinsic density rho_bar / n, the interaction force
p_f grad n). Its Shepard sampling (n = the skeleton's average wherever a skeleton particle is
within the support, 1 where none is) jumps from 1 to n_s when a free-water particle first comes
within 2h of the soil; a free-water particle (rho_bar = rho_w) there would see its intrinsic
density jump to rho_w / n_s, a pressure of p0 (n_s^-7 - 1). For water that crosses the soil
surface the porosity must be continuous along the path. ``interface_porosity`` samples

    n_i = 1 - c_i (1 - n_bar_i),   c_i = clip(S_soil,i / (S_face (1 - S_wall,i)), 0, 1),

n_bar_i the Shepard average of the skeleton's porosity (eq. 20), S_k = sum_{j of kind k} V_j W_ij
the kernel sum (eq. 1) of the skeleton (and porous walls) and of the impermeable walls. c = 1
inside the soil (also next to the base: the walls complete a truncated skeleton support), c = 0
in free water (also next to a wall), smooth across the soil surface. Two forms (``support``):

``"full"`` (S_face = 1, the default): the transition centred on the soil's surface line, over the
    kernel support on either side: the mixture's volume fractions where free water stands
    against the soil. At a soil surface with air (or dry soil) above it is wrong: the support is
    truncated there too, c = 0.76 at the top row (h = 1.3 dx), so pore water under air samples
    n = 0.54 there instead of n_s, and Biot's p_f grad n on that porosity step carries part of the
    water's weight (the still dike: 14% below hydrostatic).
``"surface"`` (S_face = ``face_kernel_sum``, 0.763 at h = 1.3 dx in 2D, the skeleton's kernel sum
    at a particle of the top row of a plane face): c = 1, and n is the soil's own Shepard porosity,
    wherever the water sits on or below the soil's top row, also under air, so the n-gradient and
    p_f grad n vanish in a uniform soil up to its surface (the still dike: 8.6% below hydrostatic
    corrected, 4.6% uncorrected; the rest is the corrected momentum at the free surface). The
    transition then lies wholly outside the soil, half as wide and steeper: measured, it doubles
    the rectangular dam's discharge deficit (sections -18..-22% against -9%, H1/10, corrected),
    and the flowing dike stopped on the acoustic CFL uncorrected (1.7 s) and with the kernel-sum
    continuity (0.27 s). So it is an option, not the default (docs/sph_seepage.md).

Not kept: normalising c by the occupied part of the support (the soil's plus the free water's
kernel sum) makes c = 1 under air too, but depends on the free water's arrangement: where a film
of water leaves the soil (the dike's seepage face and landside toe) c jumped with each particle
and the dike stopped on the acoustic CFL at t = 0.7 s.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import grad_factor, kernel_factor, w_value
from .kinds import POROUS_WALL, SOIL, WALL, WATER, kind_mask
from .vec import pair_vector

SKELETON = kind_mask(SOIL, POROUS_WALL)
IMPERMEABLE = kind_mask(WALL)


# ----------------------------------------------------------------------------- transition
POROSITY_SUPPORTS = ("surface", "full")


def face_kernel_sum(h_over_dx: float, dim: int = 2) -> float:
    """The skeleton's kernel sum sum_j V_j W(x_i - x_j) at a particle of the top row of a plane face
    of a square (cubic) lattice of spacing dx filling the half-space below it (0.7632 at h = 1.3 dx,
    2D): the value of S_soil at pore water sitting on the soil's surface sites."""
    from .kernels import kernel
    n = int(np.ceil(2.0 * h_over_dx)) + 1
    a = np.arange(-n, n + 1, dtype=float)
    if dim == 2:
        X, Y = np.meshgrid(a, np.arange(-n, 1, dtype=float))
        r = np.hypot(X, Y)
    else:
        X, Y, Z = np.meshgrid(a, a, np.arange(-n, 1, dtype=float))
        r = np.sqrt(X * X + Y * Y + Z * Z)
    return float(np.sum(kernel(r, h_over_dx, dim)))


@njit(parallel=True, cache=True, fastmath=True)
def interface_porosity(x, m, rho, porosity, kind, targets, start, index, h, box, periodic, skeleton, walls,
                       face_sum):
    """porosity[i] of the ``targets`` (water rows) = 1 - c_i (1 - n_bar_i),
    c_i = clip(S_soil,i / (face_sum (1 - S_wall,i)), 0, 1) (module docstring; ``face_sum`` =
    ``face_kernel_sum``: the soil's own porosity up to its top row; 1: the former, centred form)."""
    dim = x.shape[1]
    ad = kernel_factor(h, dim)
    for t in prange(targets.shape[0]):
        i = targets[t]
        num = 0.0
        s_soil = 0.0
        s_wall = 0.0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            sk = skeleton[kind[j]]
            if not sk and not walls[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            w = m[j] / rho[j] * w_value(np.sqrt(r2), h, ad)
            if sk:
                num += porosity[j] * w
                s_soil += w
            else:
                s_wall += w
        if s_soil > 0.0:
            c = s_soil / (face_sum * max(1.0 - s_wall, 1e-3))
            c = min(max(c, 0.0), 1.0)
            porosity[i] = 1.0 - c * (1.0 - num / s_soil)
        else:
            porosity[i] = 1.0


@njit(parallel=True, cache=True, fastmath=True)
def wall_partial_density(x, m, rho, rho0, porosity, kind, targets, start, index, h, box, periodic, water_kind,
                         rho_w):
    """Walls the water sees continue its partial density: rho0_i = n_i rho_w with n_i the Shepard
    average of the water neighbours' porosity (walls without water neighbours keep theirs); the
    mass follows at the wall's volume m_i / rho0_i, so the skeleton's view (volumes) is unchanged."""
    dim = x.shape[1]
    ad = kernel_factor(h, dim)
    for t in prange(targets.shape[0]):
        i = targets[t]
        num = 0.0
        den = 0.0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if kind[j] != water_kind:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            w = m[j] / rho[j] * w_value(np.sqrt(r2), h, ad)
            num += porosity[j] * w
            den += w
        if den > 0.0:
            r0 = rho_w * num / den
            m[i] = m[i] / rho0[i] * r0
            rho0[i] = r0


class InterfacePorosity:
    """Rate function (first in the list, before the water's EOS): ``interface_porosity`` onto
    the water rows, then the partial density of the walls the water sees (``wall_partial_density``).
    Replaces ``PoreWater.sample`` in a run with free water entering soil. ``support``: ``"full"``
    (the transition centred on the soil's surface line, the default) or ``"surface"`` (c = 1 from
    the soil's top row inwards; module docstring: measured, not the default).

    Why the walls: the wall model (boundary.py) gives a wall particle the water's partial pressure
    and the density tait^-1(p; rho0_wall), and the water's momentum weighs a wall neighbour's
    pressure by m_j / rho_j^2. A wall built with rho0 = n rho_w under the soil and rho_w under a
    reservoir pushed the water of the transition at the upstream toe with the wrong partial
    density (1/n too strong or n too weak): pore water there reached 1 m/s (against ~0.2 m/s of
    seepage) and one particle went through the base at t = 0.7 s (dam at dx = H1/15)."""

    fields = ()

    def __init__(self, support: str = "full"):
        if support not in POROSITY_SUPPORTS:
            raise ValueError(f"parameter 'porosity_support' must be one of {', '.join(POROSITY_SUPPORTS)} "
                             f"(got {support!r})")
        self.support = support
        self._face = {}

    def face_sum(self, cfg) -> float:
        if self.support == "full":
            return 1.0
        key = (cfg.h / cfg.dx, cfg.dim)
        if key not in self._face:
            self._face[key] = face_kernel_sum(*key)
        return self._face[key]

    def __call__(self, P, cfg, nl, ws, g, damping, stats):
        interface_porosity(P.x, P.m, P.rho, P.porosity, P.kind, nl.members(WATER), nl.start, nl.index, cfg.h,
                           nl.box, nl.periodic, SKELETON, IMPERMEABLE, self.face_sum(cfg))
        wall_partial_density(P.x, P.m, P.rho, P.rho0, P.porosity, P.kind, nl.members(WALL), nl.start, nl.index,
                             cfg.h, nl.box, nl.periodic, WATER, cfg.rho_water)

    def describe(self):
        d = {"type": "interface_porosity"}
        if self.support != "full":
            d["support"] = self.support
        return d


# ----------------------------------------------------------------------------- water continuity variants
@njit(parallel=True, cache=True, fastmath=True)
def volume_form_continuity(x, v, m, rho, kind, normal, targets, start, index, h, box, periodic, neighbour_kinds,
                           is_wall, use_correction, L, drho):
    """drho_i = -rho_i sum_j V_j (v_j - v_i) . L_i grad W_ij (2D; wall neighbours with the normal /
    tangential split of water.continuity_and_velocity_gradient): exact for a linear velocity field
    whatever the density does, where the mass form sum_j m_j (...) weighs neighbours by their density."""
    ad = kernel_factor(h, 2)
    for t in prange(targets.shape[0]):
        i = targets[t]
        cxx = 0.0
        cxy = 0.0
        cyx = 0.0
        cyy = 0.0
        tt = 0.0
        vix = v[i, 0]
        viy = v[i, 1]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
            f = grad_factor(np.sqrt(r2), h, ad)
            if f == 0.0:
                continue
            vol = m[j] / rho[j]
            wx = f * dx
            wy = f * dy
            ux = v[j, 0] - vix
            uy = v[j, 1] - viy
            if use_correction and is_wall[kind[j]]:
                nx = normal[j, 0]
                ny = normal[j, 1]
                un = ux * nx + uy * ny
                wn = wx * nx + wy * ny
                ut = vol * (ux * wx + uy * wy - un * wn)
                cn = vol * un * wn - ut
                tt += ut
                cxx += cn * nx * nx
                cxy += cn * nx * ny
                cyx += cn * ny * nx
                cyy += cn * ny * ny
                continue
            cxx += vol * ux * wx
            cxy += vol * ux * wy
            cyx += vol * uy * wx
            cyy += vol * uy * wy
        if use_correction:
            s = (L[i, 0, 0] + L[i, 1, 1]) * tt + cxx * L[i, 0, 0] + cxy * L[i, 0, 1] + cyx * L[i, 1, 0] \
                + cyy * L[i, 1, 1]
        else:
            s = cxx + cyy
        drho[i] = -rho[i] * s


WATER_CONTINUITY = ("as_correction", "kernel_sum", "volume")


class WaterContinuity:
    """Rate function right after ``physics.water_rates``: replaces the water rows' drho by another
    form of eq. (6) (``WATER_CONTINUITY``):

    ``"kernel_sum"``: d rho_i/dt = sum_j m_j (v_i - v_j) . grad W_ij over water and walls, without
        L_i, whatever the correction setting: the exact time derivative of the kernel sum
        sum_j m_j W_ij, so rho_i - sum_j m_j W_ij stays what it was when the particle started.
    ``"volume"``: drho_i = -rho_i sum_j V_j (v_j - v_i) . L~_i grad W_ij (``volume_form_continuity``).
    ``"as_correction"``: leaves water.py's form (L_i when the gradient correction is on).
    """

    fields = ()

    def __init__(self, form: str = "kernel_sum"):
        if form not in WATER_CONTINUITY:
            raise ValueError(f"parameter 'continuity' must be one of {', '.join(WATER_CONTINUITY)} (got {form!r})")
        self.form = form

    def __call__(self, P, cfg, nl, ws, g, damping, stats):
        from . import water
        from .correction import correction_flags
        from .kinds import IS_WALL, WATER_NEIGHBOURS
        t = nl.members(WATER)
        if self.form == "kernel_sum":
            water.continuity_and_velocity_gradient(P.x, P.v, P.m, P.rho, P.kind, P.normal, t, nl.start, nl.index,
                                                   cfg.h, nl.box, nl.periodic, WATER, WATER_NEIGHBOURS, IS_WALL,
                                                   False, cfg.eig_min, ws.L, ws.regular, ws.drho, False, ws.grad_v)
        elif self.form == "volume":
            volume_form_continuity(P.x, P.v, P.m, P.rho, P.kind, P.normal, t, nl.start, nl.index, cfg.h, nl.box,
                                   nl.periodic, WATER_NEIGHBOURS, IS_WALL, correction_flags(cfg.correction)[1], ws.L,
                                   ws.drho)

    def describe(self):
        return {"type": "water_continuity", "form": self.form}


# ----------------------------------------------------------------------------- drag across the transition
@njit(parallel=True, cache=True, fastmath=True)
def transition_drag_correction(x, v, m, rho, porosity, kind, start, index, h, box, periodic, water_kind, soil_kind,
                               c_drag, normalise, S, dv):
    """Adds to both layers the difference between the drag with the pair coefficient
    n_s n_w (n_s the soil particle's porosity, n_w the water particle's sampled one) and the one of
    eqs. (16)-(17) as coupling.py / soil_passes.py apply it (n_s^2):

        dv_i += sum_j V_j n_s (n_w - n_s) c_drag W~_ij (v_j - v_i) / rho_i,   c_drag = rho_w g / k,

    W~ the kernel, Shepard-normalised pair-symmetrically when ``normalise`` (as the drag). Pair
    forces stay equal and opposite; zero where n_w = n_s (inside the soil)."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    for i in prange(n):
        ki = kind[i]
        if ki == water_kind:
            other = soil_kind
        elif ki == soil_kind:
            other = water_kind
        else:
            continue
        ax = 0.0
        ay = 0.0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if kind[j] != other:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            w = w_value(np.sqrt(r2), h, ad)
            if w == 0.0:
                continue
            if normalise:
                w = w / (0.5 * (S[i] + S[j]))
            if ki == water_kind:
                ns = porosity[j]
                nw = porosity[i]
            else:
                ns = porosity[i]
                nw = porosity[j]
            c = m[j] / rho[j] * ns * (nw - ns) * c_drag * w
            ax += c * (v[j, 0] - v[i, 0])
            ay += c * (v[j, 1] - v[i, 1])
        dv[i, 0] += ax / rho[i]
        dv[i, 1] += ay / rho[i]


class TransitionDrag:
    """Rate function right after the skeleton's (``SoilRates``, which adds the drag of eqs. 16-17):
    the drag across the free-water / soil transition with the pair coefficient n_s n_w instead of
    n_s^2 (``transition_drag_correction``).

    Why: Darcy's resistance per unit mixture volume is (n gamma_w / k) q, q = n (v_w - v_s) the
    specific discharge, which is continuous across the soil surface. In the transition the water's
    porosity n_w goes from 1 to n_s over the kernel support while the soil's kernel sum c (its
    volume fraction) goes from 0 to 1; the drag of eqs. (16)-(17) with n_s^2 there gives the water
    c n_s^2 (gamma_w / k)(v_s - v_w) = c (n_s / n_w) (n_s gamma_w / k)(-q) per unit volume, i.e.
    the resistance of a soil fraction c reduced by n_s / n_w < 1, so a face lets the water through
    with less than the soil's resistance over a kernel width. With n_s n_w it is c (n_s gamma_w / k)(-q):
    the soil's resistance times its volume fraction, whose integral across the face is that of the
    sharp face. Inside the soil n_w = n_s and nothing changes."""

    fields = ()

    def __init__(self, soil_rates):
        self.soil = soil_rates

    def __call__(self, P, cfg, nl, ws, g, damping, stats):
        from .correction import correction_flags
        sp = self.soil.params
        transition_drag_correction(P.x, P.v, P.m, P.rho, P.porosity, P.kind, nl.start, nl.index, cfg.h, nl.box,
                                   nl.periodic, WATER, SOIL, cfg.rho_water * sp.g_ref / sp.k,
                                   correction_flags(cfg.correction)[0], self.soil.S, ws.dv)

    def describe(self):
        return {"type": "transition_drag"}
