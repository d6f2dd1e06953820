"""Inflow / outflow regions and the free-water / pore-water porosity (sph/flow_regions.py, sph/seepage_interface.py; issue 12).

Truths: mass conservation (every kg added or removed is counted, to round-off), the hydrostatic
base pressure of a reservoir at the held level (rho g (level - y) within a stated tolerance),
ids (a removed id is gone, never reused), the porosity's limits (1 in free water, n inside the
soil, also next to a wall) and its continuity across the soil surface, and the slope of a
linear history.
"""
from __future__ import annotations

import numpy as np
import pytest

from sph import physics
from sph.config import SPHConfig
from sph.flow_regions import FlowRegions, InflowRegion, OutflowRegion, hydrostatic_density
from sph.seepage_interface import InterfacePorosity
from sph.particles import SOIL, WALL, WATER, Particles, lattice
from sph.simulation import Simulation
from verification.cases.tank import box_walls, hydrostatic_tank

RHO = 1000.0
C0 = 20.0
G = 9.81
QUIET = dict(log=lambda *_: None)


def _tank(width=0.2, height=0.08, dx=0.01, damping=0.0):
    P, lo, hi = hydrostatic_tank(2, width, height, dx, RHO, C0, wall_slip="no_slip")
    cfg = SPHConfig(dim=2, dx=dx, dt=0.1 * 1.3 * dx / C0, domain_lo=lo, domain_hi=hi, c0=C0, alpha=0.05,
                    viscosity=1e-3, density_reinit_every=0, damping=damping)
    return P, cfg


def _water_mass(sim):
    P = sim.particles
    return float(P.m[P.kind == WATER].sum())


def test_inflow_fills_a_reservoir_to_the_level_and_holds_it():
    """A tank of water 0.08 m deep, an inflow strip over the whole tank at level 0.1 m: after
    filling and settling, the base pressure is hydrostatic for 0.1 m. Tolerance 2% of rho g level:
    the bottom row's pressure of the hydrostatic tank is within 0.5% at rest (tests of the
    hydrostatic tank); the rest allows for one particle of the strip's mass (0.25%) and what the
    waves of the added rows leave. Those rows arrive uncompressed and ring the column at its
    acoustic period 4 level / c0 = 0.02 s (+-20% of the base pressure, undamped by alpha = 0.05), so
    the tank settles under a velocity damping c_d = 200 1/s (about critical for that mode)."""
    dx = 0.01
    P, cfg = _tank(dx=dx, damping=200.0)
    level = 0.1
    sim = Simulation(P, cfg, **QUIET)
    m0 = _water_mass(sim)
    inflow = InflowRegion(0.0, 0.2, 0.0, level, dx, RHO * dx * dx, RHO, C0, G)
    regions = FlowRegions([inflow], [], every=20)
    regions.run(sim, 3000)
    P = sim.particles
    # bookkeeping: what is there = what was there + what was added, to round-off
    assert _water_mass(sim) == pytest.approx(m0 + inflow.total, rel=1e-13)
    assert inflow.total > 0
    # the strip holds its target mass to within one row (the last call may leave less than a row)
    assert abs(inflow.mass_in(P) - inflow.target_mass()) <= inflow.ncol * inflow.mass
    # independent: hydrostatic pressure of a 0.1 m reservoir at the bottom row (y = dx/2)
    sim.evaluate_rates(sim.t)
    w = (P.kind == WATER) & (P.x[:, 1] < dx) & (P.x[:, 0] > 3 * dx) & (P.x[:, 0] < 0.2 - 3 * dx)
    p_ref = RHO * G * (level - 0.5 * dx)
    assert abs(np.mean(sim.ws.p[w]) / p_ref - 1) < 0.02, np.mean(sim.ws.p[w]) / p_ref
    # at rest again: no particle faster than 2% of sqrt(g level)
    assert np.abs(P.v[P.kind == WATER]).max() < 0.02 * np.sqrt(G * level)


