"""Dike figures (issue 6, the paper's figures 8-13) from one coarse dry run."""
import pytest

from verification.cases.dike import fem_dike, run_sph_dike
from verification.figures_dike import make_dike_figures, particle_values
from verification.geometry import default_geometry

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def coarse():
    g = default_geometry()
    sph = {c: run_sph_dike(g, False, c, dx=0.025) for c in ("none", "both")}
    return g, sph


def test_dry_figures(coarse, tmp_path):
    g, sph = coarse
    sol, prof, _ = fem_dike(g, False)
    paths = make_dike_figures("dike_dry", g, sol, prof, sph, tmp_path)
    assert sorted(p.name for p in paths) == sorted(f"dike_dry_{q}_{k}.png" for q in ("syy", "sxx")
                                                   for k in ("map", "profiles"))
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 20_000


def test_groundwater_figure_path(coarse, tmp_path):
    """Code path of figure 12-13 (effective and total syy) with the wet FEM; the SPH particles
    are the dry run's (p = 0), so only the drawing is checked here, not the physics."""
    g, sph = coarse
    sol, prof, _ = fem_dike(g, True)
    paths = make_dike_figures("dike_groundwater", g, sol, prof, sph, tmp_path)
    assert {p.name for p in paths} == {f"dike_groundwater_{q}_{k}.png" for q in ("syy", "syy_eff")
                                       for k in ("map", "profiles")}
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 20_000
    r = sph["both"]
    assert (particle_values(r, "syy") == r.particles["stress_eff"][:, 1] - r.particles["p"]).all()
