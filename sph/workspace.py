"""Preallocated per-stage arrays, so nothing is allocated inside the time loop."""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass
class Workspace:
    p: np.ndarray          # water pressure (eq. 8); walls: extrapolated
    c: np.ndarray          # sound speed c0 (rho/rho0)^3 (water; walls: c0)
    v_ext: np.ndarray      # velocity seen by the viscous term (walls: extrapolated)
    L: np.ndarray          # gradient correction matrices (identity where off)
    regular: np.ndarray    # True where L_i is a regular inverse
    grad_v: np.ndarray     # velocity gradient dv_a/dx_b
    dv: np.ndarray         # acceleration
    drho: np.ndarray       # density rate
    dstress: np.ndarray    # skeleton stress rate (xx, yy, xy, zz)
    rho_tmp: np.ndarray    # scratch for the Shepard density filter
    # RK2 copies of the state at the start of the step
    x_n: np.ndarray
    v_n: np.ndarray
    rho_n: np.ndarray
    stress_n: np.ndarray

    @classmethod
    def allocate(cls, n: int, dim: int) -> "Workspace":
        eye = np.zeros((n, dim, dim))
        eye[:, np.arange(dim), np.arange(dim)] = 1.0
        return cls(p=np.zeros(n), c=np.zeros(n), v_ext=np.zeros((n, dim)), L=eye, regular=np.ones(n, dtype=np.bool_),
                   grad_v=np.zeros((n, dim, dim)), dv=np.zeros((n, dim)),
                   drho=np.zeros(n), dstress=np.zeros((n, 4)), rho_tmp=np.zeros(n),
                   x_n=np.zeros((n, dim)), v_n=np.zeros((n, dim)), rho_n=np.zeros(n),
                   stress_n=np.zeros((n, 4)))

    def permute(self, order: np.ndarray) -> None:
        """Follow the particles when they are re-ordered: rows not recomputed every stage
        (the identity L of wall particles) must stay with their particle."""
        for f in fields(self):
            a = getattr(self, f.name)
            a[...] = a[order]
