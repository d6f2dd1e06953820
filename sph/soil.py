"""Soil skeleton layer: strain rate, Jaumann stress rate, continuity and momentum
(paper eqs. 4, 6, 10, 11, 12-15), plane strain, 2D.

- Strain and spin rates (eq. 10; Bui et al. 2008, IJNAMG 32:1537), v~ the velocity with the
  walls' extrapolated values (soil_boundary.py):
      grad_v_i = sum_j V_j (v~_j - v~_i) (x) grad~ W_ij,
      eps_dot = sym(grad_v), omega = skew(grad_v), eps_dot_zz = 0 (plane strain).
- Elastic skeleton, eqs. (12)-(15), with the Jaumann objective rate of the effective stress:
      d s'_ab/dt = s'_ac w_bc + s'_cb w_ac + 2 G e_dot_ab + K eps_dot_cc delta_ab,
  e_dot the deviatoric strain rate (3D trace), so d s'_zz/dt = lambda (eps_xx + eps_yy).
  ``Particles.stress`` holds s' (tension positive, order xx, yy, xy, zz).
- Continuity (eq. 6) in volume form, d rho_i/dt = rho_i sum_j V_j (v~_i - v~_j) . grad~ W_ij
  (= eq. 6 for uniform density; it lets wall particles of any mass scale take part).
- Momentum (eq. 11), total skeleton stress sigma_s = s' - (1 - n) p_f I (eq. 4):
      dv_i/dt = sum_j m_j (sigma_i/rho_i^2 . gi + sigma_j/rho_j^2 . gj - Pi_ij g + f_ij^n (R_i + R_j) . g)
                + g - c_d v_i + R_i^drag / rho_i   (drag added by coupling.py)
  Pi_ij: Monaghan (1992) artificial viscosity with the p-wave speed; f^n R: artificial stress
  (artificial_stress.py). With the gradient correction on, gi = L_i grad W_ij and
  gj = L_j grad W_ij (the compatible form of Bonet & Lok 1999, as for the water layer:
  pair forces stay equal and opposite); continuity and strain rate use L_i grad W_ij.
  For a wall neighbour j, m_j / rho_j^2 is replaced by V_j / rho_i (V_j = m_j / rho_j), so
  walls of any density scale (they may also serve a pore-water layer) act as soil.

The correction switch ``cfg.correction`` acts on this layer as on water: ``gradient``/``both``
correct the strain rate, continuity and momentum; ``shepard``/``both`` normalise the Darcy drag
kernel (pair-symmetrically, coupling.py). The pore pressure interpolated onto soil
particles (coupling.py) and the wall extrapolation are Shepard-normalised whatever the switch:
the raw kernel sum (eq. 1) loses up to 30% of p_f in the bottom row, next to the walls, which
carry no pore water (measured on the saturated column at dx = H/20).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from . import artificial_stress, correction, coupling, soil_boundary
from .kernels import grad_factor, kernel_factor, w_value
from .neighbours import displacement
from .particles import SOIL, WALL, WATER
from .physics import add_body_force
from .soil_params import SoilParams

SOIL_AND_WALL = np.array([False, True, True])


@njit(parallel=True, cache=True)
def total_stress(stress, porosity, p_pore, kind, layer, sig):
    """sigma_s = s' - (1 - n) p_f I on the normal components (eq. 4), for ``layer`` rows."""
    for i in prange(stress.shape[0]):
        if kind[i] != layer:
            continue
        pp = (1.0 - porosity[i]) * p_pore[i]
        sig[i, 0] = stress[i, 0] - pp
        sig[i, 1] = stress[i, 1] - pp
        sig[i, 2] = stress[i, 2]
        sig[i, 3] = stress[i, 3] - pp


