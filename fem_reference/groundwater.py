"""Hydrostatic groundwater and the effective-stress solve (Terzaghi's principle).

Conventions (design.md): stresses tension positive, pore pressure ``p`` positive in
compression, effective stress ``sigma' = sigma + p I`` (so ``sigma = sigma' - p I``,
model.md eq. 5).

Pore pressure: hydrostatic below the piezometric (phreatic) line ``h(x)``, zero above it,

    p(x, y) = rho_w g max(h(x) - y, 0).

Density: saturated ``rho_sat = (1 - n) rho_s + n rho_w`` below the line, dry
``rho_dry = (1 - n) rho_s`` above (model.md eq. 5 with n the porosity).

Effective-stress problem: total equilibrium ``div sigma + rho g = 0`` with
``sigma = sigma' - p I`` gives ``div sigma' + (rho g - grad p) = 0``; the skeleton carries the
body force ``rho g - grad p`` (weight minus buoyancy and seepage force). On a free or
submerged ground surface the total traction is ``-p n``, so the effective traction
``sigma' n = sigma n + p n`` is zero: a river above the ground needs no extra load term.
``sigma'`` is found with :func:`fem_reference.elasticity.solve_elasticity` (elastic
skeleton), and ``szz' = nu (sxx' + syy')``; total stresses follow by subtracting ``p``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .elasticity import G_DEFAULT, ElasticSolution, solve_elasticity


def densities(grain_density: float, porosity: float, water_density: float = 1000.0):
    """(rho_dry, rho_sat) in kg/m^3 from grain density and porosity."""
    if not grain_density > 0:
        raise ValueError(f"grain_density = {grain_density} must be > 0 (kg/m^3)")
    if not 0.0 <= porosity < 1.0:
        raise ValueError(f"porosity = {porosity} must satisfy 0 <= n < 1")
    if not water_density > 0:
        raise ValueError(f"water_density = {water_density} must be > 0 (kg/m^3)")
    rd = (1.0 - porosity) * grain_density
    return rd, rd + porosity * water_density


def _check_polyline(water_table):
    wt = np.asarray(water_table, float)
    if wt.ndim != 2 or wt.shape[1] != 2 or len(wt) < 2 or np.any(np.diff(wt[:, 0]) <= 0):
        raise ValueError("water_table must be a polyline [[x, y], ...] (>= 2 points, "
                         "x strictly increasing)")
    return wt


def head(x, water_table) -> np.ndarray:
    """Piezometric level h(x) (m) by linear interpolation (constant beyond the ends)."""
    wt = _check_polyline(water_table)
    return np.interp(x, wt[:, 0], wt[:, 1])


def head_slope(x, water_table) -> np.ndarray:
    """dh/dx of the polyline (zero beyond its ends)."""
    wt = _check_polyline(water_table)
    slopes = np.diff(wt[:, 1]) / np.diff(wt[:, 0])
    i = np.clip(np.searchsorted(wt[:, 0], x, side="right") - 1, 0, len(slopes) - 1)
    s = slopes[i]
    return np.where((x < wt[0, 0]) | (x > wt[-1, 0]), 0.0, s)


def pore_pressure(x, y, water_table, water_density: float = 1000.0, g: float = G_DEFAULT):
    """Hydrostatic pore pressure (Pa, compression positive); zero above the line or if dry."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if water_table is None:
        return np.zeros(np.broadcast(x, y).shape)
    return water_density * g * np.maximum(head(x, water_table) - y, 0.0)


def pore_pressure_gradient(x, y, water_table, water_density=1000.0, g=G_DEFAULT):
    """(dp/dx, dp/dy) = rho_w g (h'(x), -1) below the line, zero above."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if water_table is None:
        z = np.zeros(np.broadcast(x, y).shape)
        return z, z
    wet = y < head(x, water_table)
    gw = water_density * g
    return np.where(wet, gw * head_slope(x, water_table), 0.0), np.where(wet, -gw, 0.0)


def effective_body_force(water_table, rho_dry, rho_sat, water_density=1000.0, g=G_DEFAULT):
    """Body force on the skeleton ``rho g - grad p`` (N/m^3) as a callable f(x, y)."""
    def f(x, y):
        if water_table is None:
            return 0.0 * x, -rho_dry * g + 0.0 * x
        wet = y < head(x, water_table)
        px, py = pore_pressure_gradient(x, y, water_table, water_density, g)
        rho = np.where(wet, rho_sat, rho_dry)
        return -px, -rho * g - py
    return f


@dataclass
class GroundwaterSolution:
    """Effective-stress solution plus the hydrostatic pore pressure.

    ``stress_at`` returns total (``sxx`` ...) and effective (``sxx_eff`` ...) stresses,
    tension positive, and ``p`` (compression positive): ``s = s_eff - p`` on the diagonal.
    """
    skeleton: ElasticSolution
    water_table: object
    water_density: float = 1000.0
    g: float = G_DEFAULT
    total_s: float = 0.0  # mesh + assembly + solve, set by fem_reference.dike.solve_dike
    n_dofs: int = 0

    @property
    def mesh(self):
        return self.skeleton.mesh

    @property
    def solve_s(self) -> float:
        return self.skeleton.solve_s

    def pore_pressure_at(self, points) -> np.ndarray:
        x = np.asarray(points, float)
        return pore_pressure(x[0], x[1], self.water_table, self.water_density, self.g)

    def displacement_at(self, points):
        return self.skeleton.displacement_at(points)

    def stress_at(self, points) -> dict[str, np.ndarray]:
        eff = self.skeleton.stress_at(points)
        p = self.pore_pressure_at(points)
        p = np.where(np.isnan(eff["sxx"]), np.nan, p)
        out = {k: eff[k] - (p if k != "sxy" else 0.0) for k in ("sxx", "syy", "sxy", "szz")}
        out["p"] = p
        out.update({k + "_eff": v for k, v in eff.items()})
        return out


def solve_groundwater(mesh, E: float, nu: float, water_table, rho_dry: float, rho_sat: float,
                      water_density: float = 1000.0, g: float = G_DEFAULT, order: int = 2
                      ) -> GroundwaterSolution:
    """Effective-stress solve with hydrostatic pore pressure below ``water_table``.

    ``water_table`` is the piezometric polyline [[x, y], ...] (None: dry, ``rho_dry``
    everywhere). The mesh should have the line embedded (see ``fem_reference.mesh``) so
    that the density jump and the kink of ``p`` fall on element edges.
    """
    if not (rho_sat >= rho_dry > 0):
        raise ValueError(f"densities rho_dry = {rho_dry}, rho_sat = {rho_sat}: need "
                         "0 < rho_dry <= rho_sat")
    if water_table is not None:
        _check_polyline(water_table)
    f = effective_body_force(water_table, rho_dry, rho_sat, water_density, g)
    sk = solve_elasticity(mesh, E, nu, f, order=order)
    return GroundwaterSolution(sk, water_table, water_density, g)
