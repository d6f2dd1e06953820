"""The skeleton's force evaluation as three pair passes (issue 15): the soil and coupling sums
of soil.py, coupling.py, correction.py and artificial_stress.py fused where they share pair
data, each pair's vector, root and kernel computed once per pass.

Same equations, same numbers: every sum is accumulated over the same neighbours, in the same
order, with the same floating-point operations as the one-idea-per-kernel passes
(``soil.soil_velocity_gradient``, ``soil.soil_momentum``, ``coupling.pore_pressure_at_soil``,
``coupling.other_layer_kernel_sum``, ``coupling.darcy_drag``, ``correction.correction_matrices``,
``soil.total_stress``, ``artificial_stress.artificial_stress``), which stay as the readable
reference: tests/test_soil_passes.py checks the fused evaluation against them to 0.0 (bit for
bit) when ``FAST_ARITHMETIC`` and ``HALF_PAIRS`` are False. By default passes 1 and 2 run as round-off variants
compiled with FMA contraction (and, pass 1, reciprocal multiplication): no re-association, so
the sums keep their order (``FAST_ARITHMETIC`` at the end of this module); tests/test_soil_passes.py
bounds the difference.

Order of one evaluation (soil.py ``SoilRates.__call__``):

1. ``skeleton_pass_1``, over all rows: soil rows get the pore pressure p_f (Shepard over their
   water neighbours, eqs. 3, 20), the drag's kernel sum S_i (the same sum's denominator), the
   correction matrix L_i (eq. 21, soil and wall neighbours), the total stress
   sigma_s = sigma' - (1 - n) p_f I (eq. 4) and the artificial stress R_i; water rows get S_i over
   their soil neighbours. V = m / rho, 1 / rho^2 and the water's V p / n come per particle from
   ``particle_ratios`` (called first), which passes 1 and 2 read per pair instead of dividing
   per pair. The pass keeps the pairs inside the support with their kernel
   quantity (F(r) = W'(r)/r for soil and wall neighbours, W for the other layer) in the slots of
   i's list row, so passes 2 and 3 neither visit the pairs beyond the support nor recompute a
   root or a kernel (a root only for the artificial stress's W where R_i + R_j != 0);
2. the wall extrapolation (soil_boundary.py, needs the soil's total stress);
3. ``skeleton_pass_2``, over soil rows: velocity gradient and continuity (eqs. 10, 6), momentum
   (eq. 11) and the Darcy drag on the soil (eqs. 16-17) in one neighbour loop (by default over
   the half list of the soil-soil pairs, ``HALF_PAIRS``: ``skeleton_pass_2_half`` + ``_finish``);
4. ``water_drag``, over water rows: the drag on the water (needs S_j of its soil neighbours).

Savings that keep the numbers: pairs beyond the support are skipped before the square root
(r^2 > (2h)^2 (1 + 1e-12): there W and grad W are exactly 0, so the skipped terms were +-0.0,
which leave a sum that starts at +0.0 unchanged); the artificial-stress factor
(W / W(dp))^n (a ``pow`` per pair) is evaluated only where R_i + R_j is not zero (otherwise
f^n (R_i + R_j) is the same signed zero whatever f^n is); R_i of a particle whose principal
stresses are both clearly compressive is written without the trigonometric eigen-decomposition
(``artificial_stress.artificial_stress_row``).
"""
from __future__ import annotations

import types

import numpy as np
from numba import njit, prange

from .artificial_stress import artificial_stress_row
from .correction import correction_from_moments
from .kernels import grad_factor, kernel_factor, w_value
from .kinds import SOIL, WATER
from .vec import pair_vector

# Pairs with r^2 above (2h)^2 (1 + CUT_MARGIN) have sqrt(r^2)/h >= 2 in floating point for sure
# (the margin is 1e4 times the rounding of r, r/h and (2h)^2), so W = grad W = 0 exactly there.
CUT_MARGIN = 1e-12