def test_outflow_removes_what_entered_and_counts_it_exactly():
    """An outflow box over the right quarter of a tank with water flowing into it from an inflow
    strip on the left (level 0.1 over water at 0.08): removed ids are gone, the mass balance
    closes to round-off, the outflow's history is cumulative."""
    dx = 0.01
    P, cfg = _tank(dx=dx)
    sim = Simulation(P, cfg, **QUIET)
    m0 = _water_mass(sim)
    ids0 = set(sim.particles.ids.tolist())
    inflow = InflowRegion(0.0, 0.05, 0.0, 0.1, dx, RHO * dx * dx, RHO, C0, G)
    outflow = OutflowRegion(0.15, 0.2, 0.0, 0.06, dx, RHO * dx * dx, RHO, C0, G)
    regions = FlowRegions([inflow], [outflow], every=10)
    removed_ids = []
    orig = sim.remove_particles

    def spy(mask):
        gone = orig(mask)
        removed_ids.extend(gone.tolist())
        return gone

    sim.remove_particles = spy
    regions.run(sim, 1500)
    P = sim.particles
    assert outflow.total > 0 and inflow.total > 0
    assert _water_mass(sim) == pytest.approx(m0 + inflow.total - outflow.total, rel=1e-13)
    assert len(removed_ids) * outflow.mass == pytest.approx(outflow.total, rel=1e-13)
    assert not np.isin(removed_ids, P.ids).any()                     # removed ids are gone
    assert len(set(P.ids.tolist())) == P.n                             # ids unique, none reused
    assert set(P.ids.tolist()) - ids0 <= set(range(len(ids0) + 10 ** 6))
    # the outflow strip is at its target mass (it only removes: at most one particle above it)
    assert outflow.mass_in(P) - outflow.target_mass() < outflow.mass
    hist = np.array(outflow.history)
    assert np.all(np.diff(hist[:, 1]) >= 0) and hist[-1, 1] == pytest.approx(outflow.total)
    # a box without level holding removes everything inside it
    box = OutflowRegion(0.0, 0.05, 0.0, 0.1, dx, RHO * dx * dx, RHO, C0, G, hold_level=False)
    inside = int(box.members(P).sum())
    assert box.apply(sim) == inside > 0 and box.members(sim.particles).sum() == 0


def test_rate_is_the_slope_of_the_cumulative_mass():
    r = InflowRegion(0.0, 1.0, 0.0, 1.0, 0.1, 1.0)
    for t in np.linspace(0.0, 2.0, 41):
        r.history.append((t, 3.0 + 2.5 * t))
    assert r.rate(0.5, 2.0) == pytest.approx(2.5, rel=1e-12)
    with pytest.raises(ValueError, match="rate window"):
        r.rate(5.0, 6.0)


def test_region_input_is_checked():
    with pytest.raises(ValueError, match="'x1'"):
        InflowRegion(1.0, 0.5, 0.0, 1.0, 0.1, 1.0)
    with pytest.raises(ValueError, match="'level'"):
        OutflowRegion(0.0, 1.0, 0.5, 0.2, 0.1, 1.0)
    with pytest.raises(ValueError, match="'mass'"):
        InflowRegion(0.0, 1.0, 0.0, 1.0, 0.1, 0.0)
    with pytest.raises(ValueError, match="'every'"):
        FlowRegions(every=0)


def test_target_mass_is_the_hydrostatic_column():
    """M* of a strip = width * int rho(y) dy; against the trapezoid rule on a fine grid."""
    r = InflowRegion(0.0, 0.3, 0.0, 0.25, 0.01, 0.1, RHO, C0, G)
    y = np.linspace(0.0, 0.25, 20001)
    rho = hydrostatic_density(0.25 - y, RHO, RHO * C0 ** 2 / 7, G)
    assert r.target_mass() == pytest.approx(0.3 * np.trapezoid(rho, y), rel=1e-9)


