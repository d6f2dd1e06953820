"""Water layer: continuity, strain rate, viscous stress and momentum (paper eqs. 6, 7, 9, 10).

- Continuity (6):  d rho_i/dt = sum_j m_j (v_i - v_j) . grad~ W_ij
- Strain rate (10): eps_dot_i = sym( sum_j V_j (v_j - v_i) (x) grad~ W_ij )
- Stress (9), tension positive:  sigma_i = -p_i I + 2 mu (eps_dot_i - tr(eps_dot_i)/3 I)
  (p from eq. 8 is zero at the free surface; the constant p0 of eq. 9 is left out because in
  the symmetric momentum sum a uniform background pressure pushes free-surface particles out)
- Momentum (7):  dv_i/dt = sum_j m_j (sigma_i/rho_i^2 + sigma_j/rho_j^2 - Pi_ij I) . grad~ W_ij + g
  with Monaghan's artificial viscosity Pi_ij (Monaghan 1992). The divergence of the viscous
  part of (9), mu lap(v) + mu/3 grad(div v), is discretised as Morris et al. (1997) do for
  mu lap(v) (div v ~ 0 in weakly compressible flow): nesting two SPH first derivatives
  (strain rate, then stress divergence) cannot see the even/odd particle mode, which a
  Poiseuille test showed growing to 25% of u_max. The velocity gradient behind eq. (10) is
  available from the continuity pass on request (``want_grad_v``).

grad~ is grad W with the kernel gradient correction when it is switched on: L_i grad_i W_ij
in continuity and strain rate (exact velocity gradient of linear fields; wall neighbours in
continuity: the velocity jump split along the wall normal, see the pass's docstring), and in
the momentum sum by default the compatible form, L_i on i's side and L_j on j's side (Bonet &
Lok 1999), which keeps the pair forces equal and opposite so momentum is conserved and the
wall carries exactly the weight of the water. The sums run over water and wall neighbours
(``neighbour_kinds``).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .correction import correction_from_moments
from .kernels import grad_factor, kernel_factor
from .vec import load3, matvec, pair_vector


# fastmath: lets LLVM contract and reorder the per-pair arithmetic (measured -26% here); the
# result is still deterministic for a given build and thread count.
@njit(parallel=True, cache=True, fastmath=True)
def continuity_and_velocity_gradient(x, v, m, rho, kind, normal, targets, start, index, h, box, periodic,
                                     layer, neighbour_kinds, is_wall, use_correction, eig_min,
                                     L, regular, drho, want_grad_v, grad_v):
    """Correction matrix L_i (eq. 21, when on), drho (eq. 6) and grad v (eq. 10) in one pass.

    ``targets`` lists the particles of ``layer`` (``NeighbourList.members``): looping over them
    rather than over all particles gives each thread an equal share of the work (in the 3D
    dam break the walls made the two halves of the cell-sorted index range 41/59% of the pairs).

    L_i only needs particle i's own neighbours, so it is built in the same loop as the
    uncorrected sums and applied afterwards: sum_j (..) (x) L_i grad W = (sum_j (..) (x) grad W) L_i^T
    (L_i from ``correction.correction_from_moments``, the one build of L_i).

    Wall neighbours (``is_wall[kind[j]]``, outward unit normal ``normal[j]``) take part in L_i,
    and their continuity term is split along the wall normal n, u = v_j - v_i = u_n n + u_t:

        m_j [ u_n (n . L_i n) (n . grad W)  +  l_t u_t . grad W ],   l_t = (tr L_i - n . L_i n) / (d - 1),

    each part of the jump corrected only along its own direction: the normal part by L_i's
    normal-normal entry, the tangential part by the mean of L_i's tangential entries. A no-slip
    wall's velocity is not a sample of a smooth field: the tangential velocity jumps from the
    water's to the wall's across dx/2, and any off-diagonal coupling of that jump through L_i
    (to the normal kernel gradient, whose sum over the wall particles does not cancel, or, near
    an edge or corner, to the other tangential direction) is a spurious divergence. In the thin
    tongue of a dam break it lowered the density and pulled water through the floor
    (docs/sph_core.md, ``dam_break_leak_2d``). On an axis-aligned wall this is the diagonal of
    L_i used before (in 3D with the two tangential entries averaged); unlike the diagonal it is
    defined by the wall's normal, so it is the same on a wall of any slope (exact for a linear
    field on a tilted film, ``verification/cases/wall_film.py``). Water neighbours and the
    velocity gradient use all of L_i.
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    inv_tangential = 1.0 / (dim - 1)
    for t in prange(targets.shape[0]):   # the layer's particles only: equal work per thread
        i = targets[t]
        if kind[i] != layer:
            continue
        # A = sum V_j grad W (x) (x_j - x_i) (symmetric), G = sum V_j (v_j - v_i) (x) grad W,
        # and the continuity sum C = sum m_j (v_j - v_i) (x) grad W (walls: the split above).
        axx = axy = axz = ayy = ayz = azz = 0.0
        gxx = gxy = gxz = gyx = gyy = gyz = gzx = gzy = gzz = 0.0
        cxx = cxy = cxz = cyx = cyy = cyz = czx = czy = czz = 0.0
        tt = 0.0      # walls' tangential terms, multiplied by tr L_i
        vix, viy, viz = load3(v, i, dim)
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            f = grad_factor(np.sqrt(r2), h, ad)
            if f == 0.0:
                continue
            mj = m[j]
            vol = mj / rho[j]
            wx, wy, wz = f * dx, f * dy, f * dz     # grad_i W_ij
            vjx, vjy, vjz = load3(v, j, dim)
            ux, uy, uz = vjx - vix, vjy - viy, vjz - viz
            axx -= vol * wx * dx
            axy -= vol * wx * dy
            axz -= vol * wx * dz
            ayy -= vol * wy * dy
            ayz -= vol * wy * dz
            azz -= vol * wz * dz
            if want_grad_v:
                gxx += vol * ux * wx
                gxy += vol * ux * wy
                gxz += vol * ux * wz
                gyx += vol * uy * wx
                gyy += vol * uy * wy
                gyz += vol * uy * wz
                gzx += vol * uz * wx
                gzy += vol * uz * wy
                gzz += vol * uz * wz
            if use_correction and is_wall[kind[j]]:
                # m_j [u_n wn n (x) n + (u_t . grad W) (I - n (x) n) / (d - 1)], contracted with
                # L_i after the loop (its identity part through tr L_i); with L_i = I: u . grad W
                nx, ny, nz = load3(normal, j, dim)
                un = ux * nx + uy * ny + uz * nz
                wn = wx * nx + wy * ny + wz * nz
                ut = mj * (ux * wx + uy * wy + uz * wz - un * wn) * inv_tangential
                cn = mj * un * wn - ut
                tt += ut
                cxx += cn * nx * nx
                cxy += cn * nx * ny
                cxz += cn * nx * nz
                cyx += cn * ny * nx
                cyy += cn * ny * ny
                cyz += cn * ny * nz
                czx += cn * nz * nx
                czy += cn * nz * ny
                czz += cn * nz * nz
                continue
            cxx += mj * ux * wx
            cxy += mj * ux * wy
            cxz += mj * ux * wz
            cyx += mj * uy * wx
            cyy += mj * uy * wy
            cyz += mj * uy * wz
            czx += mj * uz * wx
            czy += mj * uz * wy
            czz += mj * uz * wz
        G = ((gxx, gxy, gxz), (gyx, gyy, gyz), (gzx, gzy, gzz))
        C = ((cxx, cxy, cxz), (cyx, cyy, cyz), (czx, czy, czz))
        if use_correction:
            regular[i] = correction_from_moments(axx, axy, axz, ayy, ayz, azz, dim, eig_min, L, i)
            s = L[i, 0, 0] + L[i, 1, 1]
            if dim == 3:
                s += L[i, 2, 2]
            s *= tt
            for a in range(dim):
                for b in range(dim):
                    s += C[a][b] * L[i, a, b]
                    if want_grad_v:
                        acc = 0.0
                        for k in range(dim):
                            acc += G[a][k] * L[i, b, k]
                        grad_v[i, a, b] = acc
            drho[i] = -s
        else:
            s = 0.0
            for a in range(dim):
                s += C[a][a]
                if want_grad_v:
                    for b in range(dim):
                        grad_v[i, a, b] = G[a][b]
            drho[i] = -s