@njit(parallel=True, cache=True)
def kind_groups(start, index, kind, neighbour_kinds, grouped, n_a, n_b):
    """Each list row reordered by kind, once per neighbour list: its skeleton neighbours
    (``neighbour_kinds``, soil and walls, not water) first, then its water neighbours, each
    group in list order (``n_a[i]``, ``n_b[i]`` entries; other kinds dropped).

    Pass 1 sums the skeleton's moments over the first group and the pore pressure over the
    second: separate accumulators, so each sum sees the same terms in the same order as over the
    mixed list, but without a branch on the neighbour's kind per entry (the kinds alternate in
    cell order: a coin toss for the branch predictor) and, for water rows, without the entries
    of other kinds."""
    for i in prange(start.shape[0] - 1):
        c = start[i]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            kj = kind[j]
            if kj != WATER and neighbour_kinds[kj]:
                grouped[c] = j
                c += 1
        n_a[i] = c - start[i]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if kind[j] == WATER:
                grouped[c] = j
                c += 1
        n_b[i] = c - start[i] - n_a[i]


@njit(parallel=True, cache=True)
def particle_ratios(m, rho, p, porosity, kind, with_water, vol, inv_rho2, pw):
    """Per row, before pass 1: ``vol`` = m / rho, ``inv_rho2`` = 1 / rho^2 and, on water rows
    (``with_water``), ``pw`` = (m / rho) p / n, the pore-pressure term of a water neighbour.

    The same IEEE operations, in the same order, as the per-pair expressions they replace in
    pass 1 (``m[j] / rho[j] * w``, ``vj * p[j] / porosity[j] * w`` evaluate left to right), so
    the sums keep their bits; pass 1 then divides per pair only where the kernel needs it.
    """
    for i in prange(m.shape[0]):
        vi = m[i] / rho[i]
        vol[i] = vi
        inv_rho2[i] = 1.0 / (rho[i] * rho[i])
        if with_water and kind[i] == WATER:
            pw[i] = vi * p[i] / porosity[i]


@njit(parallel=True, cache=True)
def skeleton_pass_1(x, m, rho, p, porosity, stress, kind, start, grouped, n_a, n_b, h, box, periodic,
                    with_water, use_shepard, use_gradient, eig_min, art_eps,
                    L, regular, pore, S, sig, R, vol, pw, pair_j, pair_k, n_front, n_back):
    """Per-row quantities of the skeleton before the walls are filled (module docstring, 1).

    Soil rows: ``pore`` (p_f = sum_w V_w (p_w / n_w) W / sum_w V_w W, 0 without water
    neighbours; ``p`` is the water layer's partial stress n p_f), ``S`` (sum_w V_w W, 1 if
    zero; with ``use_shepard``), ``L``/``regular`` (with ``use_gradient``), ``sig`` and ``R``.
    Water rows: ``S`` = sum over soil neighbours (with ``use_shepard``). Other rows: S = 1,
    R = 0. Without water (``with_water`` False) ``pore`` is 0 on every row. Reads ``vol`` and
    ``pw`` (``particle_ratios``, called before) and the list grouped by kind (``kind_groups``:
    ``grouped``, ``n_a``, ``n_b``).

    The pairs inside the support are kept for the later passes in the slots of i's list row
    (``pair_j``: j, ``pair_k``: the kernel quantity): a soil row keeps its soil and wall
    neighbours with F(r) = W'(r)/r != 0 from the front (``n_front[i]`` of them, list order), its
    water neighbours with W != 0 from the back (``n_back[i]``, list order read backwards); a
    water row keeps its soil neighbours with W != 0 from the front (with ``with_water``).
    The half-list form (soil-soil pairs once, ``HALF_PAIRS``) is ``skeleton_pass_1_half``.
    """
    n = x.shape[0]
    ad = kernel_factor(h, 2)
    r2cut = 4.0 * h * h * (1.0 + CUT_MARGIN)
    shepard = with_water and use_shepard
    for i in prange(n):
        ki = kind[i]
        n_front[i] = 0
        n_back[i] = 0
        if ki != SOIL:
            R[i, 0] = 0.0
            R[i, 1] = 0.0
            R[i, 2] = 0.0
            if not with_water:
                pore[i] = 0.0
            elif ki == WATER:
                s = 0.0
                c = 0
                for q in range(start[i], start[i] + n_a[i]):
                    j = grouped[q]
                    if kind[j] != SOIL:
                        continue
                    dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
                    if r2 > r2cut:
                        continue
                    w = w_value(np.sqrt(r2), h, ad)
                    s += vol[j] * w
                    if w != 0.0:
                        pair_j[start[i] + c] = j
                        pair_k[start[i] + c] = w
                        c += 1
                n_front[i] = c
                if shepard:
                    S[i] = s if s > 0.0 else 1.0
            elif shepard:
                S[i] = 1.0
            continue
        num = 0.0
        den = 0.0
        axx = 0.0
        axy = 0.0
        ayy = 0.0
        cf = 0
        cb = 0
        last = start[i + 1] - 1
        for q in range(start[i], start[i] + n_a[i]):
            j = grouped[q]
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
            if r2 > r2cut:
                continue
            gf = grad_factor(np.sqrt(r2), h, ad)
            if gf == 0.0:
                continue
            pair_j[start[i] + cf] = j
            pair_k[start[i] + cf] = gf
            cf += 1
            if use_gradient:
                f = gf * m[j] / rho[j]
                # A = sum V_j grad W (x) (x_j - x_i), grad W = f x_ij, x_j - x_i = -x_ij
                axx -= f * dx * dx
                axy -= f * dx * dy
                ayy -= f * dy * dy
        if with_water:
            b0 = start[i] + n_a[i]
            for q in range(b0, b0 + n_b[i]):
                j = grouped[q]
                dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
                if r2 > r2cut:
                    continue
                w = w_value(np.sqrt(r2), h, ad)
                num += pw[j] * w
                den += vol[j] * w
                if w != 0.0:
                    pair_j[last - cb] = j
                    pair_k[last - cb] = w
                    cb += 1
        n_front[i] = cf
        n_back[i] = cb
        if use_gradient:
            regular[i] = correction_from_moments(axx, axy, 0.0, ayy, 0.0, 0.0, 2, eig_min, L, i)
        if with_water:
            pore[i] = num / den if den > 0.0 else 0.0
            if use_shepard:
                S[i] = den if den > 0.0 else 1.0
        else:
            pore[i] = 0.0
        pp = (1.0 - porosity[i]) * pore[i]
        sxx = stress[i, 0] - pp
        syy = stress[i, 1] - pp
        sxy = stress[i, 2]
        sig[i, 0] = sxx
        sig[i, 1] = syy
        sig[i, 2] = sxy
        sig[i, 3] = stress[i, 3] - pp
        r0, r1, r2_ = artificial_stress_row(sxx, syy, sxy, rho[i], art_eps)
        R[i, 0] = r0
        R[i, 1] = r1
        R[i, 2] = r2_


