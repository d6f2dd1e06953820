"""Plane-strain linear elasticity under self weight (small strain), scikit-fem.

Weak form (e.g. Zienkiewicz & Taylor, The Finite Element Method, vol. 1, ch. 2, 6):
find ``u`` with ``u = 0`` on the fixed boundary and ``u_x = 0`` on the rollers such that

    a(u, v) = int_Omega sigma(u) : eps(v) dA = int_Omega f . v dA      for all admissible v,
    sigma = 2 mu eps + lambda tr(eps) I,   eps = sym grad u,
    lambda = nu E / ((1 + nu)(1 - 2 nu)),  mu = E / (2 (1 + nu))          (model.md eq. 12-15)

with ``f`` the body force per unit volume (``(0, -rho g)`` for self weight). Stresses are
**tension positive**; in plane strain ``eps_zz = 0`` gives ``szz = lambda tr(eps) =
nu (sxx + syy)``. Default elements: quadratic triangles (``ElementTriP2``, so stresses are
linear per element); ``order=1`` gives linear triangles. The base (boundary "bottom") is fixed,
the sides ("left", "right") are rollers: every x-DOF of their facets is constrained, the P2
edge DOFs included.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.sparse.linalg import spsolve
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, LinearForm
from skfem import asm, condense
from skfem.helpers import ddot, dot, sym_grad, trace, eye

from .evaluate import probe_matrices

G_DEFAULT = 9.81


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lame constants (lambda, mu) from Young's modulus and Poisson's ratio."""
    if not (E > 0 and np.isfinite(E)):
        raise ValueError(f"E = {E} must be > 0 (Pa)")
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"nu = {nu} must satisfy -1 < nu < 0.5")
    return nu * E / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def vector_basis(mesh, order: int = 2) -> Basis:
    """Displacement basis: vector P2 (default) or P1 triangles."""
    if order not in (1, 2):
        raise ValueError(f"order = {order}: allowed 1 (P1) or 2 (P2)")
    elem = ElementTriP2() if order == 2 else ElementTriP1()
    return Basis(mesh, ElementVector(elem), intorder=2 * order)


@BilinearForm
def elastic_form(u, v, w):
    """sigma(u) : eps(v) with sigma = 2 mu eps + lambda tr(eps) I."""
    eps = sym_grad(u)
    sig = 2.0 * w["mu"] * eps + w["lam"] * eye(trace(eps), 2)
    return ddot(sig, sym_grad(v))


@LinearForm
def body_force_form(v, w):
    """int f . v, f evaluated at the quadrature points (w['f'], shape (2, nel, nqp))."""
    return dot(w["f"], v)


def stiffness(basis: Basis, E: float, nu: float):
    lam, mu = lame(E, nu)
    return asm(elastic_form, basis, lam=lam, mu=mu)


def load_vector(basis: Basis, body_force: Callable) -> np.ndarray:
    """Assemble int f . v; ``body_force(x, y) -> (fx, fy)`` in N/m^3 at quadrature points."""
    x = basis.global_coordinates()
    fx, fy = body_force(x[0], x[1])
    f = np.stack([np.broadcast_to(fx, x[0].shape), np.broadcast_to(fy, x[0].shape)])
    return asm(body_force_form, basis, f=f)


def self_weight(density, g: float = G_DEFAULT) -> Callable:
    """Body force ``(0, -rho g)``; ``density`` a number or a callable rho(x, y) (kg/m^3)."""
    def f(x, y):
        rho = density(x, y) if callable(density) else density
        return 0.0 * x, -np.asarray(rho) * g + 0.0 * x
    return f


def constrained_dofs(basis: Basis, fixed=("bottom",), rollers=("left", "right")) -> np.ndarray:
    """DOFs fixed in both components on ``fixed`` and in x on ``rollers`` (all P2 DOFs)."""
    b = basis.mesh.boundaries
    for name in (*fixed, *rollers):
        if name not in b:
            raise ValueError(f"boundary {name!r} not in the mesh; available: {sorted(b)}")
    dofs = [basis.get_dofs(b[n]).all() for n in fixed]
    dofs += [basis.get_dofs(b[n]).all("u^1") for n in rollers]
    return np.unique(np.concatenate(dofs))


