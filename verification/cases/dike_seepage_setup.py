"""Set-up of the SPH seepage dike (issue 12; docs/sph_seepage.md, "The dike"): the default spacing,
the flow's inertia numbers, the river's free water against the riverside slope, the soil and pore
water of ``verification.lattice.dike_particles``, the walls, and the inflow / surface-outflow
regions that hold the river and take the landside's water away. ``dike_seepage_sph.py`` runs it
and compares it with the FEM. ``RIVER_WATER`` says how the river and the pore water at its bed and
slope are laid out: on two fixed lattices (``"fixed"``, the default) or on layers graded normal to
the soil face with the sampled porosity (``"graded"``, ``graded_river_water``: the water's volumes
tile the transition; measured, it does not change the dike's discharge: docs/sph_seepage.md, "Water
graded normal to the soil faces").
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sph.flow_regions import FlowRegions, InflowRegion, OutflowRegion
from sph.particles import SOIL, WALL, WATER, Particles, lattice
from sph.soil_boundary import slip_by_orientation
from sph.soil_params import SoilParams

from ..geometry import DikeGeometry
from ..lattice import dike_particles as lattice_dike_particles

RHO_W = 1000.0
G = 9.81
POROSITY = 0.4
FREE_POROSITY = 0.7        # sampled porosity above which a water particle counts as free water
ROWS = 3                   # foundation rows of the default spacing dx = foundation depth / ROWS
# How the river's water and the pore water at its bed and slope are laid out (dike_particles):
# "fixed" (two fixed lattices) or "graded" (layers graded normal to the soil face; docs/sph_seepage.md)
RIVER_SETUPS = ("fixed", "graded")
RIVER_WATER = "fixed"


def default_spacing(geom: DikeGeometry, rows: int = ROWS) -> float:
    """dx = foundation depth / rows (module docstring: the soil's top row ends at the ground)."""
    return geom.foundation_depth / rows


def inertia_number(geom: DikeGeometry, k: float, porosity: float = POROSITY, g: float = G) -> float:
    """Pi = v^2 / (2 g dH), v = k dH / (n L) the mean pore velocity: Pi = k^2 dH / (2 g n^2 L^2)
    (L, dH from the river on the riverside slope to the landside toe)."""
    hr, hl = geom.river_level, geom.landside_water_level
    x_in = geom.x_riverside_toe + geom.riverside_slope * (hr - geom.foundation_depth)
    L = geom.x_landside_toe - x_in
    dH = hr - hl
    return k ** 2 * dH / (2 * g * porosity ** 2 * L ** 2)


def exit_inertia_number(geom: DikeGeometry, k: float, porosity: float = POROSITY, g: float = G) -> float:
    """The same at the seepage face, where the flow is fastest: the pore velocity of water leaving
    along the landside slope under the gradient sin(beta) = 1 / sqrt(1 + m^2) (m the slope, h:v),
    v = k sin(beta) / n, its velocity head over the head drop: (k sin(beta) / n)^2 / (2 g dH)."""
    dH = geom.river_level - geom.landside_water_level
    v = k / math.sqrt(1.0 + geom.landside_slope ** 2) / porosity
    return v ** 2 / (2 * g * dH) if dH > 0 else 0.0


class SurfaceOutflow(OutflowRegion):
    """An ``OutflowRegion`` box (no level) that takes only the water that has left the soil:
    sampled porosity >= ``n_free`` and centre more than ``clearance`` above ``ground(x)``.
    The plain box would take the pore water under the landside surface too."""

    def __init__(self, x0, x1, ground, clearance, spacing, mass, n_free=FREE_POROSITY, y_top=10.0):
        super().__init__(x0, x1, -1.0, y_top, spacing, mass, y_top=y_top, hold_level=False)
        self.ground = ground
        self.clearance = float(clearance)
        self.n_free = float(n_free)

    def members(self, P) -> np.ndarray:
        sel = super().members(P)
        return sel & (P.porosity >= self.n_free) & (P.x[:, 1] > self.ground(P.x[:, 0]) + self.clearance)


@dataclass
class DikeSetup:
    P: Particles
    lo: tuple
    hi: tuple
    regions: FlowRegions
    geometry: DikeGeometry
    spacing_free: float
    mass: float
    y_bed: float
    counts: dict


def river_water(geom: DikeGeometry, soil: np.ndarray, dx: float, s: float):
    """Free river water on the s-lattice: above the soil's top row volumes on the bed (y_bed),
    above the ground surface, at least (dx + s)/2 from every soil particle (the spacing across the
    face of the dam's reservoirs), up to the last whole row below the river level."""
    hr = geom.river_level
    bed = soil[soil[:, 0] < geom.x_riverside_toe]
    y_bed = float(bed[:, 1].max()) + 0.5 * dx
    if hr <= y_bed + s:
        return np.zeros((0, 2)), y_bed
    x_end = geom.x_riverside_toe + geom.riverside_slope * (hr - geom.foundation_depth)
    top = y_bed + math.floor((hr - y_bed) / s) * s
    pts = lattice((0.0, y_bed), (math.ceil(x_end / s) * s, top), s)
    d, _ = cKDTree(soil).query(pts)
    keep = (d >= 0.5 * (dx + s) - 1e-9) & (pts[:, 1] >= geom.ground_surface_y(pts[:, 0]))
    return pts[keep], y_bed


def graded_river_water(geom: DikeGeometry, soil: np.ndarray, pore: np.ndarray, dx: float, porosity: float,
                       face_sum: float = 1.0):
    """The river and the pore water next to its bed and the riverside slope on layers graded normal to
    the soil surface with the sampled porosity (``seepage_sph.graded_water``): the water's volumes
    m / (n rho_w) tile the transition, where the two fixed lattices (dx, s, (dx + s)/2 apart) leave
    them 8% short in the top pore rows and 4% over in the first free rows (docs/sph_seepage.md). The
    face is the bed (y_bed, the top of the soil's top row volumes) from the left wall to the riverside
    toe and the riverside slope; the layers run from the foundation's lowest row (d = dx/2 - y_bed)
    to the river level: below the surface they replace the lattice's pore water within y_bed of the
    face (and stay below the starting line), above it they are the river (whole strips below the
    level). Returns (pore water, free water, y_bed)."""
    from .seepage_sph import face_porosity_profile, graded_water
    hr = geom.river_level
    bed = soil[soil[:, 0] < geom.x_riverside_toe]
    y_bed = float(bed[:, 1].max()) + 0.5 * dx
    x_t = geom.x_riverside_toe
    dh = geom.dike_height
    face = np.array([(0.0, y_bed), (x_t, y_bed), (x_t + geom.riverside_slope * dh, y_bed + dh)])
    pts, d = graded_water(face, dx, porosity, 0.5 * dx - y_bed, hr - y_bed + dx, face_sum, side=1.0)
    a = np.sqrt(porosity / face_porosity_profile(dx, porosity, face_sum)(d)) * dx
    # distance of the lattice's pore water to the face (its two segments)
    def seg_dist(p, a0, b0):
        u = b0 - a0
        t = np.clip(((p - a0) @ u) / (u @ u), 0.0, 1.0)
        return np.linalg.norm(p - (a0 + t[:, None] * u), axis=1)
    dist = np.minimum(seg_dist(pore, face[0], face[1]), seg_dist(pore, face[1], face[2]))
    keep = dist > y_bed - 1e-9
    wt = geom.water_table_y(pts[:, 0])
    new_pore = pts[(d < 0) & (pts[:, 1] < wt) & (pts[:, 1] > 0) & (pts[:, 0] > 0)]
    free = pts[(d > 0) & (pts[:, 1] + 0.5 * a <= hr + 1e-12) & (pts[:, 0] > 0)]
    return np.vstack([pore[keep], new_pore]), free, y_bed


def dike_particles(geom: DikeGeometry, dx: float, params: SoilParams, c0: float, layers: int = 3,
                   every: int = 20, river: str | None = None, porosity_support: str = "full") -> DikeSetup:
    """Particles and regions of the seepage dike (module docstring). ``river`` (default ``RIVER_WATER``):
    ``"fixed"``, the river on the s-lattice (``river_water``) and the pore water on the soil's, or
    ``"graded"``, both on layers graded normal to the bed and the riverside slope
    (``graded_river_water``, with the face sum of the run's sampler ``porosity_support``)."""
    river = RIVER_WATER if river is None else river
    if river not in RIVER_SETUPS:
        raise ValueError(f"parameter 'river' must be one of {', '.join(RIVER_SETUPS)} (got {river!r})")
    n = params.porosity
    s = math.sqrt(n) * dx
    m = n * RHO_W * dx * dx
    P0, lo, hi, counts = lattice_dike_particles(geom, params, dx=dx, layers=layers, rho_w=RHO_W, c0=c0, g=G,
                                                pore_water="biot")
    soil = P0.x[P0.kind == SOIL]
    pore = P0.x[P0.kind == WATER]
    walls = P0.x[P0.kind == WALL]
    wn = P0.normal[P0.kind == WALL]
    if river == "graded" and geom.river_level > geom.foundation_depth:
        from sph.seepage_interface import InterfacePorosity
        from types import SimpleNamespace
        face_sum = InterfacePorosity(porosity_support).face_sum(SimpleNamespace(h=1.3 * dx, dx=dx, dim=2))
        pore, free, y_bed = graded_river_water(geom, soil, pore, dx, n, face_sum)
    else:
        free, y_bed = river_water(geom, soil, dx, s)
    # the left end wall raised to the river level + layers rows (same columns, outward normal -x)
    left = walls[:, 0] < 0
    cols = np.unique(np.round(walls[left, 0], 12))
    y0 = walls[left, 1].max()
    y_top = max(geom.river_level, geom.foundation_depth) + (layers + 1) * dx
    ys = y0 + dx * np.arange(1, max(int(math.ceil((y_top - y0) / dx)), 0) + 1)
    extra = np.array([(c, y) for c in cols for y in ys]).reshape(-1, 2)
    walls = np.vstack([walls, extra])
    wn = np.vstack([wn, np.tile([-1.0, 0.0], (len(extra), 1))])
    # walls next to soil continue the pore water's partial density, the others the free water's
    # (InterfacePorosity resets both every evaluation)
    near_soil = cKDTree(soil).query(walls)[0] < 2.6 * dx
    rho_wall = np.where(near_soil, n * RHO_W, RHO_W)
    x = np.vstack([soil, pore, free, walls])
    kind = np.r_[np.full(len(soil), SOIL), np.full(len(pore) + len(free), WATER),
                 np.full(len(walls), WALL)].astype(np.int8)
    rho = np.r_[np.full(len(soil), params.rho_bar), np.full(len(pore), n * RHO_W), np.full(len(free), RHO_W),
                rho_wall]
    rho0 = rho.copy()
    mass = np.r_[np.full(len(soil), params.rho_bar * dx * dx), np.full(len(pore) + len(free), m),
                 rho_wall * dx * dx]
    por = np.r_[np.full(len(soil), n), np.full(len(pore), n), np.ones(len(free)), np.zeros(len(walls))]
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=mass, kind=kind, rho0=rho0,
                  normal=np.vstack([np.zeros((len(soil) + len(pore) + len(free), 2)), wn]), porosity=por)
    P.slip[P.kind == WALL] = slip_by_orientation(P.normal[P.kind == WALL])
    # 1D geostatic effective stress under the starting line (tension positive): the weight of the
    # soil above, buoyant where submerged; sxx = szz = K0 syy
    xs, yv = soil[:, 0], soil[:, 1]
    yg = geom.ground_surface_y(xs)
    wet = np.maximum(np.minimum(geom.water_table_y(xs), yg) - yv, 0.0)
    syy = -(1 - n) * G * (params.rho_s * (yg - yv) - RHO_W * wet)
    st = np.zeros((len(soil), 4))
    st[:, 1] = syy
    st[:, 0] = params.K0 * syy
    st[:, 3] = params.K0 * syy
    P.stress[P.kind == SOIL] = st
    W = geom.foundation_width
    hi = (hi[0], max(hi[1], y_top + 2 * dx))
    inflow = []
    if len(free):
        # whole columns of the free-water lattice (which starts at x = 0): the target mass is the
        # strip's width times the column, so a strip ending inside a column would miss its share
        x1 = math.floor((geom.x_riverside_toe - (2 * 1.3 * dx + dx)) / s) * s
        inflow = [InflowRegion(0.0, x1, y_bed, geom.river_level, s, m, RHO_W, c0, G)]
    x_lo, x_hi = lo[0], hi[0]
    outflow = [SurfaceOutflow(geom.x_landside_crest, x_hi, geom.ground_surface_y, 0.25 * dx, s, m, y_top=hi[1])]
    sinks = [OutflowRegion(x_lo, x_hi, lo[1], 1.0, s, m, y_top=-0.5 * dx, hold_level=False),
             OutflowRegion(x_lo, -0.5 * dx, lo[1], 1.0, s, m, y_top=hi[1], hold_level=False),
             OutflowRegion(W + 0.5 * dx, x_hi, lo[1], 1.0, s, m, y_top=hi[1], hold_level=False)]
    regions = FlowRegions(inflow, outflow, every=every, sinks=sinks)
    counts = {"soil": len(soil), "pore_water": len(pore), "free_water": len(free), "wall": len(walls)}
    return DikeSetup(P, lo, hi, regions, geom, s, m, y_bed, counts)