# The half list of pass 1 (issue 15, with HALF_PAIRS): the moments of the correction matrix
# (eq. 9 in 2D) are even in x_ij: row i adds -F V_j x_ij (x) x_ij, row j -F V_i x_ij (x) x_ij, the
# same product x_ij (x) x_ij (x_ji = -x_ij exactly). Each soil-soil pair is visited once, by its
# lower row (the other row skips it before its distance); the rows' chunks are those of pass 2
# (neighbours.half_chunks), spills added in chunk order: deterministic on any thread count. The
# wall neighbours, the water sums, pore, sig and R stay gathers of the row.
@njit(parallel=True, cache=True)
def skeleton_pass_1_half(x, m, rho, p, porosity, stress, kind, start, grouped, n_a, n_b, h, box, periodic,
                         with_water, use_shepard, use_gradient, eig_min, art_eps,
                         L, regular, pore, S, sig, R, vol, pw, pair_j, pair_k, n_front, n_back,
                         targets, tb, own, soff, slen, acc):
    """``skeleton_pass_1`` with ``half`` True, the soil-soil moments over the half list (into
    acc's columns 0-2, then L/regular per soil row)."""
    n = x.shape[0]
    ad = kernel_factor(h, 2)
    r2cut = 4.0 * h * h * (1.0 + CUT_MARGIN)
    shepard = with_water and use_shepard
    for i in prange(n):
        ki = kind[i]
        if ki == SOIL:
            continue
        n_front[i] = 0
        n_back[i] = 0
        R[i, 0] = 0.0
        R[i, 1] = 0.0
        R[i, 2] = 0.0
        if not with_water:
            pore[i] = 0.0
        elif ki == WATER:
            s = 0.0
            c = 0
            for q in range(start[i], start[i] + n_a[i]):
                j = grouped[q]
                if kind[j] != SOIL:
                    continue
                dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
                if r2 > r2cut:
                    continue
                w = w_value(np.sqrt(r2), h, ad)
                s += vol[j] * w
                if w != 0.0:
                    pair_j[start[i] + c] = j
                    pair_k[start[i] + c] = w
                    c += 1
            n_front[i] = c
            if shepard:
                S[i] = s if s > 0.0 else 1.0
        elif shepard:
            S[i] = 1.0
    nchunk = tb.shape[0] - 1
    for ch in prange(nchunk):
        if use_gradient:
            for r in range(own[ch], own[ch + 1]):
                acc[r, 0] = 0.0
                acc[r, 1] = 0.0
                acc[r, 2] = 0.0
            for r in range(n + soff[ch], n + soff[ch] + slen[ch]):
                acc[r, 0] = 0.0
                acc[r, 1] = 0.0
                acc[r, 2] = 0.0
        top = own[ch + 1]
        sbase = n + soff[ch] - top
        for t in range(tb[ch], tb[ch + 1]):
            i = targets[t]
            num = 0.0
            den = 0.0
            axx = 0.0
            axy = 0.0
            ayy = 0.0
            if use_gradient:
                axx = acc[i, 0]
                axy = acc[i, 1]
                ayy = acc[i, 2]
            voli = m[i] / rho[i]
            cf = 0
            cb = 0
            last = start[i + 1] - 1
            for q in range(start[i], start[i] + n_a[i]):
                j = grouped[q]
                soil_j = kind[j] == SOIL
                if soil_j and j < i:
                    continue          # the pair is the lower row's
                dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
                if r2 > r2cut:
                    continue
                gf = grad_factor(np.sqrt(r2), h, ad)
                if gf == 0.0:
                    continue
                pair_j[start[i] + cf] = j
                pair_k[start[i] + cf] = gf
                cf += 1
                if use_gradient:
                    f = gf * m[j] / rho[j]
                    axx -= f * dx * dx
                    axy -= f * dx * dy
                    ayy -= f * dy * dy
                    if soil_j:
                        fi = gf * voli
                        row = j if j < top else sbase + j
                        acc[row, 0] -= fi * dx * dx
                        acc[row, 1] -= fi * dx * dy
                        acc[row, 2] -= fi * dy * dy
            if with_water:
                b0 = start[i] + n_a[i]
                for q in range(b0, b0 + n_b[i]):
                    j = grouped[q]
                    dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
                    if r2 > r2cut:
                        continue
                    w = w_value(np.sqrt(r2), h, ad)
                    num += pw[j] * w
                    den += vol[j] * w
                    if w != 0.0:
                        pair_j[last - cb] = j
                        pair_k[last - cb] = w
                        cb += 1
            n_front[i] = cf
            n_back[i] = cb
            if use_gradient:
                acc[i, 0] = axx
                acc[i, 1] = axy
                acc[i, 2] = ayy
            if with_water:
                pore[i] = num / den if den > 0.0 else 0.0
                if use_shepard:
                    S[i] = den if den > 0.0 else 1.0
            else:
                pore[i] = 0.0
            pp = (1.0 - porosity[i]) * pore[i]
            sxx = stress[i, 0] - pp
            syy = stress[i, 1] - pp
            sxy = stress[i, 2]
            sig[i, 0] = sxx
            sig[i, 1] = syy
            sig[i, 2] = sxy
            sig[i, 3] = stress[i, 3] - pp
            r0, r1, r2_ = artificial_stress_row(sxx, syy, sxy, rho[i], art_eps)
            R[i, 0] = r0
            R[i, 1] = r1
            R[i, 2] = r2_
    if use_gradient:
        for t in prange(targets.shape[0]):
            i = targets[t]
            axx = acc[i, 0]
            axy = acc[i, 1]
            ayy = acc[i, 2]
            for ch in range(slen.shape[0]):
                r = i - own[ch + 1]
                if 0 <= r < slen[ch]:
                    row = n + soff[ch] + r
                    axx += acc[row, 0]
                    axy += acc[row, 1]
                    ayy += acc[row, 2]
            regular[i] = correction_from_moments(axx, axy, 0.0, ayy, 0.0, 0.0, 2, eig_min, L, i)