@njit(parallel=True, cache=True, fastmath=True)   # measured -12%; see continuity
def water_momentum(x, v, v_ext, m, rho, p, kind, targets, start, index, h, box, periodic, layer,
                   neighbour_kinds, L, use_correction, c, alpha, beta, mu, dv):
    """dv_i/dt of eq. (7) without body forces, for particles of ``layer``.

    use_correction: 0 plain grad W; 1 compatible (L_i on i's side, L_j on j's side; Bonet &
    Lok 1999); 2 pair-averaged (L_i + L_j)/2; 3 particle-wise L_i (not conservative).
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    eta2 = 0.01 * h * h
    for t in prange(targets.shape[0]):   # the layer's particles only: equal work per thread
        i = targets[t]
        if kind[i] != layer:
            continue
        # Terms with L_i (i's side of the pair) are summed uncorrected in (sx, sy, sz) and
        # multiplied by L_i once after the loop; only j's side needs L_j per pair.
        ax = 0.0
        ay = 0.0
        az = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        rhoi = rho[i]
        pi_ = p[i] / (rhoi * rhoi)
        vix, viy, viz = load3(v, i, dim)
        eix, eiy, eiz = load3(v_ext, i, dim)
        ci = c[i]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            f = grad_factor(np.sqrt(r2), h, ad)
            if f == 0.0:
                continue
            rhoj = rho[j]
            pj_ = p[j] / (rhoj * rhoj)
            vjx, vjy, vjz = load3(v, j, dim)
            # Monaghan (1992) artificial viscosity, active for approaching pairs only.
            vr = (vix - vjx) * dx + (viy - vjy) * dy + (viz - vjz) * dz
            hav = 0.0
            if vr < 0.0:
                mu_ij = h * vr / (r2 + eta2)
                hav = 0.5 * (-alpha * 0.5 * (ci + c[j]) * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rhoj))
            mj = m[j]
            # i's side: -(p_i/rho_i^2 + Pi_ij/2) grad_i; j's side: -(p_j/rho_j^2 + Pi_ij/2) grad_j
            wi = -mj * f * (pi_ + hav)
            wj = -mj * f * (pj_ + hav)
            if use_correction == 0:
                ax += (wi + wj) * dx
                ay += (wi + wj) * dy
                az += (wi + wj) * dz
            elif use_correction == 1:      # compatible (Bonet & Lok 1999)
                sx += wi * dx
                sy += wi * dy
                sz += wi * dz
                ljx, ljy, ljz = matvec(L, j, dim, dx, dy, dz)
                ax += wj * ljx
                ay += wj * ljy
                az += wj * ljz
            elif use_correction == 2:      # pair-averaged (L_i + L_j)/2
                lix, liy, liz = matvec(L, i, dim, dx, dy, dz)
                ljx, ljy, ljz = matvec(L, j, dim, dx, dy, dz)
                ax += 0.5 * (wi + wj) * (lix + ljx)
                ay += 0.5 * (wi + wj) * (liy + ljy)
                az += 0.5 * (wi + wj) * (liz + ljz)
            else:                          # particle-wise L_i, not conservative
                sx += (wi + wj) * dx
                sy += (wi + wj) * dy
                sz += (wi + wj) * dz
            if mu > 0.0:
                # Viscous force, Morris et al. (1997): 2 mu (x_ij . grad W) / (rho_i rho_j (r^2 + eta^2)) v~_ij
                visc = mj * 2.0 * mu * f * r2 / (rhoi * rhoj * (r2 + eta2))
                ejx, ejy, ejz = load3(v_ext, j, dim)
                ax += visc * (eix - ejx)
                ay += visc * (eiy - ejy)
                az += visc * (eiz - ejz)
        if use_correction == 1 or use_correction == 3:
            lx, ly, lz = matvec(L, i, dim, sx, sy, sz)
            ax += lx
            ay += ly
            az += lz
        dv[i, 0] = ax
        dv[i, 1] = ay
        if dim == 3:
            dv[i, 2] = az


# ---------------------------------------------------------------------------------------------
# The passes of one water evaluation (physics.water_rates), sharing their pair data (issue 15).
#
# Continuity and momentum of a stage evaluate the same pairs with the same positions, so the
# continuity pass keeps, per water particle, the pairs that lie inside the support (j and the
# kernel-gradient factor F(r) = W'(r)/r) in the slots of its CSR row: the momentum pass then
# neither revisits the skin pairs (about a quarter of a Verlet list of radius 2.2 h) nor
# recomputes the square root and the kernel. Every sum runs over the same pairs in the same
# order with the same arithmetic as ``continuity_and_velocity_gradient`` / ``water_momentum``
# (the per-particle m_j/rho_j and p_j/rho_j^2 are divided once per particle instead of once per
# pair: the same IEEE division), so the numbers are the same bit for bit
# (tests/test_water_passes.py).

@njit(parallel=True, cache=True)
def per_particle_ratios(m, rho, p, vol, pr):
    """vol_j = m_j / rho_j and pr_j = p_j / rho_j^2 of every particle, once per evaluation."""
    for i in prange(m.shape[0]):
        rhoi = rho[i]
        vol[i] = m[i] / rhoi
        pr[i] = p[i] / (rhoi * rhoi)


@njit(parallel=True, cache=True, fastmath=True)   # fastmath as continuity_and_velocity_gradient
def continuity_pairs(x, v, m, vol, rho, kind, normal, targets, start, index, h, box, periodic,
                     layer, neighbour_kinds, is_wall, use_correction, eig_min, L, regular, drho,
                     pair_j, pair_f, pair_n):
    """``continuity_and_velocity_gradient`` (without grad v) that also keeps its pairs.

    For each particle i of ``targets``: L_i (when on), drho_i, and the pairs it summed, j in
    ``pair_j[start[i]:start[i] + pair_n[i]]`` with F(r_ij) in ``pair_f`` (same slots), in list
    order. ``vol`` = m / rho per particle (``per_particle_ratios``). Pairs beyond the support are
    dropped before the square root: only where r^2 exceeds (2h)^2 by a relative 1e-9, far more
    than rounding, so exactly the pairs that the kernel itself would give F = 0 are dropped.
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    inv_tangential = 1.0 / (dim - 1)
    r2skip = (2.0 * h) * (2.0 * h) * (1.0 + 1e-9)
    for t in prange(targets.shape[0]):
        i = targets[t]
        if kind[i] != layer:
            pair_n[i] = 0
            continue
        axx = axy = axz = ayy = ayz = azz = 0.0
        cxx = cxy = cxz = cyx = cyy = cyz = czx = czy = czz = 0.0
        tt = 0.0
        vix, viy, viz = load3(v, i, dim)
        w = start[i]
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            if r2 > r2skip:
                continue
            f = grad_factor(np.sqrt(r2), h, ad)
            if f == 0.0:
                continue
            pair_j[w] = j
            pair_f[w] = f
            w += 1
            mj = m[j]
            volj = vol[j]
            wx, wy, wz = f * dx, f * dy, f * dz     # grad_i W_ij
            vjx, vjy, vjz = load3(v, j, dim)
            ux, uy, uz = vjx - vix, vjy - viy, vjz - viz
            axx -= volj * wx * dx
            axy -= volj * wx * dy
            axz -= volj * wx * dz
            ayy -= volj * wy * dy
            ayz -= volj * wy * dz
            azz -= volj * wz * dz
            if use_correction and is_wall[kind[j]]:
                nx, ny, nz = load3(normal, j, dim)
                un = ux * nx + uy * ny + uz * nz
                wn = wx * nx + wy * ny + wz * nz
                ut = mj * (ux * wx + uy * wy + uz * wz - un * wn) * inv_tangential
                cn = mj * un * wn - ut
                tt += ut
                cxx += cn * nx * nx
                cxy += cn * nx * ny
                cxz += cn * nx * nz
                cyx += cn * ny * nx
                cyy += cn * ny * ny
                cyz += cn * ny * nz
                czx += cn * nz * nx
                czy += cn * nz * ny
                czz += cn * nz * nz
                continue
            cxx += mj * ux * wx
            cxy += mj * ux * wy
            cxz += mj * ux * wz
            cyx += mj * uy * wx
            cyy += mj * uy * wy
            cyz += mj * uy * wz
            czx += mj * uz * wx
            czy += mj * uz * wy
            czz += mj * uz * wz
        pair_n[i] = w - start[i]
        C = ((cxx, cxy, cxz), (cyx, cyy, cyz), (czx, czy, czz))
        if use_correction:
            regular[i] = correction_from_moments(axx, axy, axz, ayy, ayz, azz, dim, eig_min, L, i)
            s = L[i, 0, 0] + L[i, 1, 1]
            if dim == 3:
                s += L[i, 2, 2]
            s *= tt
            for a in range(dim):
                for b in range(dim):
                    s += C[a][b] * L[i, a, b]
            drho[i] = -s
        else:
            s = 0.0
            for a in range(dim):
                s += C[a][a]
            drho[i] = -s