@dataclass
class ElasticSolution:
    """Displacement field and what is needed to recover stresses and reactions.

    Stresses are tension positive (Pa); ``szz = nu (sxx + syy)`` (plane strain).
    """
    basis: Basis
    u: np.ndarray
    E: float
    nu: float
    K: object = field(repr=False)
    f: np.ndarray = field(repr=False)
    D: np.ndarray = field(repr=False)
    solve_s: float = 0.0

    @property
    def mesh(self):
        return self.basis.mesh

    def _components(self):
        (u1, b1), (u2, _) = self.basis.split(self.u)
        return b1, u1, u2

    def displacement_at(self, points) -> np.ndarray:
        """Displacement (2, N) at points (2, N); NaN outside the mesh."""
        b, u1, u2 = self._components()
        V, _, _, ok = probe_matrices(b, np.asarray(points, float))
        out = np.vstack([V @ u1, V @ u2])
        out[:, ~ok] = np.nan
        return out

    def stress_at(self, points) -> dict[str, np.ndarray]:
        """sxx, syy, sxy, szz (Pa, tension positive) at points (2, N); NaN outside."""
        b, u1, u2 = self._components()
        _, Dx, Dy, ok = probe_matrices(b, np.asarray(points, float))
        exx, eyy = Dx @ u1, Dy @ u2
        exy = 0.5 * (Dy @ u1 + Dx @ u2)
        s = stress_from_strain(exx, eyy, exy, self.E, self.nu)
        for a in s.values():
            a[~ok] = np.nan
        return s

    def reaction(self) -> np.ndarray:
        """Support reactions ``K u - f`` (N/m, per unit thickness) on the constrained DOFs,
        zero elsewhere."""
        r = np.zeros_like(self.u)
        r[self.D] = (self.K @ self.u - self.f)[self.D]
        return r

    def base_reaction(self, boundary: str = "bottom") -> np.ndarray:
        """Total force (Rx, Ry) the support on ``boundary`` exerts on the body (N/m)."""
        r = self.reaction()
        dofs = self.basis.get_dofs(self.mesh.boundaries[boundary])
        return np.array([r[dofs.all("u^1")].sum(), r[dofs.all("u^2")].sum()])

    def total_body_force(self) -> np.ndarray:
        """int f dA over the domain (N/m), from the load vector (Lagrange basis functions
        sum to one): (0, -weight) for self weight."""
        ix, iy = self.basis.split_indices()
        return np.array([self.f[ix].sum(), self.f[iy].sum()])


def stress_from_strain(exx, eyy, exy, E, nu) -> dict[str, np.ndarray]:
    """Plane-strain Hooke's law, tension positive."""
    lam, mu = lame(E, nu)
    tr = exx + eyy
    return {"sxx": 2 * mu * exx + lam * tr, "syy": 2 * mu * eyy + lam * tr,
            "sxy": 2 * mu * exy, "szz": lam * tr}


def solve_elasticity(mesh, E: float, nu: float, body_force: Callable, *, order: int = 2,
                     fixed=("bottom",), rollers=("left", "right"),
                     traction: Callable | None = None, traction_on=()) -> ElasticSolution:
    """Solve plane-strain elasticity with body force ``body_force(x, y) -> (fx, fy)`` (N/m^3).

    Optional surface ``traction(x, y) -> (tx, ty)`` (Pa) on the named boundaries
    ``traction_on``. Direct sparse solve (SuperLU through ``scipy.sparse.linalg.spsolve``).
    """
    import time

    lame(E, nu)
    t0 = time.perf_counter()
    basis = vector_basis(mesh, order)
    K = stiffness(basis, E, nu)
    f = load_vector(basis, body_force)
    for name in traction_on:
        fb = basis.boundary(mesh.boundaries[name])
        x = fb.global_coordinates()
        tx, ty = traction(x[0], x[1])
        f = f + asm(body_force_form, fb, f=np.stack([np.broadcast_to(tx, x[0].shape),
                                                      np.broadcast_to(ty, x[0].shape)]))
    D = constrained_dofs(basis, fixed, rollers)
    u = np.zeros(basis.N)
    A, b, _, I = condense(K, f, D=D)
    u[I] = spsolve(A.tocsc(), b)
    return ElasticSolution(basis, u, E, nu, K, f, D, time.perf_counter() - t0)


def solve_self_weight(mesh, E: float, nu: float, density, g: float = G_DEFAULT,
                      order: int = 2) -> ElasticSolution:
    """Self weight ``f = (0, -rho g)``; ``density`` a number or callable rho(x, y)."""
    return solve_elasticity(mesh, E, nu, self_weight(density, g), order=order)