@njit(parallel=True, cache=True)
def skeleton_pass_2(x, v, v_ext, m, rho, vol, inv_rho2, sig, R, porosity, S, kind, targets, start, pair_j, pair_k,
                    n_front, n_back, h, box, periodic, is_wall, L, use_gradient, mode, c_sig, alpha, beta, art_n,
                    w_dp, with_water, c_drag, use_shepard, grad_v, drho, dv, drag):
    """Velocity gradient and continuity (eqs. 10, 6), momentum without body forces (eq. 11) and,
    ``with_water``, the drag on the soil (eqs. 16-17, into ``drag``) for the soil ``targets``.

    The equations and ``mode`` are those of ``soil.soil_velocity_gradient``,
    ``soil.soil_momentum`` and ``coupling.darcy_drag``; v~ (``v_ext``) in the first two, the
    particles' own ``v`` in the drag.
    """
    ad = kernel_factor(h, 2)
    eta2 = 0.01 * h * h
    for t in prange(targets.shape[0]):
        i = targets[t]
        gxx = gxy = gyx = gyy = 0.0
        ax_sum = 0.0
        ay_sum = 0.0
        drx = 0.0
        dry = 0.0
        vix = v_ext[i, 0]
        viy = v_ext[i, 1]
        uix = v[i, 0]
        uiy = v[i, 1]
        rhoi = rho[i]
        ri2 = inv_rho2[i]
        sixx = sig[i, 0]
        siyy = sig[i, 1]
        sixy = sig[i, 2]
        ri0 = R[i, 0]
        ri1 = R[i, 1]
        ri2_ = R[i, 2]
        l00 = L[i, 0, 0]
        l01 = L[i, 0, 1]
        l10 = L[i, 1, 0]
        l11 = L[i, 1, 1]
        si = S[i]
        nn = porosity[i]
        if with_water:
            last = start[i + 1] - 1
            for c in range(n_back[i]):
                j = pair_j[last - c]
                w = pair_k[last - c]
                if use_shepard:
                    w = w / (0.5 * (si + S[j]))
                cc = vol[j] * nn * nn * c_drag * w
                drx += cc * (v[j, 0] - uix)
                dry += cc * (v[j, 1] - uiy)
        for q in range(start[i], start[i] + n_front[i]):
            j = pair_j[q]
            f = pair_k[q]
            kj = kind[j]
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
            volj = vol[j]
            ejx = v_ext[j, 0]
            ejy = v_ext[j, 1]
            # strain rate (eq. 10), L_i applied after the loop
            ux = ejx - vix
            uy = ejy - viy
            gxx += volj * ux * f * dx
            gxy += volj * ux * f * dy
            gyx += volj * uy * f * dx
            gyy += volj * uy * f * dy
            # momentum (eq. 11)
            if mode == 0:
                gix = f * dx
                giy = f * dy
                gjx = gix
                gjy = giy
            else:
                six = l00 * dx + l01 * dy
                siy = l10 * dx + l11 * dy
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
            if is_wall[kj]:
                mj = volj * rhoi            # wall acts as soil of particle i's density
                rj2 = ri2
                rhoj = rhoi
            else:
                mj = m[j]
                rhoj = rho[j]
                rj2 = inv_rho2[j]
            vr = (vix - ejx) * dx + (viy - ejy) * dy
            # Monaghan's Pi_ij without a branch (approaching or not is a coin toss for the branch
            # predictor): for vr >= 0, min(vr, 0) = +-0 makes mu_ij +-0 and Pi_ij exactly +0.0,
            # the value the branch gave; for vr < 0 the same operations as before
            mu_ij = h * min(vr, 0.0) / (r2 + eta2)
            pi_ij = (-alpha * c_sig * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rhoj))
            rs0 = ri0 + R[j, 0]
            rs1 = ri1 + R[j, 1]
            rs2 = ri2_ + R[j, 2]
            fa = 0.0
            if art_n > 0.0 and (rs0 != 0.0 or rs1 != 0.0 or rs2 != 0.0):
                fa = (w_value(np.sqrt(r2), h, ad) / w_dp) ** art_n
            rxx = fa * rs0
            ryy = fa * rs1
            rxy = fa * rs2
            ax = (sixx * gix + sixy * giy) * ri2 + (sig[j, 0] * gjx + sig[j, 2] * gjy) * rj2 \
                + rxx * gx + rxy * gy - pi_ij * gx
            ay = (sixy * gix + siyy * giy) * ri2 + (sig[j, 2] * gjx + sig[j, 1] * gjy) * rj2 \
                + rxy * gx + ryy * gy - pi_ij * gy
            ax_sum += mj * ax
            ay_sum += mj * ay
        if use_gradient:
            # grad_v = G L_i^T
            g00 = gxx * l00 + gxy * l01
            g01 = gxx * l10 + gxy * l11
            g10 = gyx * l00 + gyy * l01
            g11 = gyx * l10 + gyy * l11
        else:
            g00, g01, g10, g11 = gxx, gxy, gyx, gyy
        grad_v[i, 0, 0] = g00
        grad_v[i, 0, 1] = g01
        grad_v[i, 1, 0] = g10
        grad_v[i, 1, 1] = g11
        drho[i] = -rhoi * (g00 + g11)
        dv[i, 0] = ax_sum
        dv[i, 1] = ay_sum
        if with_water:
            drag[i, 0] = drx / rhoi
            drag[i, 1] = dry / rhoi