def _transition(dx, n_s, free_water=True, dry_rows=0, support="surface"):
    """A soil block [0, 0.2] x [0, 0.1] (plus ``dry_rows`` rows of dry soil on top; [-0.2, 0.2] wall
    to wall without free water: no convex corner) in a box of walls,
    pore water on its lattice sites below y = 0.1 (V = dx^2), free water on the s = sqrt(n_s) dx
    lattice left of it (no closer than (dx + s)/2 to the soil: the dam's face), air above both; the
    sampler settled at these positions. Returns the simulation and its InterfacePorosity."""
    s = np.sqrt(n_s) * dx
    soil = lattice((0.0 if free_water else -0.2, 0.0), (0.2, 0.1 + dry_rows * dx), dx)
    pore = soil[soil[:, 1] < 0.1]
    free = lattice((-0.2, 0.0), (0.0, 0.1), s) if free_water else np.zeros((0, 2))
    if len(free):
        d = np.min(np.abs(free[:, None, 0] - soil[None, :, 0]) + 0 * free[:, None, 1], axis=1)
        free = free[d >= 0.5 * (dx + s) - 1e-12]
    walls, normals = box_walls((-0.2, 0.0), (0.2, 0.2), dx, 3, open_top=True)
    x = np.vstack([soil, pore, free, walls])
    nw = len(pore) + len(free)
    kind = np.r_[np.full(len(soil), SOIL), np.full(nw, WATER), np.full(len(walls), WALL)].astype(np.int8)
    m_w = n_s * RHO * dx * dx
    rho = np.r_[np.full(len(soil), 1600.0), np.full(len(pore), n_s * RHO), np.full(len(free), RHO),
                np.full(len(walls), RHO)]
    m = np.r_[np.full(len(soil), 1600.0 * dx * dx), np.full(nw, m_w), np.full(len(walls), RHO * dx * dx)]
    P = Particles(x=x, v=np.zeros_like(x), rho=rho, m=m, kind=kind, rho0=rho.copy(),
                  normal=np.vstack([np.zeros((len(soil) + nw, 2)), normals]),
                  porosity=np.r_[np.full(len(soil), n_s), np.full(len(pore), n_s), np.ones(len(free)),
                                 np.zeros(len(walls))])
    cfg = SPHConfig(dim=2, dx=dx, dt=1e-5, domain_lo=(-0.25, -0.05), domain_hi=(0.25, 0.3))
    sampler = InterfacePorosity(support)
    sim = Simulation(P, cfg, rate_functions=[sampler, physics.water_rates], **QUIET)
    sampler(sim.particles, cfg, sim.neighbour_list(), sim.ws, None, 0.0, sim.stats)
    return sim, sampler


@pytest.mark.parametrize("support, atol", [("full", 0.01), ("surface", 1e-9)])
def test_interface_porosity_limits_and_continuity(support, atol):
    """Free water against a soil block's face (the dam's set-up), pore water inside: n = 1 far out
    (also next to the wall), = n_s inside (also next to the wall; ``"full"`` up to the lattice's
    kernel-sum ripple, 1e-3, clipped at 1), monotone across the face along the base row and at
    mid-height; the jump between neighbouring particles across the face no larger than twice the
    whole contrast spread over one kernel support, 2 (1 - n_s) step / (2h) (a sampler that jumps at
    2h, as PoreWater.sample does, jumps by the whole 1 - n_s)."""
    dx = 0.01
    n_s = 0.4
    sim, _ = _transition(dx, n_s, support=support)
    P = sim.particles
    w = P.kind == WATER
    s = np.sqrt(n_s) * dx
    for y0 in (0.5 * dx, 0.05):
        row = w & (np.abs(P.x[:, 1] - y0) < 0.5 * s)
        order = np.argsort(P.x[row, 0])
        xr, nr = P.x[row, 0][order], P.porosity[row][order]
        assert np.all(nr[xr < -2.6 * dx - s] == 1.0)                        # free water, also at the wall
        inside = xr > 2.6 * dx
        assert np.allclose(nr[inside], n_s, atol=atol), nr[inside].max()    # soil, also next to the wall
        assert np.all(np.diff(nr) <= 1e-3)                                  # monotone into the soil
        step = np.diff(xr).max()
        assert np.max(np.abs(np.diff(nr))) < 2 * (1 - n_s) * step / (2 * 1.3 * dx)


