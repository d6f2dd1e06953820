"""Right-hand side of the SPH system for the current state: one call = one force evaluation.

Order within a stage (water layer):
 1. pressure of water particles from eq. (8);
 2. wall particles: pressure, density and velocity extrapolated from the water (boundary.py);
 3. in one pass: gradient-correction matrices L_i (eq. 21, if switched on) and continuity
    (eq. 6); the pass keeps the pairs inside the support and their kernel gradient;
 4. momentum (eq. 7) over those pairs, then body force (gravity, optionally ramped) and velocity
    damping.
Steps 3 and 4 run on the half list by default (each water-water pair once, ``HALF_PAIRS``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import boundary, correction, eos, neighbours, water
from .kinds import IS_WALL, WALL, WATER, WATER_NEIGHBOURS

WATER_AND_WALL = WATER_NEIGHBOURS   # kept name: the kinds the water layer's sums run over

# The water evaluation's continuity pass keeps its pairs for the momentum pass (issue 15,
# docs/performance.md). Same pairs, same order, same arithmetic as the single passes, but LLVM's
# fast-math associates the viscous term of the new loop differently: velocities differ in the last
# bit (1e-16 relative). False runs the single passes of before, bit for bit.
SHARED_PAIRS = True
# With SHARED_PAIRS: each water-water pair once (the half list, water.continuity_half /
# momentum_half), its contributions added to both rows in a fixed order (chunks, no atomics): the
# same numbers on any number of threads, but the sums are taken in another order than the
# gather passes', so results differ from them by round-off (docs/performance.md). False runs the
# gather passes over the full list (continuity_pairs, water_momentum_pairs), bit for bit as
# before. The particle-wise momentum correction (mode 3) is not antisymmetric and always gathers.
HALF_PAIRS = True


@njit(cache=True)
def count_fallbacks(regular, kind, layer):
    c = 0
    for i in range(kind.shape[0]):
        if kind[i] == layer and not regular[i]:
            c += 1
    return c


def gravity_scale(t: float, ramp_time: float) -> float:
    """Smooth gravity ramp g(t)/g of Adami et al. (2012); 1 after ``ramp_time``."""
    if ramp_time <= 0.0 or t >= ramp_time:
        return 1.0
    return 0.5 * (math.sin((-0.5 + t / ramp_time) * math.pi) + 1.0)


@njit(parallel=True, cache=True)
def add_body_force(dv, v, kind, layer, g, damping):
    """dv += g - c_d v for particles of ``layer`` (walls have no acceleration)."""
    for i in prange(dv.shape[0]):
        if kind[i] == layer:
            for a in range(dv.shape[1]):
                dv[i, a] += g[a] - damping * v[i, a]
        elif IS_WALL[kind[i]]:
            for a in range(dv.shape[1]):
                dv[i, a] = 0.0


def momentum_mode(cfg, use_gradient):
    """0: plain, 1: compatible, 2: pair-averaged, 3: particle-wise (water.water_momentum)."""
    if not use_gradient or cfg.momentum_correction == "off":
        return 0
    return {"compatible": 1, "symmetric": 2, "particle": 3}[cfg.momentum_correction]


def pair_buffers(ws, nl):
    """Scratch of the water passes, kept on the workspace: the pairs the continuity pass keeps
    for the momentum pass (j as int32, F(r)), their count per particle, and m/rho, p/rho^2.

    Allocated when the workspace is new or the list outgrew the buffers (with a 25% margin, so a
    list that grows slowly is not followed by a reallocation at every rebuild): an event, not a
    cost of the time loop. The contents are rewritten by every evaluation before they are read.
    """
    n = ws.p.shape[0]
    need = nl.index.shape[0]
    buf = getattr(ws, "_water_pairs", None)
    if buf is None or buf[2].shape[0] != n or buf[0].shape[0] < need:
        room = int(need * 1.25) + 16
        buf = (np.empty(room, dtype=np.int32), np.empty(room), np.zeros(n, dtype=np.int64), np.empty(n),
               np.empty(n))
        ws._water_pairs = buf
    return buf


def half_pairs(ws, nl, targets, kind):
    """The half list of the water rows and its chunks (``neighbours.half_list``, ``half_chunks``),
    built once per neighbour list (kept on the list object, which a rebuild replaces), and the
    scratch of the half-list passes on the workspace: kept pairs (j as int32, F), their count per
    row, m/rho, p/rho^2 and the accumulators (rows of all particles plus the chunks' spill rows).
    Reallocated only when a rebuilt list outgrows them (25% margin): an event, not a cost of the
    time loop; every evaluation rewrites what it reads."""
    half = getattr(nl, "_water_half", None)
    if half is None:
        hstart, hindex = neighbours.half_list(nl.start, nl.index, kind, targets, WATER_AND_WALL, WATER)
        half = (hstart, hindex) + tuple(neighbours.half_chunks(targets, hstart, hindex, kind, WATER,
                                                               water.HALF_CHUNKS))
        nl._water_half = half
    n = ws.p.shape[0]
    need = half[1].shape[0]
    rows = n + int(half[4][-1])
    buf = getattr(ws, "_water_half", None)
    if buf is None or buf[2].shape[0] != n or buf[0].shape[0] < need or buf[5].shape[0] < rows:
        room = int(need * 1.25) + 16
        acc_rows = n + int((rows - n) * 1.25) + 16
        buf = (np.empty(room, dtype=np.int32), np.empty(room), np.zeros(n, dtype=np.int64), np.empty(n),
               np.empty(n), np.empty((acc_rows, water.ACC_CONT)), np.empty((acc_rows, 3)))
        ws._water_half = buf
    return half, buf


def water_rates(P, cfg, nl, ws, g, damping, stats):
    """Fill ws.dv and ws.drho for the water layer (and the wall fields it needs)."""
    start, index = nl.start, nl.index
    h, box, per = cfg.h, nl.box, nl.periodic
    use_shepard, use_gradient = correction.correction_flags(cfg.correction)
    if "porosity" in ws.rate:   # Biot pore water (pore_water.py): eq. (8) on the intrinsic density rho_bar / n
        eos.pressure_from_intrinsic_density(P.rho, P.porosity, cfg.rho_water, cfg.p0, cfg.c0, P.kind, WATER,
                                            ws.p, ws.c)
    else:
        eos.pressure_from_density(P.rho, P.rho0, cfg.p0, cfg.c0, P.kind, WATER, ws.p, ws.c)
    boundary.extrapolate_wall_water(P.x, P.v, P.rho, ws.p, P.kind, P.normal, start, index, h, box, per,
                                    boundary.WATER_WALLS, WATER, g, P.rho0, cfg.p0, P.slip,
                                    ws.p, P.rho, ws.v_ext, ws.c, cfg.c0, boundary.wall_model_code(cfg.wall_model))
    targets = nl.members(WATER)
    if not SHARED_PAIRS:
        water.continuity_and_velocity_gradient(P.x, P.v, P.m, P.rho, P.kind, P.normal, targets, start, index, h,
                                               box, per, WATER, WATER_AND_WALL, IS_WALL, use_gradient, cfg.eig_min,
                                               ws.L, ws.regular, ws.drho, False, ws.grad_v)
        if use_gradient:
            stats["fallbacks"] += count_fallbacks(ws.regular, P.kind, WATER)
        water.water_momentum(P.x, P.v, ws.v_ext, P.m, P.rho, ws.p, P.kind, targets, start, index, h, box, per,
                             WATER, WATER_AND_WALL, ws.L, momentum_mode(cfg, use_gradient), ws.c, cfg.alpha,
                             cfg.beta, cfg.viscosity, ws.dv)
        add_body_force(ws.dv, P.v, P.kind, WATER, g, damping)
        return
    mode = momentum_mode(cfg, use_gradient)
    if HALF_PAIRS and mode != 3:
        (hstart, hindex, tb, own, soff, slen), (pair_j, pair_f, pair_n, vol, pr, acc, acc3) = \
            half_pairs(ws, nl, targets, P.kind)
        water.per_particle_ratios(P.m, P.rho, ws.p, vol, pr)
        water.continuity_half(P.x, P.v, P.m, vol, P.kind, P.normal, targets, hstart, hindex, h, box, per, WATER,
                              IS_WALL, use_gradient, tb, own, soff, slen, acc, pair_j, pair_f, pair_n)
        water.continuity_finish(targets, P.dim, own, soff, slen, acc, use_gradient, cfg.eig_min, ws.L, ws.regular,
                                ws.drho)
        if use_gradient:
            stats["fallbacks"] += count_fallbacks(ws.regular, P.kind, WATER)
        water.momentum_half(P.x, P.v, ws.v_ext, P.m, P.rho, pr, P.kind, targets, hstart, pair_j, pair_f, pair_n, h,
                            box, per, WATER, ws.L, mode, ws.c, cfg.alpha, cfg.beta, cfg.viscosity, tb, own, soff,
                            slen, acc3)
        water.momentum_finish(targets, own, soff, slen, acc3, ws.dv)
        add_body_force(ws.dv, P.v, P.kind, WATER, g, damping)
        return
    pair_j, pair_f, pair_n, vol, pr = pair_buffers(ws, nl)
    water.per_particle_ratios(P.m, P.rho, ws.p, vol, pr)
    # continuity keeps the pairs inside the support; momentum sums over exactly those (issue 15)
    water.continuity_pairs(P.x, P.v, P.m, vol, P.rho, P.kind, P.normal, targets, start, index, h, box, per, WATER,
                           WATER_AND_WALL, IS_WALL, use_gradient, cfg.eig_min, ws.L, ws.regular, ws.drho,
                           pair_j, pair_f, pair_n)
    if use_gradient:
        stats["fallbacks"] += count_fallbacks(ws.regular, P.kind, WATER)
    water.water_momentum_pairs(P.x, P.v, ws.v_ext, P.m, P.rho, pr, P.kind, targets, start, pair_j, pair_f, pair_n,
                               h, box, per, WATER, ws.L, momentum_mode(cfg, use_gradient), ws.c, cfg.alpha,
                               cfg.beta, cfg.viscosity, ws.dv)
    add_body_force(ws.dv, P.v, P.kind, WATER, g, damping)


# Registry attributes of the water rate function (fields.py, checkpoints): the water layer needs
# only the core fields, and is restored from a checkpoint by its type name.
water_rates.fields = ()
water_rates.describe = lambda: {"type": "water"}


def shepard_density_filter(P, cfg, nl, ws):
    """Re-initialise water density with the Shepard filter (eq. 20 applied to rho)."""
    correction.shepard_density(P.x, P.m, P.rho, P.kind, nl.start, nl.index, cfg.h, nl.box, nl.periodic,
                               WATER, WATER_AND_WALL, ws.rho_tmp)
    P.rho[:] = ws.rho_tmp