# The half list of pass 2 (issue 15, docs/performance.md). For a soil-soil pair the terms of
# eqs. 10 and 11 are exactly antisymmetric in modes 0-2: with x_ji = -x_ij and the same F(r),
# B = (v_j - v_i) (x) F x_ij is the same for both rows (G_i += V_j B, G_j += V_i B) and the
# momentum's pair factor A (stress divergence sigma_i/rho_i^2 g_i + sigma_j/rho_j^2 g_j with
# g_i = F L_i x_ij, g_j = F L_j x_ij in the compatible form, the artificial stress and Pi_ij on
# (g_i + g_j)/2) changes sign exactly (dv_i += m_j A, dv_j -= m_i A). Mode 3 (L_i on both sides)
# is not antisymmetric and keeps the gather pass. Each pair is evaluated once, by its lower row;
# the rows are split into HALF_CHUNKS fixed chunks (neighbours.half_chunks, as water.py): a chunk
# adds to rows beyond its own range in its spill rows, which skeleton_pass_2_finish adds in chunk
# order, so the sums do not depend on the thread count. Walls and the drag stay gathers.
HALF_PAIRS = True
HALF_CHUNKS = 8
ACC_SOIL = 6   # acc columns: G (xx, xy, yx, yy), dv (x, y)


@njit(parallel=True, cache=True)
def skeleton_pass_2_half(x, v, v_ext, m, rho, vol, inv_rho2, sig, R, porosity, S, kind, targets, start, pair_j,
                         pair_k, n_front, n_back, h, box, periodic, is_wall, L, mode, c_sig, alpha, beta, art_n,
                         w_dp, with_water, c_drag, use_shepard, tb, own, soff, slen, acc, drag):
    """The sums of ``skeleton_pass_2`` (modes 0-2) over the half list pass 1 kept with ``half``,
    into ``acc`` (``skeleton_pass_2_finish`` writes grad_v, drho and dv); the drag on the soil
    rows into ``drag`` as ``skeleton_pass_2`` does."""
    n = x.shape[0]
    ad = kernel_factor(h, 2)
    eta2 = 0.01 * h * h
    nchunk = tb.shape[0] - 1
    for ch in prange(nchunk):
        for r in range(own[ch], own[ch + 1]):
            for k in range(ACC_SOIL):
                acc[r, k] = 0.0
        for r in range(n + soff[ch], n + soff[ch] + slen[ch]):
            for k in range(ACC_SOIL):
                acc[r, k] = 0.0
        top = own[ch + 1]
        sbase = n + soff[ch] - top
        for t in range(tb[ch], tb[ch + 1]):
            i = targets[t]
            gxx = acc[i, 0]
            gxy = acc[i, 1]
            gyx = acc[i, 2]
            gyy = acc[i, 3]
            ax_sum = acc[i, 4]
            ay_sum = acc[i, 5]
            drx = 0.0
            dry = 0.0
            vix = v_ext[i, 0]
            viy = v_ext[i, 1]
            uix = v[i, 0]
            uiy = v[i, 1]
            rhoi = rho[i]
            ri2 = inv_rho2[i]
            sixx = sig[i, 0]
            siyy = sig[i, 1]
            sixy = sig[i, 2]
            ri0 = R[i, 0]
            ri1 = R[i, 1]
            ri2_ = R[i, 2]
            l00 = L[i, 0, 0]
            l01 = L[i, 0, 1]
            l10 = L[i, 1, 0]
            l11 = L[i, 1, 1]
            voli = vol[i]
            mi = m[i]
            si = S[i]
            nn = porosity[i]
            if with_water:
                last = start[i + 1] - 1
                for c in range(n_back[i]):
                    j = pair_j[last - c]
                    w = pair_k[last - c]
                    if use_shepard:
                        w = w / (0.5 * (si + S[j]))
                    cc = vol[j] * nn * nn * c_drag * w
                    drx += cc * (v[j, 0] - uix)
                    dry += cc * (v[j, 1] - uiy)
                drag[i, 0] = drx / rhoi
                drag[i, 1] = dry / rhoi
            for q in range(start[i], start[i] + n_front[i]):
                j = pair_j[q]
                f = pair_k[q]
                kj = kind[j]
                dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, 2)
                volj = vol[j]
                ejx = v_ext[j, 0]
                ejy = v_ext[j, 1]
                ux = ejx - vix
                uy = ejy - viy
                bxx = ux * f * dx
                bxy = ux * f * dy
                byx = uy * f * dx
                byy = uy * f * dy
                gxx += volj * bxx
                gxy += volj * bxy
                gyx += volj * byx
                gyy += volj * byy
                if mode == 0:
                    gix = f * dx
                    giy = f * dy
                    gjx = gix
                    gjy = giy
                else:
                    six = l00 * dx + l01 * dy
                    siy = l10 * dx + l11 * dy
                    sjx = L[j, 0, 0] * dx + L[j, 0, 1] * dy
                    sjy = L[j, 1, 0] * dx + L[j, 1, 1] * dy
                    if mode == 1:
                        gix = f * six
                        giy = f * siy
                        gjx = f * sjx
                        gjy = f * sjy
                    else:
                        gix = 0.5 * f * (six + sjx)
                        giy = 0.5 * f * (siy + sjy)
                        gjx = gix
                        gjy = giy
                gx = 0.5 * (gix + gjx)
                gy = 0.5 * (giy + gjy)
                wall = is_wall[kj]
                if wall:
                    mj = volj * rhoi
                    rj2 = ri2
                    rhoj = rhoi
                else:
                    mj = m[j]
                    rhoj = rho[j]
                    rj2 = inv_rho2[j]
                vr = (vix - ejx) * dx + (viy - ejy) * dy
                mu_ij = h * min(vr, 0.0) / (r2 + eta2)
                pi_ij = (-alpha * c_sig * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rhoj))
                rs0 = ri0 + R[j, 0]
                rs1 = ri1 + R[j, 1]
                rs2 = ri2_ + R[j, 2]
                fa = 0.0
                if art_n > 0.0 and (rs0 != 0.0 or rs1 != 0.0 or rs2 != 0.0):
                    fa = (w_value(np.sqrt(r2), h, ad) / w_dp) ** art_n
                rxx = fa * rs0
                ryy = fa * rs1
                rxy = fa * rs2
                ax = (sixx * gix + sixy * giy) * ri2 + (sig[j, 0] * gjx + sig[j, 2] * gjy) * rj2 \
                    + rxx * gx + rxy * gy - pi_ij * gx
                ay = (sixy * gix + siyy * giy) * ri2 + (sig[j, 2] * gjx + sig[j, 1] * gjy) * rj2 \
                    + rxy * gx + ryy * gy - pi_ij * gy
                ax_sum += mj * ax
                ay_sum += mj * ay
                if not wall:
                    row = j if j < top else sbase + j
                    acc[row, 0] += voli * bxx
                    acc[row, 1] += voli * bxy
                    acc[row, 2] += voli * byx
                    acc[row, 3] += voli * byy
                    acc[row, 4] -= mi * ax
                    acc[row, 5] -= mi * ay
            acc[i, 0] = gxx
            acc[i, 1] = gxy
            acc[i, 2] = gyx
            acc[i, 3] = gyy
            acc[i, 4] = ax_sum
            acc[i, 5] = ay_sum


