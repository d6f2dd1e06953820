"""The dike description (verification/geometry.py): validation, TOML, plain data, counts."""
import dataclasses

import numpy as np
import pytest

from verification.geometry import DEFAULT_TOML, DikeGeometry, check_simple_polygon


def lattice(g: DikeGeometry):
    dp = g.particle_spacing
    nx, ny = int(round(g.foundation_width / dp)), int(np.ceil(g.crest_level / dp))
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * dp, (np.arange(ny) + 0.5) * dp)
    return np.c_[X.ravel(), Y.ravel()]


def test_default_counts_close_to_paper():
    # Paper (model.md 5.2): 4,885 soil and 2,211 groundwater particles. A square lattice at
    # particle_spacing must give within 2% of each (the soil count is the one that matters).
    g = DikeGeometry()
    pts = lattice(g)
    n_soil, n_water = g.contains(pts).sum(), g.contains(pts, "saturated").sum()
    assert abs(n_soil - 4885) / 4885 < 0.02, n_soil
    assert abs(n_water - 2211) / 2211 < 0.02, n_water


def test_default_toml_matches_dataclass_and_roundtrips(tmp_path):
    g = DikeGeometry.from_toml(DEFAULT_TOML)
    assert g == DikeGeometry()
    g.to_toml(tmp_path / "d.toml")
    assert DikeGeometry.from_toml(tmp_path / "d.toml") == g


def test_sections_inside_and_off_the_toe():
    g = DikeGeometry()
    x1, x2, x3 = g.section_x
    assert x1 == pytest.approx(0.5 * (g.x_riverside_crest + g.x_landside_crest))
    assert g.x_landside_crest < x2 < x3 < g.x_landside_toe
    assert g.x_landside_toe - x3 > 5 * g.element_size  # off the singular toe corner


def test_plain_data_helpers():
    g = DikeGeometry()
    o = g.outline()
    assert set(o["boundaries"]) == {"bottom", "left", "right", "ground_surface"}
    assert set(o["regions"]) == {"dike", "foundation"}
    assert g.ground_surface_y(g.section_x[0]) == pytest.approx(g.crest_level)
    assert g.ground_surface_y(0.1) == pytest.approx(g.foundation_depth)
    assert g.water_table_y(0.1) == pytest.approx(g.river_level)
    assert np.all(np.isnan(g.without_water().water_table_y([0.1, 1.0])))
    # the embedded water line lies strictly below the ground except at its ends
    for pl in o["lines"]["water_table"]:
        pl = np.asarray(pl)
        mid = 0.5 * (pl[1:] + pl[:-1])
        assert np.all(g.ground_surface_y(mid[:, 0]) > mid[:, 1])
    assert g.contains([[1.25, 0.3]], "dike")[0] and not g.contains([[0.1, 0.3]])[0]
    with pytest.raises(ValueError, match="region"):
        g.contains([[0, 0]], region="river")


@pytest.mark.parametrize("change, match", [
    (dict(crest_width=3.0), "crest_width.*narrower than the base"),
    (dict(dike_height=-0.1), "dike_height.*> 0"),
    (dict(landside_slope=0.0), "landside_slope.*> 0"),
    (dict(river_level=0.5), "river_level.*not above the crest"),
    (dict(section_x=[1.0, 1.2, 3.0]), r"section_x\[2\].*inside the domain"),
    (dict(riverside_toe_x=1.5), "dike base.*must lie on the foundation"),
    (dict(phreatic_line=[[0, 0.1], [1.5, 0.12], [1.0, 0.1], [2.5, 0.05]]),
     "strictly increasing"),
])
def test_bad_geometry_names_field_and_range(change, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(DikeGeometry(), **change)


def test_self_intersecting_outline_rejected():
    bowtie = [[0, 0], [1, 1], [1, 0], [0, 1]]
    with pytest.raises(ValueError, match="self-intersects"):
        check_simple_polygon(bowtie)
    check_simple_polygon(DikeGeometry().soil_polygon())  # the default is simple
