"""Terzaghi's 1D consolidation: series solution (Terzaghi 1923; e.g. Verruijt, Soil Mechanics,
ch. 15) and a Biot FEM column that reproduces it.

Excess pore pressure after an instantaneous load ``q`` on a layer drained at the top,
drainage path ``H_dr``, ``z`` measured from the drained boundary:

    p(z, t) = sum_m (2 q / M_m) sin(M_m z / H_dr) exp(-M_m^2 T_v),  M_m = pi (2m + 1) / 2,
    T_v = c_v t / H_dr^2,  c_v = k M / gamma_w,  M = E (1 - nu) / ((1 + nu)(1 - 2 nu)),
    U(T_v) = 1 - sum_m (2 / M_m^2) exp(-M_m^2 T_v).
"""
from __future__ import annotations

import numpy as np
from skfem import MeshTri

from .biot import BiotProblem, BiotSolver


def constrained_modulus(E: float, nu: float) -> float:
    return E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))


def series_pressure(z, T_v, q: float = 1.0, H_dr: float = 1.0, terms: int = 200):
    """Excess pore pressure p(z, T_v) (same unit as q); z from the drained boundary."""
    z = np.asarray(z, float)
    m = np.arange(terms)[:, None]
    Mm = np.pi * (2 * m + 1) / 2
    return (2 * q / Mm * np.sin(Mm * z[None, :] / H_dr) * np.exp(-Mm ** 2 * T_v)).sum(0)


def series_degree(T_v, terms: int = 200) -> float:
    """Average degree of consolidation U(T_v)."""
    Mm = np.pi * (2 * np.arange(terms) + 1) / 2
    return float(1 - (2 / Mm ** 2 * np.exp(-Mm ** 2 * T_v)).sum())


def column_mesh(width: float, height: float, ny: int, nx: int = 1) -> MeshTri:
    """Structured triangle column with boundaries bottom, left, right, ground_surface."""
    m = MeshTri.init_tensor(np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1))
    e = 1e-9 * max(width, height)
    return m.with_boundaries({
        "bottom": lambda x: x[1] < e, "ground_surface": lambda x: x[1] > height - e,
        "left": lambda x: x[0] < e, "right": lambda x: x[0] > width - e})


def terzaghi_column(T_checks=(0.05, 0.2, 0.5), q: float = 1.0e3, height: float = 1.0,
                    E: float = 1.0e5, nu: float = 0.25, k: float = 1.0e-4,
                    gamma_w: float = 9810.0, ny: int = 40, dT: float = 2.5e-4,
                    n_points: int = 41) -> dict:
    """Run the Biot column (load q on the drained top, base fixed and impermeable, rollers,
    no gravity: excess pressure only) and compare with the series solution.

    Returns per check time the FEM and series pressures at ``n_points`` depths, the degree
    of consolidation from the settlement (FEM) and from the series, and the maximum errors
    ``max_abs_err_p`` (fraction of q) and ``max_abs_err_U``.
    """
    T_checks = sorted(T_checks)
    if not all(t > 0 for t in T_checks):
        raise ValueError(f"T_checks = {T_checks}: all must be > 0")
    mesh = column_mesh(height / 20, height, ny)
    pr = BiotProblem(mesh, E, nu, k, gamma_w=gamma_w, gravity=False,
                     traction=lambda x, y: (0.0 * x, -q + 0.0 * x),
                     traction_on=("ground_surface",))
    cv = k * constrained_modulus(E, nu) / gamma_w
    solver = BiotSolver(pr, dt=dT * height ** 2 / cv)
    state = solver.undrained()
    top = np.array([[height / 40], [height * (1 - 1e-12)]])
    s_final = -solver.displacement_at(solver.steady(), top)[1, 0]
    s0 = -solver.displacement_at(state, top)[1, 0]
    y = np.linspace(0, height, n_points)
    pts = np.vstack([np.full(n_points, height / 40), np.clip(y, 1e-12, height * (1 - 1e-12))])
    out = {"T_v": [], "p_fem": [], "p_series": [], "U_fem": [], "U_series": [],
           "z": height - y, "q": q}
    n_done = 0
    for T in T_checks:
        n = int(round(T / dT))
        state = solver.run(state, n - n_done)
        n_done = n
        s = -solver.displacement_at(state, top)[1, 0]
        out["T_v"].append(n * dT)
        out["p_fem"].append(solver.pressure_at(state, pts))
        out["p_series"].append(series_pressure(height - y, n * dT, q, height))
        out["U_fem"].append((s - s0) / (s_final - s0))
        out["U_series"].append(series_degree(n * dT))
    out["max_abs_err_p"] = [float(np.max(np.abs(a - b)) / q)
                            for a, b in zip(out["p_fem"], out["p_series"])]
    out["max_abs_err_U"] = [abs(a - b) for a, b in zip(out["U_fem"], out["U_series"])]
    return out