@njit(parallel=True, cache=True)
def soil_velocity_gradient(x, v_ext, m, rho, kind, start, index, h, box, periodic, layer,
                           neighbour_kinds, L, use_correction, grad_v, drho):
    """grad_v (eq. 10) and drho (eq. 6, volume form) for particles of ``layer``."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    for i in prange(n):
        if kind[i] != layer:
            continue
        d = np.empty(dim)
        G = np.zeros((dim, dim))
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            r = np.sqrt(displacement(x, i, j, box, periodic, d))
            f = grad_factor(r, h, ad)
            if f == 0.0:
                continue
            vol = m[j] / rho[j]
            for a in range(dim):
                dv = v_ext[j, a] - v_ext[i, a]
                for b in range(dim):
                    G[a, b] += vol * dv * f * d[b]
        tr = 0.0
        for a in range(dim):
            for b in range(dim):
                if use_correction:
                    acc = 0.0
                    for c in range(dim):
                        acc += G[a, c] * L[i, b, c]
                else:
                    acc = G[a, b]
                grad_v[i, a, b] = acc
            tr += grad_v[i, a, a]
        drho[i] = -rho[i] * tr


@njit(parallel=True, cache=True)
def jaumann_stress_rate(stress, grad_v, kind, layer, G, K, dstress):
    """Elastic plane-strain stress rate with the Jaumann terms (module docstring)."""
    for i in prange(stress.shape[0]):
        if kind[i] != layer:
            for c in range(4):
                dstress[i, c] = 0.0
            continue
        exx = grad_v[i, 0, 0]
        eyy = grad_v[i, 1, 1]
        exy = 0.5 * (grad_v[i, 0, 1] + grad_v[i, 1, 0])
        w = 0.5 * (grad_v[i, 0, 1] - grad_v[i, 1, 0])   # omega_xy
        tr = exx + eyy                                   # eps_zz = 0
        sxx = stress[i, 0]
        syy = stress[i, 1]
        sxy = stress[i, 2]
        dstress[i, 0] = 2.0 * G * (exx - tr / 3.0) + K * tr + 2.0 * sxy * w
        dstress[i, 1] = 2.0 * G * (eyy - tr / 3.0) + K * tr - 2.0 * sxy * w
        dstress[i, 2] = 2.0 * G * exy + (syy - sxx) * w
        dstress[i, 3] = 2.0 * G * (-tr / 3.0) + K * tr


@njit(parallel=True, cache=True)
def soil_momentum(x, v_ext, m, rho, sig, R, kind, start, index, h, box, periodic, layer, wall_kind,
                  neighbour_kinds, L, mode, c_sig, alpha, beta, art_n, w_dp, dv):
    """dv_i/dt of eq. (11) without body forces and drag, for particles of ``layer`` (2D)."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    eta2 = 0.01 * h * h
    for i in prange(n):
        if kind[i] != layer:
            continue
        d = np.empty(dim)
        gi = np.empty(dim)
        gj = np.empty(dim)
        g = np.empty(dim)
        acc = np.zeros(dim)
        ri2 = 1.0 / (rho[i] * rho[i])
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            r2 = displacement(x, i, j, box, periodic, d)
            r = np.sqrt(r2)
            f = grad_factor(r, h, ad)
            if f == 0.0:
                continue
            for a in range(dim):
                si = 0.0
                sj = 0.0
                for b in range(dim):
                    si += L[i, a, b] * d[b]
                    sj += L[j, a, b] * d[b]
                if mode == 0:
                    gi[a] = f * d[a]
                    gj[a] = f * d[a]
                elif mode == 1:
                    gi[a] = f * si
                    gj[a] = f * sj
                elif mode == 2:
                    gi[a] = 0.5 * f * (si + sj)
                    gj[a] = gi[a]
                else:
                    gi[a] = f * si
                    gj[a] = f * si
                g[a] = 0.5 * (gi[a] + gj[a])
            if kind[j] == wall_kind:
                vol = m[j] / rho[j]
                mj = vol * rho[i]          # wall acts as soil of particle i's density
                rj2 = ri2
                rhoj = rho[i]
            else:
                mj = m[j]
                rj2 = 1.0 / (rho[j] * rho[j])
                rhoj = rho[j]
            vr = 0.0
            for a in range(dim):
                vr += (v_ext[i, a] - v_ext[j, a]) * d[a]
            pi_ij = 0.0
            if vr < 0.0:
                mu_ij = h * vr / (r2 + eta2)
                pi_ij = (-alpha * c_sig * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rho[i] + rhoj))
            fa = 0.0
            if art_n > 0.0:
                fa = (w_value(r, h, ad) / w_dp) ** art_n
            rxx = fa * (R[i, 0] + R[j, 0])
            ryy = fa * (R[i, 1] + R[j, 1])
            rxy = fa * (R[i, 2] + R[j, 2])
            ax = (sig[i, 0] * gi[0] + sig[i, 2] * gi[1]) * ri2 + (sig[j, 0] * gj[0] + sig[j, 2] * gj[1]) * rj2 \
                + rxx * g[0] + rxy * g[1] - pi_ij * g[0]
            ay = (sig[i, 2] * gi[0] + sig[i, 1] * gi[1]) * ri2 + (sig[j, 2] * gj[0] + sig[j, 1] * gj[1]) * rj2 \
                + rxy * g[0] + ryy * g[1] - pi_ij * g[1]
            acc[0] += mj * ax
            acc[1] += mj * ay
        for a in range(dim):
            dv[i, a] = acc[a]


def _momentum_mode(cfg, use_gradient):
    if not use_gradient or cfg.momentum_correction == "off":
        return 0
    return {"compatible": 1, "symmetric": 2, "particle": 3}[cfg.momentum_correction]


