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

from . import artificial_stress, correction, coupling, soil_boundary, soil_passes
from .kernels import grad_factor, kernel_factor, w_value
from .kinds import IS_WALL, SOIL, SOIL_NEIGHBOURS, WALL, WATER
from .materials import LinearElastic, material_from_description
from .neighbours import half_chunks
from .materials.elastic import jaumann_stress_rate  # noqa: F401  (re-exported: the elastic law's kernel)
from .physics import add_body_force, count_fallbacks, momentum_mode
from .soil_params import SoilParams
from .vec import pair_vector

SOIL_AND_WALL = SOIL_NEIGHBOURS   # kept name: the kinds the skeleton's sums run over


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
def soil_velocity_gradient(x, v_ext, m, rho, kind, targets, start, index, h, box, periodic,
                           neighbour_kinds, L, use_correction, grad_v, drho):
    """grad_v (eq. 10) and drho (eq. 6, volume form) for the particles in ``targets`` (2D)."""
    ad = kernel_factor(h, 2)
    for t in prange(targets.shape[0]):
        i = targets[t]
        gxx = gxy = gyx = gyy = 0.0
        vix = v_ext[i, 0]
        viy = v_ext[i, 1]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
            f = grad_factor(np.sqrt(r2), h, ad)
            if f == 0.0:
                continue
            vol = m[j] / rho[j]
            ux = v_ext[j, 0] - vix
            uy = v_ext[j, 1] - viy
            gxx += vol * ux * f * dx
            gxy += vol * ux * f * dy
            gyx += vol * uy * f * dx
            gyy += vol * uy * f * dy
        if use_correction:
            # grad_v = G L_i^T
            g00 = gxx * L[i, 0, 0] + gxy * L[i, 0, 1]
            g01 = gxx * L[i, 1, 0] + gxy * L[i, 1, 1]
            g10 = gyx * L[i, 0, 0] + gyy * L[i, 0, 1]
            g11 = gyx * L[i, 1, 0] + gyy * L[i, 1, 1]
        else:
            g00, g01, g10, g11 = gxx, gxy, gyx, gyy
        grad_v[i, 0, 0] = g00
        grad_v[i, 0, 1] = g01
        grad_v[i, 1, 0] = g10
        grad_v[i, 1, 1] = g11
        drho[i] = -rho[i] * (g00 + g11)


@njit(parallel=True, cache=True)
def soil_momentum(x, v_ext, m, rho, sig, R, kind, targets, start, index, h, box, periodic, is_wall,
                  neighbour_kinds, L, mode, c_sig, alpha, beta, art_n, w_dp, dv):
    """dv_i/dt of eq. (11) without body forces and drag, for the particles in ``targets`` (2D).

    mode (physics.momentum_mode): 0 plain grad W; 1 compatible (L_i on i's side, L_j on j's);
    2 pair-averaged (L_i + L_j)/2; 3 particle-wise L_i.
    """
    ad = kernel_factor(h, 2)
    eta2 = 0.01 * h * h
    for t in prange(targets.shape[0]):
        i = targets[t]
        ax_sum = 0.0
        ay_sum = 0.0
        rhoi = rho[i]
        ri2 = 1.0 / (rhoi * rhoi)
        sixx = sig[i, 0]
        siyy = sig[i, 1]
        sixy = sig[i, 2]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
            r = np.sqrt(r2)
            f = grad_factor(r, h, ad)
            if f == 0.0:
                continue
            if mode == 0:
                gix = f * dx
                giy = f * dy
                gjx = gix
                gjy = giy
            else:
                six = L[i, 0, 0] * dx + L[i, 0, 1] * dy
                siy = L[i, 1, 0] * dx + L[i, 1, 1] * dy
                if mode == 1:
                    gix = f * six
                    giy = f * siy
                    gjx = f * (L[j, 0, 0] * dx + L[j, 0, 1] * dy)
                    gjy = f * (L[j, 1, 0] * dx + L[j, 1, 1] * dy)
                elif mode == 2:
                    sjx = L[j, 0, 0] * dx + L[j, 0, 1] * dy
                    sjy = L[j, 1, 0] * dx + L[j, 1, 1] * dy
                    gix = 0.5 * f * (six + sjx)
                    giy = 0.5 * f * (siy + sjy)
                    gjx = gix
                    gjy = giy
                else:
                    gix = f * six
                    giy = f * siy
                    gjx = gix
                    gjy = giy
            gx = 0.5 * (gix + gjx)
            gy = 0.5 * (giy + gjy)
            if is_wall[kind[j]]:
                vol = m[j] / rho[j]
                mj = vol * rhoi            # wall acts as soil of particle i's density
                rj2 = ri2
                rhoj = rhoi
            else:
                mj = m[j]
                rhoj = rho[j]
                rj2 = 1.0 / (rhoj * rhoj)
            vr = (v_ext[i, 0] - v_ext[j, 0]) * dx + (v_ext[i, 1] - v_ext[j, 1]) * dy
            pi_ij = 0.0
            if vr < 0.0:
                mu_ij = h * vr / (r2 + eta2)
                pi_ij = (-alpha * c_sig * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rhoj))
            fa = 0.0
            if art_n > 0.0:
                fa = (w_value(r, h, ad) / w_dp) ** art_n
            rxx = fa * (R[i, 0] + R[j, 0])
            ryy = fa * (R[i, 1] + R[j, 1])
            rxy = fa * (R[i, 2] + R[j, 2])
            ax = (sixx * gix + sixy * giy) * ri2 + (sig[j, 0] * gjx + sig[j, 2] * gjy) * rj2 \
                + rxx * gx + rxy * gy - pi_ij * gx
            ay = (sixy * gix + siyy * giy) * ri2 + (sig[j, 2] * gjx + sig[j, 1] * gjy) * rj2 \
                + rxy * gx + ryy * gy - pi_ij * gy
            ax_sum += mj * ax
            ay_sum += mj * ay
        dv[i, 0] = ax_sum
        dv[i, 1] = ay_sum