@njit(parallel=True, cache=True, fastmath=True)   # fastmath as water_momentum
def water_momentum_pairs(x, v, v_ext, m, rho, pr, kind, targets, start, pair_j, pair_f, pair_n, h, box,
                         periodic, layer, L, use_correction, c, alpha, beta, mu, dv):
    """``water_momentum`` over the pairs ``continuity_pairs`` kept (j, F(r_ij)) in this stage.

    ``pr`` = p / rho^2 per particle (``per_particle_ratios``); ``use_correction`` as in
    ``water_momentum``. The pairs kept are those of the same neighbour kinds inside the support,
    so every sum is ``water_momentum``'s over the same pairs in the same order.
    """
    n, dim = x.shape
    eta2 = 0.01 * h * h
    for t in prange(targets.shape[0]):
        i = targets[t]
        if kind[i] != layer:
            continue
        ax = 0.0
        ay = 0.0
        az = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        rhoi = rho[i]
        pi_ = pr[i]
        vix, viy, viz = load3(v, i, dim)
        eix, eiy, eiz = load3(v_ext, i, dim)
        ci = c[i]
        for q in range(start[i], start[i] + pair_n[i]):
            j = pair_j[q]
            f = pair_f[q]
            dx, dy, dz, r2 = pair_vector(x, i, j, box, periodic, dim)
            rhoj = rho[j]
            pj_ = pr[j]
            vjx, vjy, vjz = load3(v, j, dim)
            vr = (vix - vjx) * dx + (viy - vjy) * dy + (viz - vjz) * dz
            # Monaghan's viscosity for approaching pairs, without a branch: vr < 0 is a coin toss
            # for the branch predictor; min(vr, 0) makes mu_ij, and so Pi_ij, exactly 0 otherwise.
            mu_ij = h * min(vr, 0.0) / (r2 + eta2)
            hav = 0.5 * (-alpha * 0.5 * (ci + c[j]) * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rhoj))
            mj = m[j]
            wi = -mj * f * (pi_ + hav)
            wj = -mj * f * (pj_ + hav)
            if use_correction == 0:
                ax += (wi + wj) * dx
                ay += (wi + wj) * dy
                az += (wi + wj) * dz
            elif use_correction == 1:
                sx += wi * dx
                sy += wi * dy
                sz += wi * dz
                ljx, ljy, ljz = matvec(L, j, dim, dx, dy, dz)
                ax += wj * ljx
                ay += wj * ljy
                az += wj * ljz
            elif use_correction == 2:
                lix, liy, liz = matvec(L, i, dim, dx, dy, dz)
                ljx, ljy, ljz = matvec(L, j, dim, dx, dy, dz)
                ax += 0.5 * (wi + wj) * (lix + ljx)
                ay += 0.5 * (wi + wj) * (liy + ljy)
                az += 0.5 * (wi + wj) * (liz + ljz)
            else:
                sx += (wi + wj) * dx
                sy += (wi + wj) * dy
                sz += (wi + wj) * dz
            if mu > 0.0:
                visc = mj * 2.0 * mu * f * r2 / (rhoi * rhoj * (r2 + eta2))
                ejx, ejy, ejz = load3(v_ext, j, dim)
                ax += visc * (eix - ejx)
                ay += visc * (eiy - ejy)
                az += visc * (eiz - ejz)
        if use_correction == 1 or use_correction == 3:
            lx, ly, lz = matvec(L, i, dim, sx, sy, sz)
            ax += lx
            ay += ly
            az += lz
        dv[i, 0] = ax
        dv[i, 1] = ay
        if dim == 3:
            dv[i, 2] = az


