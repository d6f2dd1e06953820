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
  Poiseuille test showed growing to 25% of u_max. The strain rate (10) and stress (9) are
  still computed (output, and the soil skeleton uses the same strain rate).

grad~ is grad W with the kernel gradient correction when it is switched on: L_i grad_i W_ij
in continuity and strain rate (exact velocity gradient of linear fields), and the pair-
symmetric (L_i + L_j)/2 grad_i W_ij in the momentum sum, which keeps the pair forces equal and
opposite so momentum is conserved and the wall carries exactly the weight of the water.
The sums run over water and wall neighbours (``neighbour_kinds``).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .eos import tait_sound_speed
from .kernels import grad_factor, kernel_factor
from .neighbours import displacement


@njit(parallel=True, cache=True)
def continuity_and_velocity_gradient(x, v, v_ext, m, rho, kind, start, index, h, box, periodic,
                                     layer, wall_kind, neighbour_kinds, L, use_correction,
                                     drho, grad_v):
    """drho (eq. 6) for ``layer`` particles; grad_v for ``layer`` and wall particles.

    Wall particles get the (uncorrected) gradient of the extrapolated velocity field, so the
    viscous stress on the wall side of a pair is that of the continued flow (Morris 1997).
    """
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    for i in prange(n):
        own = kind[i] == layer
        if not own and kind[i] != wall_kind:
            continue
        d = np.empty(dim)
        Gm = np.zeros((dim, dim))   # sum m_j (v_j - v_i) (x) grad W   (continuity)
        Gv = np.zeros((dim, dim))   # sum V_j (v~_j - v~_i) (x) grad W (strain rate)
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
                dvm = v[j, a] - v[i, a]
                dvv = v_ext[j, a] - v_ext[i, a]
                for b in range(dim):
                    gb = f * d[b]
                    Gm[a, b] += m[j] * dvm * gb
                    Gv[a, b] += vol * dvv * gb
        if own and use_correction:
            s = 0.0
            for a in range(dim):
                for b in range(dim):
                    acc = 0.0
                    for c in range(dim):
                        acc += Gv[a, c] * L[i, b, c]
                    grad_v[i, a, b] = acc
                    s += Gm[a, b] * L[i, a, b]
            drho[i] = -s
        else:
            s = 0.0
            for a in range(dim):
                s += Gm[a, a]
                for b in range(dim):
                    grad_v[i, a, b] = Gv[a, b]
            if own:
                drho[i] = -s


@njit(parallel=True, cache=True)
def viscous_stress(grad_v, kind, layer, wall_kind, mu, tau):
    """Deviatoric viscous stress of eq. (9): tau = 2 mu (eps_dot - tr(eps_dot)/3 I)."""
    n, dim = grad_v.shape[0], grad_v.shape[1]
    for i in prange(n):
        if kind[i] != layer and kind[i] != wall_kind:
            continue
        tr = 0.0
        for a in range(dim):
            tr += grad_v[i, a, a]
        for a in range(dim):
            for b in range(dim):
                e = 0.5 * (grad_v[i, a, b] + grad_v[i, b, a])
                if a == b:
                    e -= tr / 3.0
                tau[i, a, b] = 2.0 * mu * e


@njit(parallel=True, cache=True)
def water_momentum(x, v, v_ext, m, rho, p, kind, start, index, h, box, periodic, layer,
                   neighbour_kinds, L, use_correction, rho0, c0, alpha, beta, mu, dv):
    """dv_i/dt of eq. (7) without body forces, for particles of ``layer``."""
    n, dim = x.shape
    ad = kernel_factor(h, dim)
    eta2 = 0.01 * h * h
    for i in prange(n):
        if kind[i] != layer:
            continue
        d = np.empty(dim)
        g = np.empty(dim)
        gi = np.empty(dim)
        gj = np.empty(dim)
        acc = np.zeros(dim)
        ri2 = 1.0 / (rho[i] * rho[i])
        ci = tait_sound_speed(rho[i], rho0[i], c0)
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if not neighbour_kinds[kind[j]]:
                continue
            r2 = displacement(x, i, j, box, periodic, d)
            f = grad_factor(np.sqrt(r2), h, ad)
            if f == 0.0:
                continue
            # gi: gradient on particle i's side of the pair, gj: on j's side (see module doc)
            for a in range(dim):
                si = 0.0
                sj = 0.0
                for b in range(dim):
                    si += L[i, a, b] * d[b]
                    sj += L[j, a, b] * d[b]
                if use_correction == 0:
                    gi[a] = f * d[a]
                    gj[a] = f * d[a]
                elif use_correction == 1:   # compatible (Bonet & Lok 1999)
                    gi[a] = f * si
                    gj[a] = f * sj
                elif use_correction == 2:   # pair-averaged
                    gi[a] = 0.5 * f * (si + sj)
                    gj[a] = gi[a]
                else:                       # particle-wise, not conservative
                    gi[a] = f * si
                    gj[a] = f * si
                g[a] = 0.5 * (gi[a] + gj[a])
            rj2 = 1.0 / (rho[j] * rho[j])
            # Monaghan (1992) artificial viscosity, active for approaching pairs only.
            vr = 0.0
            for a in range(dim):
                vr += (v[i, a] - v[j, a]) * d[a]
            pi_ij = 0.0
            if vr < 0.0:
                mu_ij = h * vr / (r2 + eta2)
                cij = 0.5 * (ci + tait_sound_speed(rho[j], rho0[j], c0))
                pi_ij = (-alpha * cij * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rho[i] + rho[j]))
            pi_ = p[i] * ri2
            pj_ = p[j] * rj2
            # Viscous force, Morris et al. (1997): 2 mu (x_ij . grad W) / (rho_i rho_j (r^2 + eta^2)) v~_ij
            visc = 2.0 * mu * f * r2 / (rho[i] * rho[j] * (r2 + eta2))
            for a in range(dim):
                s = -pi_ * gi[a] - pj_ * gj[a] - pi_ij * g[a] + visc * (v_ext[i, a] - v_ext[j, a])
                acc[a] += m[j] * s
        for a in range(dim):
            dv[i, a] = acc[a]