@dataclass
class SoilRates:
    """Rate function of the soil skeleton (and, with water particles present, the coupling).

    Use as ``Simulation(P, cfg, rate_functions=[physics.water_rates, soil_rates], ...)`` (water
    first: the skeleton reads the pore pressure it computes; the drag of eqs. 16-17 is added to
    both layers here) or ``[soil_rates]`` for a dry skeleton. ``load`` is an optional callable
    ``load(P, dv)`` adding external accelerations to soil particles (surcharges); it may read
    ``self.t`` (the time of the current force evaluation, set by the caller).

    ``material`` is the skeleton's constitutive law (sph/materials/; default: ``LinearElastic``
    with the params' G and K). Its ``fields`` are registered with the simulation, its
    ``stress_rate`` gives d sigma'/dt and its ``return_map`` (if any) runs after each stage.

    Scratch arrays (``sig``, ``v_ext``, ``pore_pressure``, ``drag``) are refilled every force
    evaluation in the particles' current order; read them after an evaluation.
    """

    params: SoilParams
    load: object = None
    coupling: bool = True
    material: object = None
    sig: np.ndarray = field(default=None, repr=False)
    v_ext: np.ndarray = field(default=None, repr=False)
    R: np.ndarray = field(default=None, repr=False)
    grad_v: np.ndarray = field(default=None, repr=False)
    pore_pressure: np.ndarray = field(default=None, repr=False)
    drag: np.ndarray = field(default=None, repr=False)
    nsoil: np.ndarray = field(default=None, repr=False)
    S: np.ndarray = field(default=None, repr=False)
    vol: np.ndarray = field(default=None, repr=False)
    inv_rho2: np.ndarray = field(default=None, repr=False)
    pw: np.ndarray = field(default=None, repr=False)
    n_front: np.ndarray = field(default=None, repr=False)
    n_back: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        if not isinstance(self.params, SoilParams):
            raise ValueError(f"parameter 'params' must be a SoilParams (got {type(self.params).__name__})")
        if self.material is None:
            self.material = LinearElastic.from_params(self.params)
        self._pair_j = self._pair_k = None     # pair buffers of the fused passes (_pair_buffers)

    @property
    def fields(self) -> tuple:
        """Fields the skeleton needs beyond the core state: its material's."""
        return tuple(getattr(self.material, "fields", ()) or ())

    def wave_speed(self, cfg, with_water: bool = True) -> float:
        """Largest signal speed for the CFL check: skeleton p-wave and (with pore water) the
        partial-density water layer's c0 / sqrt(n) (eq. 8 with p0 = rho_f c0^2 / 7)."""
        c = self.params.c_p
        return max(c, cfg.c0 / math.sqrt(self.params.porosity)) if with_water else c

    # -- checkpoints -----------------------------------------------------------------------
    def describe(self) -> dict:
        """Everything that defines this physics, as JSON-able data (checkpoints)."""
        from dataclasses import asdict
        d = {"type": "soil", "params": asdict(self.params), "coupling": self.coupling,
             "material": self.material.describe()}
        if self.load is not None:
            d["load"] = {"unrestorable": type(self.load).__name__}
        return d

    @classmethod
    def from_description(cls, d: dict) -> "SoilRates":
        if "load" in d:
            raise ValueError(f"the checkpoint's soil physics has a load callable ({d['load']['unrestorable']}) "
                             "that a checkpoint cannot store: pass rate_functions=[...] to from_checkpoint")
        return cls(SoilParams(**d["params"]), coupling=d["coupling"],
                   material=material_from_description(d["material"]))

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
            self.vol = np.zeros(n)
            self.inv_rho2 = np.zeros(n)
            self.pw = np.zeros(n)
            self.n_front = np.zeros(n, dtype=np.int64)
            self.n_back = np.zeros(n, dtype=np.int64)

    def _pair_buffers(self, nl):
        """The pairs pass 1 keeps for passes 2 and 3 (soil_passes.py): one slot per list entry,
        reallocated only when the list outgrew them (25% margin): an event at a list rebuild, not
        a cost of the time loop."""
        need = nl.index.shape[0]
        if self._pair_j is None or self._pair_j.shape[0] < need:
            room = int(need * 1.25) + 16
            self._pair_j = np.empty(room, dtype=np.int32)
            self._pair_k = np.empty(room)
        return self._pair_j, self._pair_k

    @staticmethod
    def _half_chunks(nl, kind, soil):
        """The chunks of the half-list pass 2 (neighbours.half_chunks over the soil rows) and its
        accumulator (n + spill rows), built once per neighbour list (kept on the list object):
        an event at a rebuild, not a cost of the time loop."""
        hc = getattr(nl, "_soil_half", None)
        if hc is None:
            tb, own, soff, slen = half_chunks(soil, nl.start, nl.index, kind, SOIL, soil_passes.HALF_CHUNKS)
            n = nl.start.shape[0] - 1
            hc = (tb, own, soff, slen, np.empty((n + int(soff[-1]), soil_passes.ACC_SOIL)))
            nl._soil_half = hc
        return hc

    @staticmethod
    def _kind_groups(nl, kind):
        """The list rows grouped by kind for pass 1 (soil_passes.kind_groups), built once per
        neighbour list (kept on the list object, which a rebuild replaces)."""
        grp = getattr(nl, "_soil_groups", None)
        if grp is None:
            n = nl.start.shape[0] - 1
            grp = (np.empty(nl.index.shape[0], dtype=nl.index.dtype), np.empty(n, dtype=np.int64),
                   np.empty(n, dtype=np.int64))
            soil_passes.kind_groups(nl.start, nl.index, kind, SOIL_NEIGHBOURS, *grp)
            nl._soil_groups = grp
        return grp

    def after_stage(self, P, cfg, ws) -> None:
        """The material's return map after each RK2 stage (elastoplastic laws)."""
        if getattr(self.material, "return_map", None) is not None:
            self.material.return_map(P, SOIL)

    def __call__(self, P, cfg, nl, ws, g, damping, stats):
        """One force evaluation of the skeleton and the coupling (order: soil_passes.py; the same
        numbers as the pass-by-pass kernels of this module, coupling.py and correction.py: to
        round-off by default, bit for bit with ``soil_passes.FAST_ARITHMETIC`` and
        ``soil_passes.HALF_PAIRS`` False)."""
        if P.dim != 2:
            raise ValueError("the soil skeleton is implemented for 2D plane strain only (parameter 'dim' = 2)")
        sp = self.params
        n, dim = P.x.shape
        self._allocate(n, dim)
        start, index, h, box, per = nl.start, nl.index, cfg.h, nl.box, nl.periodic
        use_shepard, use_gradient = correction.correction_flags(cfg.correction)
        has_water = self.coupling and nl.members(WATER).shape[0] > 0
        soil = nl.members(SOIL)
        g = np.asarray(g, dtype=np.float64)
        pair_j, pair_k = self._pair_buffers(nl)
        # 1. per soil row: pore pressure (water layer's ws.p is n p_f, see coupling.py), the drag's
        #    kernel sum, L_i, total stress (eq. 4), artificial stress; S_i of water rows
        soil_passes.particle_ratios(P.m, P.rho, ws.p, P.porosity, P.kind, has_water, self.vol, self.inv_rho2,
                                    self.pw)
        pass_1, pass_2 = soil_passes.pair_passes()
        grouped, n_a, n_b = self._kind_groups(nl, P.kind)
        mode = momentum_mode(cfg, use_gradient)
        half = soil_passes.HALF_PAIRS and mode != 3     # mode 3 is not antisymmetric (soil_passes.py)
        if half:    # the soil-soil moments over the half list too (soil_passes.skeleton_pass_1_half)
            tb, own, soff, slen, acc = self._half_chunks(nl, P.kind, soil)
            soil_passes.half_pass_1()(P.x, P.m, P.rho, ws.p, P.porosity, P.stress, P.kind, start, grouped, n_a,
                                      n_b, h, box, per, has_water, use_shepard, use_gradient, cfg.eig_min,
                                      sp.art_eps, ws.L, ws.regular, self.pore_pressure, self.S, self.sig, self.R,
                                      self.vol, self.pw, pair_j, pair_k, self.n_front, self.n_back,
                                      soil, tb, own, soff, slen, acc)
        else:
            pass_1(P.x, P.m, P.rho, ws.p, P.porosity, P.stress, P.kind, start, grouped, n_a, n_b, h, box, per,
                   has_water, use_shepard, use_gradient, cfg.eig_min, sp.art_eps,
                   ws.L, ws.regular, self.pore_pressure, self.S, self.sig, self.R, self.vol,
                   self.pw, pair_j, pair_k, self.n_front, self.n_back)
        if use_gradient:
            stats["fallbacks"] += count_fallbacks(ws.regular, P.kind, SOIL)
        # 2. walls extrapolated from the soil's total stress and velocity
        soil_boundary.extrapolate_wall_soil(P.x, P.v, P.rho, self.sig, P.kind, P.normal, start, index, h, box, per,
                                            IS_WALL, SOIL, g, P.slip, self.v_ext, self.nsoil,
                                            soil_boundary.wall_model_code(cfg.wall_model), P.stress)
        # 3. strain rate and continuity (eqs. 10, 6), momentum (eq. 11), drag on the soil (eqs. 16-17)
        ad = 15.0 / (7.0 * math.pi * h * h)
        w_dp = w_value(cfg.dx, h, ad)
        c_drag = cfg.rho_water * sp.g_ref / sp.k
        art_n = sp.art_n if sp.art_eps > 0 else 0.0
        if half:     # the chunks and accumulator of pass 1 above
            soil_passes.half_pass()(P.x, P.v, self.v_ext, P.m, P.rho, self.vol, self.inv_rho2, self.sig, self.R,
                                    P.porosity, self.S, P.kind, soil, start, pair_j, pair_k, self.n_front,
                                    self.n_back, h, box, per, IS_WALL, ws.L, mode, sp.c_p, sp.alpha, sp.beta, art_n,
                                    w_dp, has_water, c_drag, use_shepard, tb, own, soff, slen, acc, self.drag)
            soil_passes.skeleton_pass_2_finish(soil, P.rho, own, soff, slen, acc, ws.L, use_gradient, self.grad_v,
                                               ws.drho, ws.dv)
        else:
            pass_2(P.x, P.v, self.v_ext, P.m, P.rho, self.vol, self.inv_rho2, self.sig, self.R,
                   P.porosity, self.S, P.kind, soil, start, pair_j, pair_k, self.n_front,
                   self.n_back, h, box, per, IS_WALL, ws.L, use_gradient,
                   mode, sp.c_p, sp.alpha, sp.beta, art_n, w_dp, has_water, c_drag,
                   use_shepard, self.grad_v, ws.drho, ws.dv, self.drag)
        # 4. stress rate of the material (eqs. 12-15), body force, load
        self.material.stress_rate(P, self.grad_v, SOIL, ws.dstress)
        add_body_force(ws.dv, P.v, P.kind, SOIL, g, damping)
        if self.load is not None:
            self.load(P, ws.dv)
        # 5. drag on the water (eqs. 16-17), added to both layers
        if has_water:
            soil_passes.water_drag(P.v, self.vol, P.rho, P.porosity, P.kind, start, pair_j, pair_k, self.n_front,
                                   c_drag, use_shepard, self.S, self.drag)
            np.add(ws.dv, self.drag, out=ws.dv)
        else:
            self.drag[:] = 0.0

    def reference_call(self, P, cfg, nl, ws, g, damping, stats):
        """The same evaluation pass by pass with the one-idea kernels (soil_velocity_gradient,
        soil_momentum, coupling.*, correction.correction_matrices, total_stress,
        artificial_stress): the readable form of ``__call__``, which must give the same numbers
        bit for bit with the exact passes and to round-off with the default ones
        (``soil_passes.FAST_ARITHMETIC``, tests/test_soil_passes.py)."""
        if P.dim != 2:
            raise ValueError("the soil skeleton is implemented for 2D plane strain only (parameter 'dim' = 2)")
        sp = self.params
        n, dim = P.x.shape
        self._allocate(n, dim)
        start, index, h, box, per = nl.start, nl.index, cfg.h, nl.box, nl.periodic
        use_shepard, use_gradient = correction.correction_flags(cfg.correction)
        has_water = self.coupling and bool(np.any(P.kind == WATER))
        soil = nl.members(SOIL)
        # 1. pore pressure at soil particles (water layer's ws.p is n p_f, see coupling.py)
        if has_water:
            coupling.pore_pressure_at_soil(P.x, P.m, P.rho, ws.p, P.porosity, P.kind, start, index, h, box, per,
                                           SOIL, WATER, True, self.pore_pressure)
        else:
            self.pore_pressure[:] = 0.0
        # 2. total skeleton stress (eq. 4), walls extrapolated from it
        total_stress(P.stress, P.porosity, self.pore_pressure, P.kind, SOIL, self.sig)
        soil_boundary.extrapolate_wall_soil(P.x, P.v, P.rho, self.sig, P.kind, P.normal, start, index, h, box, per,
                                            IS_WALL, SOIL, np.asarray(g, dtype=np.float64), P.slip, self.v_ext,
                                            self.nsoil, soil_boundary.wall_model_code(cfg.wall_model), P.stress)
        # 3. correction matrices of soil particles (soil and wall neighbours)
        if use_gradient:
            correction.correction_matrices(P.x, P.m, P.rho, P.kind, start, index, h, box, per,
                                           SOIL, SOIL_NEIGHBOURS, cfg.eig_min, ws.L, ws.regular)
            stats["fallbacks"] += int(np.count_nonzero(~ws.regular[soil]))
        # 4. strain rate and continuity (eqs. 10, 6), stress rate of the material (eqs. 12-15)
        soil_velocity_gradient(P.x, self.v_ext, P.m, P.rho, P.kind, soil, start, index, h, box, per,
                               SOIL_NEIGHBOURS, ws.L, use_gradient, self.grad_v, ws.drho)
        self.material.stress_rate(P, self.grad_v, SOIL, ws.dstress)
        # 5. artificial stress and momentum (eq. 11)
        artificial_stress.artificial_stress(self.sig, P.rho, P.kind, SOIL, sp.art_eps, self.R)
        ad = 15.0 / (7.0 * math.pi * h * h)
        w_dp = w_value(cfg.dx, h, ad)
        soil_momentum(P.x, self.v_ext, P.m, P.rho, self.sig, self.R, P.kind, soil, start, index, h, box, per, IS_WALL,
                      SOIL_NEIGHBOURS, ws.L, momentum_mode(cfg, use_gradient), sp.c_p, sp.alpha, sp.beta,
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
            np.add(ws.dv, self.drag, out=ws.dv)
        else:
            self.drag[:] = 0.0