@njit(parallel=True, cache=True)
def skeleton_pass_2_finish(targets, rho, own, soff, slen, acc, L, use_gradient, grad_v, drho, dv):
    """grad_v, drho and dv of the soil rows from the sums of ``skeleton_pass_2_half`` (spills added
    in chunk order), as ``skeleton_pass_2`` forms them."""
    n = rho.shape[0]
    for t in prange(targets.shape[0]):
        i = targets[t]
        for ch in range(slen.shape[0]):
            r = i - own[ch + 1]
            if 0 <= r < slen[ch]:
                row = n + soff[ch] + r
                for k in range(ACC_SOIL):
                    acc[i, k] += acc[row, k]
        gxx = acc[i, 0]
        gxy = acc[i, 1]
        gyx = acc[i, 2]
        gyy = acc[i, 3]
        if use_gradient:
            l00 = L[i, 0, 0]
            l01 = L[i, 0, 1]
            l10 = L[i, 1, 0]
            l11 = L[i, 1, 1]
            g00 = gxx * l00 + gxy * l01
            g01 = gxx * l10 + gxy * l11
            g10 = gyx * l00 + gyy * l01
            g11 = gyx * l10 + gyy * l11
        else:
            g00, g01, g10, g11 = gxx, gxy, gyx, gyy
        grad_v[i, 0, 0] = g00
        grad_v[i, 0, 1] = g01
        grad_v[i, 1, 0] = g10
        grad_v[i, 1, 1] = g11
        drho[i] = -rho[i] * (g00 + g11)
        dv[i, 0] = acc[i, 4]
        dv[i, 1] = acc[i, 5]