# ---------------------------------------------------------------------------------------------
# The half list (issue 15): each water-water pair once, its contribution added to both rows.
#
# ``neighbours.half_list`` keeps, in row i, the wall neighbours and the water neighbours j > i;
# a pair's terms for row j are the ones of row i with m_i, V_i for m_j, V_j (eq. 6's and the
# moments' products are even in x_ij) or with the opposite sign (the momentum pair force of
# eq. 7 is antisymmetric in every correction mode but the particle-wise one). No atomics: the
# rows are split into ``HALF_CHUNKS`` contiguous chunks (``neighbours.half_chunks``); each chunk
# is one prange iteration that owns its rows and writes contributions to rows beyond them into
# its own spill rows, which the ``*_finish`` passes add in chunk order. Every sum is therefore
# taken in an order fixed by the list and the chunking, whatever the number of threads (the
# numbers are the same on 1 and on 2 threads), but it is not the order of the gather passes
# above: results differ from them by round-off (tests/test_water_passes.py).

HALF_CHUNKS = 8   # chunks of the half-list passes: enough to balance 2-8 threads, few spills
ACC_CONT = 13     # accumulator columns of the continuity pass: A (6), C's symmetric part (6), walls' t


@njit(cache=True, inline="always")
def pair_vector_xi(xix, xiy, xiz, x, j, bx, by, bz, px, py, pz, dim):
    """``vec.pair_vector`` with x_i, the box and the periodic flags already in registers (the
    same arithmetic): in the half-list passes the stores into the accumulators could alias x, so
    LLVM would load them again for every pair."""
    dx = xix - x[j, 0]
    dy = xiy - x[j, 1]
    dz = xiz - x[j, 2] if dim == 3 else 0.0
    if px:
        dx -= bx * np.floor(dx / bx + 0.5)
    if py:
        dy -= by * np.floor(dy / by + 0.5)
    if dim == 3 and pz:
        dz -= bz * np.floor(dz / bz + 0.5)
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(parallel=True, cache=True, fastmath=True)   # fastmath as continuity_and_velocity_gradient
def continuity_half(x, v, m, vol, kind, normal, targets, hstart, hindex, h, box, periodic, layer, is_wall,
                    use_correction, tb, own, soff, slen, acc, pair_j, pair_f, pair_n):
    """The sums of ``continuity_pairs`` over the half list, into ``acc`` (``continuity_finish``
    turns them into L_i and drho_i).

    acc[i] = (A_xx, A_xy, A_xz, A_yy, A_yz, A_zz, C_xx, C_yy, C_zz, C_xy + C_yx, C_xz + C_zx,
    C_yz + C_zy, t) of water row i: the moments A_i = -sum_j V_j F x_ij (x) x_ij, the continuity
    sum C_i = sum_j m_j (v_j - v_i) (x) F x_ij (walls: split along the wall normal, as in
    ``continuity_and_velocity_gradient``) and t the walls' tangential term. drho_i = -C_i : L_i
    (+ t tr L_i) needs only C's symmetric part, L_i = A_i^-1 being symmetric (bit for bit:
    ``correction_from_moments`` writes L_ab and L_ba from one expression). A water pair adds
    -V_i F x_ij (x) x_ij and m_i (v_j - v_i) (x) F x_ij to row j. The pairs inside the support (j, F) are kept in the half list's slots for
    ``momentum_half``: pair_j[hstart[i]:hstart[i] + pair_n[i]].
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    inv_tangential = 1.0 / (dim - 1)
    r2skip = (2.0 * h) * (2.0 * h) * (1.0 + 1e-9)
    nchunk = tb.shape[0] - 1
    bx, by = box[0], box[1]
    bz = box[2] if dim == 3 else 0.0
    px, py = periodic[0], periodic[1]
    pz = periodic[2] if dim == 3 else False
    for ch in prange(nchunk):
        for t in range(tb[ch], tb[ch + 1]):
            i = targets[t]
            for k in range(ACC_CONT):
                acc[i, k] = 0.0
        end = own[ch + 1]
        shift = n + soff[ch] - end           # row of a spilled j: j + shift
        for r in range(slen[ch]):
            if kind[end + r] == layer:
                for k in range(ACC_CONT):
                    acc[end + r + shift, k] = 0.0
        for t in range(tb[ch], tb[ch + 1]):
            i = targets[t]
            axx = axy = axz = ayy = ayz = azz = 0.0
            cxx = cyy = czz = cxy = cxz = cyz = 0.0      # C_aa and C_ab + C_ba
            tt = 0.0
            vix, viy, viz = load3(v, i, dim)
            mi = m[i]
            voli = vol[i]
            xix, xiy, xiz = load3(x, i, dim)
            w = hstart[i]
            for q in range(hstart[i], hstart[i + 1]):
                j = hindex[q]
                dx, dy, dz, r2 = pair_vector_xi(xix, xiy, xiz, x, j, bx, by, bz, px, py, pz, dim)
                if r2 > r2skip:
                    continue
                f = grad_factor(np.sqrt(r2), h, ad)
                if f == 0.0:
                    continue
                pair_j[w] = j
                pair_f[w] = f
                w += 1
                mj = m[j]
                volj = vol[j]
                wx, wy, wz = f * dx, f * dy, f * dz     # grad_i W_ij
                vjx, vjy, vjz = load3(v, j, dim)
                ux, uy, uz = vjx - vix, vjy - viy, vjz - viz
                # F x_ij (x) x_ij, even in x_ij: the same for row j
                gxx = wx * dx
                gxy = wx * dy
                gxz = wx * dz
                gyy = wy * dy
                gyz = wy * dz
                gzz = wz * dz
                axx -= volj * gxx
                axy -= volj * gxy
                axz -= volj * gxz
                ayy -= volj * gyy
                ayz -= volj * gyz
                azz -= volj * gzz
                if kind[j] == layer:
                    # (v_j - v_i) (x) F x_ij, even under i <-> j: row j gets it with m_i
                    pxx = ux * wx
                    pyy = uy * wy
                    pzz = uz * wz
                    pxy = ux * wy + uy * wx
                    pxz = ux * wz + uz * wx
                    pyz = uy * wz + uz * wy
                    cxx += mj * pxx
                    cyy += mj * pyy
                    czz += mj * pzz
                    cxy += mj * pxy
                    cxz += mj * pxz
                    cyz += mj * pyz
                    row = j + shift if j >= end else j
                    acc[row, 0] -= voli * gxx
                    acc[row, 1] -= voli * gxy
                    acc[row, 2] -= voli * gxz
                    acc[row, 3] -= voli * gyy
                    acc[row, 4] -= voli * gyz
                    acc[row, 5] -= voli * gzz
                    acc[row, 6] += mi * pxx
                    acc[row, 7] += mi * pyy
                    acc[row, 8] += mi * pzz
                    acc[row, 9] += mi * pxy
                    acc[row, 10] += mi * pxz
                    acc[row, 11] += mi * pyz
                    continue
                if use_correction and is_wall[kind[j]]:
                    nx, ny, nz = load3(normal, j, dim)
                    un = ux * nx + uy * ny + uz * nz
                    wn = wx * nx + wy * ny + wz * nz
                    ut = mj * (ux * wx + uy * wy + uz * wz - un * wn) * inv_tangential
                    cn = mj * un * wn - ut
                    tt += ut
                    cxx += cn * nx * nx
                    cyy += cn * ny * ny
                    czz += cn * nz * nz
                    cxy += 2.0 * cn * nx * ny
                    cxz += 2.0 * cn * nx * nz
                    cyz += 2.0 * cn * ny * nz
                    continue
                cxx += mj * ux * wx
                cyy += mj * uy * wy
                czz += mj * uz * wz
                cxy += mj * (ux * wy + uy * wx)
                cxz += mj * (ux * wz + uz * wx)
                cyz += mj * (uy * wz + uz * wy)
            pair_n[i] = w - hstart[i]
            acc[i, 0] += axx
            acc[i, 1] += axy
            acc[i, 2] += axz
            acc[i, 3] += ayy
            acc[i, 4] += ayz
            acc[i, 5] += azz
            acc[i, 6] += cxx
            acc[i, 7] += cyy
            acc[i, 8] += czz
            acc[i, 9] += cxy
            acc[i, 10] += cxz
            acc[i, 11] += cyz
            acc[i, 12] += tt


@njit(cache=True, inline="always")
def add_spills(acc, i, own, soff, slen, ncol):
    """acc[i] += the spill rows of the chunks before i's that reach row i, in chunk order."""
    n = own[own.shape[0] - 1]
    for ch in range(slen.shape[0]):
        r = i - own[ch + 1]
        if 0 <= r < slen[ch]:
            row = n + soff[ch] + r
            for k in range(ncol):
                acc[i, k] += acc[row, k]


