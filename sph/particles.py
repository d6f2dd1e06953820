"""Particle state as a struct of arrays.

One set of arrays holds every particle; ``kind`` says which layer a particle belongs to:

- ``WATER``: pore or free water (paper's liquid layer, eq. 3),
- ``SOIL``:  soil skeleton (solid layer, eq. 4),
- ``WALL``:  fixed boundary particles (Takeda et al. 1994; Morris et al. 1997).

Water and soil particles overlap in space (two computing layers); each physics sum picks the
neighbours of the layer it needs. ``ids`` is a particle's identity: arrays are re-ordered by
cell for memory locality, so read fields through ``ids`` (``Particles.by_id``).
Stress is stored tension-positive as (xx, yy, xy, zz) for the plane-strain skeleton.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

WATER = np.int8(0)
SOIL = np.int8(1)
WALL = np.int8(2)
KIND_NAMES = {0: "water", 1: "soil", 2: "wall"}


@dataclass
class Particles:
    """All per-particle arrays. Shapes: (N, dim) for vectors, (N,) for scalars."""

    x: np.ndarray            # position [m]
    v: np.ndarray            # velocity [m/s]
    rho: np.ndarray          # (partial) density [kg/m^3]
    m: np.ndarray            # mass [kg] (per unit thickness in 2D: kg/m)
    kind: np.ndarray         # WATER | SOIL | WALL
    rho0: np.ndarray         # reference (partial) density of eq. (8) [kg/m^3]
    ids: np.ndarray = None   # identity, stable under re-ordering
    x0: np.ndarray = None    # initial position (material point) [m]
    normal: np.ndarray = None  # outward wall normal (walls only; zero elsewhere)
    stress: np.ndarray = None  # effective stress of the skeleton (xx, yy, xy, zz) [Pa]
    porosity: np.ndarray = None  # n of eqs. (3)-(5) (1 for free water, 0 for walls)

    def __post_init__(self):
        n, dim = np.shape(self.x)
        self.x = np.ascontiguousarray(self.x, dtype=np.float64)
        self.v = np.ascontiguousarray(self.v, dtype=np.float64)
        self.rho = np.ascontiguousarray(self.rho, dtype=np.float64)
        self.m = np.ascontiguousarray(self.m, dtype=np.float64)
        self.kind = np.ascontiguousarray(self.kind, dtype=np.int8)
        self.rho0 = np.ascontiguousarray(self.rho0, dtype=np.float64)
        if self.ids is None:
            self.ids = np.arange(n, dtype=np.int64)
        if self.x0 is None:
            self.x0 = self.x.copy()
        if self.normal is None:
            self.normal = np.zeros((n, dim))
        if self.stress is None:
            self.stress = np.zeros((n, 4))
        if self.porosity is None:
            self.porosity = np.where(self.kind == WATER, 1.0, 0.0)
        for f in fields(self):
            a = getattr(self, f.name)
            if a.shape[0] != n:
                raise ValueError(f"particle array '{f.name}' has {a.shape[0]} rows, expected {n}")

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    def count(self, kind) -> int:
        return int(np.count_nonzero(self.kind == kind))

    def arrays(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def permute(self, order: np.ndarray) -> None:
        """Re-order every array in place (used to keep particles sorted by cell)."""
        for f in fields(self):
            a = getattr(self, f.name)
            a[...] = a[order]

    def by_id(self, name: str) -> np.ndarray:
        """Field ``name`` in the order of particle ids (the order the case created them)."""
        out = np.empty_like(getattr(self, name))
        out[self.ids] = getattr(self, name)
        return out

    def copy(self) -> "Particles":
        return Particles(**{k: v.copy() for k, v in self.arrays().items()})


def lattice(lo, hi, dx, offset=0.5):
    """Points of a regular lattice of spacing dx filling the box [lo, hi] (cell centres)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    axes = [lo[a] + dx * (np.arange(int(round((hi[a] - lo[a]) / dx))) + offset) for a in range(lo.size)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)