def test_interface_porosity_is_the_soils_at_a_surface_with_air_above():
    """Pore water filling a uniform soil block (n_s everywhere) up to its surface, air above it (no
    free water), and under dry soil (the dike's foundation under its dry body): the water's porosity
    is the soil's, n_s, in every row, the top row included, so Biot's p_f grad n on the water is zero
    there (its difference form, exactly, for a uniform n). Truth: the mixture's porosity of a
    uniform soil. The default, centred form (``support="full"``) rises to about 0.54 in the top row
    (docs/sph_seepage.md), which the same check sees."""
    from sph.pore_water import porosity_gradient_force
    dx = 0.01
    n_s = 0.4
    for dry_rows in (0, 3):
        sim, _ = _transition(dx, n_s, free_water=False, dry_rows=dry_rows)
        P, ws = sim.particles, sim.ws
        w = np.flatnonzero(P.kind == WATER)
        # away from the side walls exactly n_s; in the corner where a wall meets the free surface
        # c = S_soil / (S_face (1 - S_wall)) is short of 1 by the wall's share of the air (2e-3 in n)
        mid = w[np.abs(P.x[w, 0]) < 0.2 - 2.6 * dx - 1e-9]
        assert np.max(np.abs(P.porosity[mid] - n_s)) < 1e-12, (dry_rows, P.porosity[mid].max())
        assert np.max(np.abs(P.porosity[w] - n_s)) < 5e-3, (dry_rows, P.porosity[w].max())
        nl = sim.neighbour_list()
        p = np.zeros(P.n)
        p[w] = n_s * RHO * G * (0.1 - P.x[w, 1])               # the layer's partial stress n p_f
        dv = np.zeros((P.n, 2))
        L = np.broadcast_to(np.eye(2), (P.n, 2, 2)).copy()
        porosity_gradient_force(P.x, P.m, P.rho, P.porosity, p, True, P.kind, w, nl.start, nl.index,
                                sim.config.h, nl.box, nl.periodic, L, 1.0, dv)
        inner = w[np.abs(P.x[w, 0]) < 0.2 - 2 * 2.6 * dx]      # no neighbour in the corners
        assert np.max(np.abs(dv[inner])) < 1e-12 * G
    sim, _ = _transition(dx, n_s, free_water=False, support="full")
    P = sim.particles
    top = (P.kind == WATER) & (P.x[:, 1] > 0.1 - dx)
    assert P.porosity[top].mean() > n_s + 0.05                # the centred form's defect, seen


def test_dam_comparison_against_the_fem_is_zero_for_the_fem_itself_and_sees_a_shift():
    """The SPH/FEM comparison rows of the dam: a 'SPH' snapshot that is the FEM's own pressure and
    phreatic line gives 0; a line 1 dx high and a pressure 10% high give 1 dx and 0.1."""
    from types import SimpleNamespace

    from verification.cases.seepage_sph import dupuit_discharge, fem_comparison_rows, fem_dam
    L, h1, h2, dx = 0.3, 0.3, 0.06, 0.03
    r = SimpleNamespace(length=L, h1=h1, h2=h2, height=h1 + 2 * dx, k=0.1, dx=dx, correction="both",
                        q_dupuit=dupuit_discharge(0.1, L, h1, h2))
    fem = fem_dam(r, element_size=h1 / 10)
    soil = lattice((0.0, 0.0), (L, r.height), dx)
    p = fem.pore_pressure_at(soil.T, clip=True)
    cols = np.arange(0.5 * dx, L, dx)
    for shift, scale in ((0.0, 1.0), (dx, 1.1)):
        r.snapshot = {"x": soil, "p_f": scale * p, "in_soil": np.ones(len(soil), bool), "soil_x": soil,
                      "soil_p": scale * p, "phreatic": np.column_stack([cols, fem.phreatic_y(cols) + shift])}
        rows = {(row["quantity"], row["metric"]): row["value"] for row in fem_comparison_rows(r, fem)}
        assert rows[("p", "rel_l2_vs_fem")] == pytest.approx(scale - 1.0, abs=1e-12)
        assert rows[("p_instant", "rel_l2_vs_fem")] == pytest.approx(scale - 1.0, abs=1e-12)
        assert rows[("", "phreatic_mean_dist_dx")] == pytest.approx(shift / dx, abs=1e-9)
        assert rows[("", "phreatic_max_dist_dx")] == pytest.approx(shift / dx, abs=1e-9)
    # the FEM's own discharge error at this coarse mesh: the gate's order (docs/fem_seepage.md)
    assert abs(rows[("", "fem_discharge_rel_err")]) < 0.01


def _slab(correction, t_end, walls=None, **options):
    from verification.cases.slab_channel import run_slab_channel
    return run_slab_channel(t_end=t_end, t_steady=0.4, correction=correction, model_options=options or None,
                            walls=walls)


def test_slab_channel_between_no_slip_walls_has_no_wall_friction():
    """The slab channel closed by impermeable no-slip walls below and above (periodic in x only):
    Darcy's discharge has no wall friction, so q = k (g_x / g)(L / L_s) still. This checks that the
    water's artificial viscosity (alpha = 0.1, computed against the walls' own velocity at rest)
    does not act as a wall friction on the seepage along the dam's base: measured -0.08% (0.4-1.4 s;
    alpha 0.02: +0.9%). Tolerance 3%, as for the periodic channel."""
    from sph.kinds import NO_SLIP
    r = _slab("both", 1.4, walls=NO_SLIP)
    assert abs(r["q_rel_err"]) < 0.03, r["q_rel_err"]