@dataclass
class SoilRates:
    """Rate function of the soil skeleton (and, with water particles present, the coupling).

    Use as ``Simulation(P, cfg, rate_functions=[physics.water_rates, soil_rates], ...)`` (water
    first: the skeleton reads the pore pressure it computes; the drag of eqs. 16-17 is added to
    both layers here) or ``[soil_rates]`` for a dry skeleton. ``load`` is an optional callable
    ``load(P, dv)`` adding external accelerations to soil particles (surcharges); it may read
    ``self.t`` (the time of the current force evaluation, set by the caller).

    Scratch arrays (``sig``, ``v_ext``, ``pore_pressure``, ``drag``) are refilled every force
    evaluation in the particles' current order; read them after an evaluation.
    """

    params: SoilParams
    load: object = None
    coupling: bool = True
    sig: np.ndarray = field(default=None, repr=False)
    v_ext: np.ndarray = field(default=None, repr=False)
    R: np.ndarray = field(default=None, repr=False)
    grad_v: np.ndarray = field(default=None, repr=False)
    pore_pressure: np.ndarray = field(default=None, repr=False)
    drag: np.ndarray = field(default=None, repr=False)
    nsoil: np.ndarray = field(default=None, repr=False)
    S: np.ndarray = field(default=None, repr=False)

    def wave_speed(self, cfg, with_water: bool = True) -> float:
        """Largest signal speed for the CFL check: skeleton p-wave and (with pore water) the
        partial-density water layer's c0 / sqrt(n) (eq. 8 with p0 = rho_f c0^2 / 7)."""
        c = self.params.c_p
        return max(c, cfg.c0 / math.sqrt(self.params.porosity)) if with_water else c

    def _allocate(self, n, dim):
        if self.sig is None or self.sig.shape[0] != n:
            self.sig = np.zeros((n, 4))
            self.v_ext = np.zeros((n, dim))
            self.R = np.zeros((n, 3))
            self.grad_v = np.zeros((n, dim, dim))
            self.pore_pressure = np.zeros(n)
            self.drag = np.zeros((n, dim))
            self.nsoil = np.zeros(n, dtype=np.int64)
            self.S = np.ones(n)

    def __call__(self, P, cfg, nl, ws, g, damping, stats):
        if P.dim != 2:
            raise ValueError("the soil skeleton is implemented for 2D plane strain only (parameter 'dim' = 2)")
        sp = self.params
        n, dim = P.x.shape
        self._allocate(n, dim)
        start, index, h, box, per = nl.start, nl.index, cfg.h, nl.box, nl.periodic
        use_shepard, use_gradient = correction.correction_flags(cfg.correction)
        has_water = self.coupling and bool(np.any(P.kind == WATER))
        # 1. pore pressure at soil particles (water layer's ws.p is n p_f, see coupling.py)
        if has_water:
            coupling.pore_pressure_at_soil(P.x, P.m, P.rho, ws.p, P.porosity, P.kind, start, index, h, box, per,
                                           SOIL, WATER, True, self.pore_pressure)
        else:
            self.pore_pressure[:] = 0.0
        # 2. total skeleton stress (eq. 4), walls extrapolated from it
        total_stress(P.stress, P.porosity, self.pore_pressure, P.kind, SOIL, self.sig)
        soil_boundary.extrapolate_wall_soil(P.x, P.v, P.rho, self.sig, P.kind, P.normal, start, index, h, box, per,
                                            WALL, SOIL, np.asarray(g, dtype=np.float64), self.v_ext, self.nsoil)
        # 3. correction matrices of soil particles (soil and wall neighbours)
        if use_gradient:
            correction.correction_matrices(P.x, P.m, P.rho, P.kind, start, index, h, box, per,
                                           SOIL, SOIL_AND_WALL, cfg.det_min, ws.L, ws.regular)
            stats["fallbacks"] += int(np.count_nonzero(~ws.regular[P.kind == SOIL]))
        # 4. strain rate, continuity, Jaumann stress rate
        soil_velocity_gradient(P.x, self.v_ext, P.m, P.rho, P.kind, start, index, h, box, per, SOIL,
                               SOIL_AND_WALL, ws.L, use_gradient, self.grad_v, ws.drho)
        jaumann_stress_rate(P.stress, self.grad_v, P.kind, SOIL, sp.G, sp.K, ws.dstress)
        # 5. artificial stress and momentum
        artificial_stress.artificial_stress(self.sig, P.rho, P.kind, SOIL, sp.art_eps, self.R)
        ad = 15.0 / (7.0 * math.pi * h * h)
        w_dp = w_value(cfg.dx, h, ad)
        soil_momentum(P.x, self.v_ext, P.m, P.rho, self.sig, self.R, P.kind, start, index, h, box, per, SOIL, WALL,
                      SOIL_AND_WALL, ws.L, _momentum_mode(cfg, use_gradient), sp.c_p, sp.alpha, sp.beta,
                      sp.art_n if sp.art_eps > 0 else 0.0, w_dp, ws.dv)
        add_body_force(ws.dv, P.v, P.kind, SOIL, np.asarray(g, dtype=np.float64), damping)
        if self.load is not None:
            self.load(P, ws.dv)
        # 6. Darcy drag on both layers (eqs. 16-17)
        if has_water:
            if use_shepard:
                coupling.other_layer_kernel_sum(P.x, P.m, P.rho, P.kind, start, index, h, box, per, WATER, SOIL,
                                                self.S)
            coupling.darcy_drag(P.x, P.v, P.m, P.rho, P.porosity, P.kind, start, index, h, box, per, WATER, SOIL,
                                cfg.rho_water * sp.g_ref / sp.k, use_shepard, self.S, self.drag)
            ws.dv += self.drag
        else:
            self.drag[:] = 0.0