@njit(parallel=True, cache=True)
def continuity_finish(targets, dim, own, soff, slen, acc, use_correction, eig_min, L, regular, drho):
    """L_i (eq. 21, when on) and drho_i (eq. 6) from the sums of ``continuity_half``, as
    ``continuity_pairs`` forms them."""
    for t in prange(targets.shape[0]):
        i = targets[t]
        add_spills(acc, i, own, soff, slen, ACC_CONT)
        if use_correction:
            regular[i] = correction_from_moments(acc[i, 0], acc[i, 1], acc[i, 2], acc[i, 3], acc[i, 4], acc[i, 5],
                                                 dim, eig_min, L, i)
            s = L[i, 0, 0] + L[i, 1, 1]
            if dim == 3:
                s += L[i, 2, 2]
            s *= acc[i, 12]
            s += acc[i, 6] * L[i, 0, 0] + acc[i, 7] * L[i, 1, 1] + acc[i, 9] * L[i, 0, 1]
            if dim == 3:
                s += acc[i, 8] * L[i, 2, 2] + acc[i, 10] * L[i, 0, 2] + acc[i, 11] * L[i, 1, 2]
            drho[i] = -s
        else:
            drho[i] = -(acc[i, 6] + acc[i, 7] + acc[i, 8])


@njit(parallel=True, cache=True, fastmath=True)   # fastmath as water_momentum
def momentum_half(x, v, v_ext, m, rho, pr, kind, targets, hstart, pair_j, pair_f, pair_n, h, box, periodic, layer,
                  L, use_correction, c, alpha, beta, mu, tb, own, soff, slen, acc):
    """dv of ``water_momentum`` (eq. 7) over the pairs ``continuity_half`` kept, into acc[:, :3]
    (``momentum_finish`` writes dv).

    The pair force F_ij = -F [(p_i/rho_i^2 + Pi_ij/2) G_i + (p_j/rho_j^2 + Pi_ij/2) G_j]
    + 2 mu F r^2 / (rho_i rho_j (r^2 + eta^2)) (v~_i - v~_j), with G = x_ij (mode 0), L_i x_ij
    and L_j x_ij (1, compatible), (L_i + L_j) x_ij / 2 for both (2), is odd in x_ij:
    dv_i += m_j F_ij, dv_j -= m_i F_ij. ``use_correction`` 3 (particle-wise L_i) is not
    antisymmetric and is not done here (``physics.water_rates`` keeps the gather passes for it).
    """
    n, dim = x.shape
    eta2 = 0.01 * h * h
    nchunk = tb.shape[0] - 1
    bx, by = box[0], box[1]
    bz = box[2] if dim == 3 else 0.0
    px, py = periodic[0], periodic[1]
    pz = periodic[2] if dim == 3 else False
    for ch in prange(nchunk):
        for t in range(tb[ch], tb[ch + 1]):
            i = targets[t]
            acc[i, 0] = 0.0
            acc[i, 1] = 0.0
            acc[i, 2] = 0.0
        end = own[ch + 1]
        shift = n + soff[ch] - end
        for r in range(slen[ch]):
            if kind[end + r] == layer:
                acc[end + r + shift, 0] = 0.0
                acc[end + r + shift, 1] = 0.0
                acc[end + r + shift, 2] = 0.0
        for t in range(tb[ch], tb[ch + 1]):
            i = targets[t]
            ax = 0.0
            ay = 0.0
            az = 0.0
            rhoi = rho[i]
            pi_ = pr[i]
            mi = m[i]
            vix, viy, viz = load3(v, i, dim)
            eix, eiy, eiz = load3(v_ext, i, dim)
            ci = c[i]
            xix, xiy, xiz = load3(x, i, dim)
            # L_i in registers: the stores into acc could alias L, so LLVM reloads it per pair
            l00 = L[i, 0, 0]
            l01 = L[i, 0, 1]
            l10 = L[i, 1, 0]
            l11 = L[i, 1, 1]
            l02 = l12 = l20 = l21 = l22 = 0.0
            if dim == 3:
                l02 = L[i, 0, 2]
                l12 = L[i, 1, 2]
                l20 = L[i, 2, 0]
                l21 = L[i, 2, 1]
                l22 = L[i, 2, 2]
            for q in range(hstart[i], hstart[i] + pair_n[i]):
                j = pair_j[q]
                f = pair_f[q]
                dx, dy, dz, r2 = pair_vector_xi(xix, xiy, xiz, x, j, bx, by, bz, px, py, pz, dim)
                rhoj = rho[j]
                pj_ = pr[j]
                vjx, vjy, vjz = load3(v, j, dim)
                vr = (vix - vjx) * dx + (viy - vjy) * dy + (viz - vjz) * dz
                # Monaghan's viscosity without a branch (see water_momentum_pairs); two divisions
                # per pair, shared by Pi_ij and the viscous term
                inv_r = 1.0 / (r2 + eta2)
                rr = rhoi * rhoj
                sr = rhoi + rhoj
                inv_rr = 1.0 / (rr * sr)
                mu_ij = h * min(vr, 0.0) * inv_r
                hav = (-alpha * 0.5 * (ci + c[j]) * mu_ij + beta * mu_ij * mu_ij) * (rr * inv_rr)
                ki = -f * (pi_ + hav)
                kj = -f * (pj_ + hav)
                if use_correction == 1:        # compatible (Bonet & Lok 1999)
                    lix = l00 * dx + l01 * dy + l02 * dz
                    liy = l10 * dx + l11 * dy + l12 * dz
                    liz = l20 * dx + l21 * dy + l22 * dz
                    ljx, ljy, ljz = matvec(L, j, dim, dx, dy, dz)
                    fx = ki * lix + kj * ljx
                    fy = ki * liy + kj * ljy
                    fz = ki * liz + kj * ljz
                elif use_correction == 2:      # pair-averaged (L_i + L_j)/2
                    lix = l00 * dx + l01 * dy + l02 * dz
                    liy = l10 * dx + l11 * dy + l12 * dz
                    liz = l20 * dx + l21 * dy + l22 * dz
                    ljx, ljy, ljz = matvec(L, j, dim, dx, dy, dz)
                    kk = 0.5 * (ki + kj)
                    fx = kk * (lix + ljx)
                    fy = kk * (liy + ljy)
                    fz = kk * (liz + ljz)
                else:
                    fx = (ki + kj) * dx
                    fy = (ki + kj) * dy
                    fz = (ki + kj) * dz
                if mu > 0.0:
                    visc = 2.0 * mu * f * r2 * inv_r * (sr * inv_rr)
                    ejx, ejy, ejz = load3(v_ext, j, dim)
                    fx += visc * (eix - ejx)
                    fy += visc * (eiy - ejy)
                    fz += visc * (eiz - ejz)
                mj = m[j]
                ax += mj * fx
                ay += mj * fy
                az += mj * fz
                if kind[j] == layer:
                    row = j + shift if j >= end else j
                    acc[row, 0] -= mi * fx
                    acc[row, 1] -= mi * fy
                    acc[row, 2] -= mi * fz
            acc[i, 0] += ax
            acc[i, 1] += ay
            acc[i, 2] += az


@njit(parallel=True, cache=True)
def momentum_finish(targets, own, soff, slen, acc, dv):
    """dv_i of the water rows from the sums of ``momentum_half`` (its spills added in chunk order)."""
    dim = dv.shape[1]
    for t in prange(targets.shape[0]):
        i = targets[t]
        add_spills(acc, i, own, soff, slen, 3)
        for a in range(dim):
            dv[i, a] = acc[i, a]