def test_slab_channel_discharge_is_darcys_across_the_soil_faces():
    """Water driven by a body force g_x = 2 m/s^2 through a rigid soil slab (L_s = 0.06 m, n = 0.4,
    k = 0.1 m/s) and a free-water slab, periodic in x and y (``slab_channel.slab_channel``): the
    flux crosses a soil face twice per period, so whatever a face adds to or takes from the
    resistance shows in the discharge. Truth: q = k (g_x / g)(L / L_s) (Darcy in the soil, no
    resistance in free water, q continuous). Corrected model with the seepage model as the dam
    runs it (dx = 0.01 m, h / L_s = 0.22). Tolerance 3%: measured -0.4% (window 0.4-3 s, and
    0.4-1.4 s); the artificial viscosity alone costs about 2% here (alpha 0.02: +2.9%). Without the
    transition drag the same run is +12.3% (docs/sph_seepage.md), so the check fails if a face's
    resistance is lost again. Also: the water mass in the soil slab is steady (first against last
    third of the window, within 4%: a particle is 1/54 = 1.9% of it, and the in-out crossing
    flicker of 0.25 s means is +-2%; measured 1.0154 / 1.0163 of n rho_w L_s H over 0.4-3 s)."""
    r = _slab("both", 2.0)
    assert abs(r["q_rel_err"]) < 0.03, r["q_rel_err"]
    assert abs(r["soil_mass_last"] - r["soil_mass_first"]) < 0.04, (r["soil_mass_first"], r["soil_mass_last"])


def _kernel_sum_offset(sim):
    """rho_i - sum_j m_j W_ij over the water (periodic box), by id."""
    from sph.kernels import kernel
    P = sim.particles
    w = np.flatnonzero(P.kind == WATER)
    d = P.x[w][:, None, :] - P.x[w][None, :, :]
    box = np.array(sim.config.domain_hi) - np.array(sim.config.domain_lo)
    d -= box * np.round(d / box)
    W = kernel(np.linalg.norm(d, axis=2), sim.config.h, 2)
    return dict(zip(P.ids[w].tolist(), P.rho[w] - W @ P.m[w]))


@pytest.mark.parametrize("form, bound", [("kernel_sum", 1e-4), ("as_correction", None)])
def test_water_partial_density_stays_its_kernel_sum(form, bound):
    """The water layer's partial density is its mass per mixture volume; with one particle mass
    that is the particles' own kernel sum sum_j m_j W_ij. The seepage model's continuity
    (``WaterContinuity("kernel_sum")``) is that sum's exact time derivative, so rho_i - sum_j m_j W_ij
    stays what it was (to the RK2 time error: measured 1.6e-6 rho_w over 800 steps of the slab
    channel; bound 1e-4). The corrected continuity (L_i in eq. 6) is the rate of no sum: on the same
    run it drifts by up to 3.8e-2 rho_w (a pressure error of K_f times that), which is how the
    corrected dam hid water in its soil (docs/sph_seepage.md). The second case checks that the
    check sees that drift (it must exceed 10x the bound)."""
    from verification.cases.slab_channel import slab_channel
    ch = slab_channel(correction="both", model_options={"continuity": form})
    a = _kernel_sum_offset(ch.sim)
    ch.sim.run(800)
    b = _kernel_sum_offset(ch.sim)
    drift = max(abs(b[k] - a[k]) for k in a) / RHO
    if bound is not None:
        assert drift < bound, drift
    else:
        assert drift > 1e-3, drift


@pytest.mark.xfail(strict=True, reason=(
    "measured defect of the free-water / soil transition under standing water (docs/sph_seepage.md, "
    "'The hydrostatic limit and the porosity at a free surface'): over a 3-row soil layer (dx = 0.03 m, "
    "0.3 s, the dike's river over its bed) the soil's time-mean p is 10.5% (L2) off hydrostatic with the "
    "dike's model, rows -122 / +325 / +393 Pa (bottom to top) against 3155 / 2861 / 2567 Pa; 12.5% "
    "uncorrected, 10.6% with the dam's model, 7.1% with porosity_support='surface'. The flowing dike has "
    "the same excess under its river (+20..+55 mm of head) and loses the head at its riverside toe. Cause: "
    "the two fixed lattices (dx, s) against the smooth sampled porosity, the water's volumes do not tile "
    "the transition (volume sum 0.92-1.04); graded rows pass (next test). Graded set-ups of the flowing dike and "
    "dam do not change their discharge (docs/sph_seepage.md, 'Water graded normal to the soil faces')"))