@njit(parallel=True, cache=True)
def water_drag(v, vol, rho, porosity, kind, start, pair_j, pair_k, n_front, c_drag, use_shepard, S, drag):
    """Drag acceleration on the water rows (eqs. 16-17, ``coupling.darcy_drag``) over the soil
    pairs pass 1 kept; 0 on rows that are neither water nor soil; soil rows untouched
    (``skeleton_pass_2`` fills them)."""
    n = v.shape[0]
    for i in prange(n):
        ki = kind[i]
        if ki == SOIL:
            continue
        drag[i, 0] = 0.0
        drag[i, 1] = 0.0
        if ki != WATER:
            continue
        vix = v[i, 0]
        viy = v[i, 1]
        si = S[i]
        ax = 0.0
        ay = 0.0
        for q in range(start[i], start[i] + n_front[i]):
            j = pair_j[q]
            w = pair_k[q]
            if use_shepard:
                w = w / (0.5 * (si + S[j]))
            nn = porosity[j]
            c = vol[j] * nn * nn * c_drag * w
            ax += c * (v[j, 0] - vix)
            ay += c * (v[j, 1] - viy)
        ri = rho[i]
        drag[i, 0] = ax / ri
        drag[i, 1] = ay / ri


# Round-off variants of passes 1 and 2 (issue 15, docs/performance.md): the same source compiled
# with LLVM allowed to fuse a multiply and an add into one FMA ('contract', both passes) and to
# replace a division by a loop-invariant by a multiplication with its reciprocal ('arcp', pass 1:
# r / h and the kernel's 1 / h). Each contracted or reciprocal operation rounds once instead of
# twice, so results differ from the exact kernels by round-off (tests/test_soil_passes.py bounds
# it against reference_call); no re-association ('reassoc' is not set), so every sum still
# adds its terms in list order. False: the exact passes, bit for bit the reference kernels.
FAST_ARITHMETIC = True


def _variant(dispatcher, name, flags):
    """``dispatcher``'s Python function compiled again under ``name`` with fastmath ``flags``
    (its own name, so numba's cache keeps the two builds apart)."""
    py = dispatcher.py_func
    code = py.__code__.replace(co_name=name, co_qualname=name)
    fn = types.FunctionType(code, py.__globals__, name, py.__defaults__, py.__closure__)
    fn.__qualname__ = name
    fn.__module__ = py.__module__
    fn.__doc__ = py.__doc__
    return njit(parallel=True, cache=True, fastmath=flags)(fn)


skeleton_pass_1_fast = _variant(skeleton_pass_1, "skeleton_pass_1_fast", {"arcp", "contract"})
skeleton_pass_2_fast = _variant(skeleton_pass_2, "skeleton_pass_2_fast", {"contract"})
skeleton_pass_2_half_fast = _variant(skeleton_pass_2_half, "skeleton_pass_2_half_fast", {"contract"})
skeleton_pass_1_half_fast = _variant(skeleton_pass_1_half, "skeleton_pass_1_half_fast", {"arcp", "contract"})


def pair_passes():
    """(pass 1, pass 2) as ``FAST_ARITHMETIC`` selects."""
    if FAST_ARITHMETIC:
        return skeleton_pass_1_fast, skeleton_pass_2_fast
    return skeleton_pass_1, skeleton_pass_2


def half_pass():
    """The half-list pass 2 as ``FAST_ARITHMETIC`` selects (used when ``HALF_PAIRS``, modes 0-2)."""
    return skeleton_pass_2_half_fast if FAST_ARITHMETIC else skeleton_pass_2_half


def half_pass_1():
    """The half-list pass 1 as ``FAST_ARITHMETIC`` selects (used when ``HALF_PAIRS``, modes 0-2)."""
    return skeleton_pass_1_half_fast if FAST_ARITHMETIC else skeleton_pass_1_half