def test_standing_water_over_a_soil_layer_is_hydrostatic():
    """No flow: free water standing over a soil layer, pore water filling it (run_standing_bed). Truth:
    p = rho_w g (level - y) in the soil, the level the free water's top; within 5% (relative L2 over
    the rows' time means, the acceptance for p of issue 12), as the hydrostatic limit of any seepage
    case with a river must be."""
    from verification.cases.seepage_sph import run_standing_bed
    r = run_standing_bed(correction="both", model_options=dict(continuity="as_correction", transition_drag=False))
    err = np.sqrt(np.sum((r["p"] - r["p_exact"]) ** 2) / np.sum(r["p_exact"] ** 2))
    assert err < 0.05, err


def test_standing_water_over_a_graded_lattice_is_hydrostatic():
    """The same bed with the water on rows graded with the sampled porosity (spacing sqrt(n_s / n) dx,
    ``graded_water_rows``: the water's volumes m / (n rho_w) tile the transition): the soil's
    time-mean p within 5% of hydrostatic (relative L2; measured 3.8% corrected at 0.3 s, rows -154 /
    +109 / -17 Pa; 4.6% uncorrected, 4.1% with the dam's model, 4.7% over 0.3-0.6 s). Truth:
    p = rho_w g (level - y). So the fixed-lattice bed's 10.5% above is its initial arrangement, not the
    pressure and interaction terms as such."""
    from verification.cases.seepage_sph import run_standing_bed
    r = run_standing_bed(correction="both", model_options=dict(continuity="as_correction", transition_drag=False),
                         graded=True)
    err = np.sqrt(np.sum((r["p"] - r["p_exact"]) ** 2) / np.sum(r["p_exact"] ** 2))
    assert err < 0.05, err


def water_volume_sum(sim, idx):
    """sum_j V_j W_ij at the particles ``idx`` over the water and the walls, V_j = m_j / rho_j with the
    sampled porosity's partial density n_j rho_w for the water (its volume at rest) and dx^2 for the walls."""
    from scipy.spatial import cKDTree
    from sph.kernels import kernel
    P, h = sim.particles, sim.config.h
    ww = np.flatnonzero((P.kind == WATER) | (P.kind == WALL))
    V = np.where(P.kind[ww] == WATER, P.m[ww] / (np.maximum(P.porosity[ww], 1e-12) * RHO), sim.config.dx ** 2)
    tree = cKDTree(P.x[ww])
    return np.array([np.sum(V[nb] * kernel(np.linalg.norm(P.x[ww[nb]] - P.x[i], axis=1), h, 2))
                     for i, nb in zip(idx, tree.query_ball_point(P.x[idx], 2 * h))])


@pytest.mark.parametrize("graded", [False, True])
def test_dam_water_graded_normal_to_the_face_tiles_the_transition(graded):
    """The dam's water at its upstream face at t = 0 (dx = 0.03 m, the sampler of the run): volumes that
    tile space have a kernel sum of 1 (eq. 1's partition of unity, to the kernel's quadrature error:
    1e-3 on a lattice). On the two fixed lattices (dx in the soil, s = sqrt(n) dx outside, (dx + s)/2
    apart) the water's volumes m / (n rho_w) with the smoothly sampled n do not: 0.92 in the top pore
    column, 1.04 in the first free ones (docs/sph_seepage.md); graded columns (``graded_water``,
    spacing sqrt(n_s / n) dx normal and along the face) do, to 2.5%: the spacing changes by up to 30%
    within one h there, a second-order quadrature error of a few 1e-3 per 10% (measured within 1.6%).
    The fixed lattices must miss by more than 5%, so the check sees the defect."""
    from verification.cases.seepage_sph import build_dam
    run = build_dam(dx=0.03, correction="both", graded=graded)
    sim = run.sim
    P = sim.particles
    w = np.flatnonzero(P.kind == WATER)
    # away from the base and more than 2h + s below the reservoir's surface (a free surface truncates the sum)
    sel = w[(np.abs(P.x[w, 0]) < 2 * sim.config.h) & (P.x[w, 1] > 0.1) & (P.x[w, 1] < 0.2)]
    dev = np.max(np.abs(water_volume_sum(sim, sel) - 1.0))
    if graded:
        assert dev < 0.025, dev
    else:
        assert dev > 0.05, dev
