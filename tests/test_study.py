"""Geometry variation study on Dask (issue 6): a two-variant dry study on the local cluster.

Coarse SPH (dx = 0.025 m, about 800 soil particles) and the corrected model only, to keep
the test near a minute. The same variant is run again through an explicitly started cluster
given by its address (the ``--scheduler`` path): the numbers must be identical.
"""
import numpy as np
import pytest

from verification.study import TIMING_METRICS, build_variants, parse_vary, run_study

DX = 0.025
KEY = ["landside_slope", "case", "model", "quantity", "section", "metric"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    df = run_study({"landside_slope": [1.5, 2.0]}, cases=("dike_dry",), dx=DX, models=("both",),
                   out_dir=out, log=lambda *_: None)
    return df, out


def test_two_variant_study_table(study):
    df, out = study
    assert sorted(df.landside_slope.unique()) == [1.5, 2.0]
    for v in (1.5, 2.0):
        models = set(df[df.landside_slope == v].model)
        assert models == {"fem", "sph_corrected"}
        d = df[(df.landside_slope == v) & (df.metric == "rel_l2_vs_fem")]
        assert set(d.section) == {"1", "2", "3"}
        assert np.all(np.isfinite(d.value)) and np.all(d.value >= 0)
        assert d[d.quantity == "syy"].value.max() < 0.2   # coarse dx: a few % (sanity, not the goal)
    # each variant gets its own default sections: section 2 moves with the landside slope
    assert df[df.landside_slope == 1.5].section_x.iloc[0] != df[df.landside_slope == 2.0].section_x.iloc[0]
    assert (out / "study_metrics.csv").stat().st_size > 0
    assert (out / "study_syy_rel_l2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_same_variant_again_on_scheduler_address_is_identical(study):
    from dask.distributed import LocalCluster
    df, _ = study
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      env={"NUMBA_NUM_THREADS": "1"}) as cl:
        again = run_study({"landside_slope": [2.0]}, dx=DX, models=("both",), scheduler=cl.scheduler_address,
                          out_dir=None, log=lambda *_: None)
    a = df[(df.landside_slope == 2.0) & ~df.metric.isin(TIMING_METRICS)].set_index(KEY).value
    b = again[~again.metric.isin(TIMING_METRICS)].set_index(KEY).value
    assert len(a) == len(b) > 30
    assert b.reindex(a.index).to_numpy().tolist() == a.to_numpy().tolist()


def test_bad_values_name_the_field():
    with pytest.raises(ValueError, match="landside_slope"):
        build_variants({"landside_slope": [-1.0]})
    with pytest.raises(ValueError, match="unknown study field 'landside_slop'"):
        build_variants({"landside_slop": [2.0]})
    with pytest.raises(ValueError, match="crest_width.*not a number"):
        build_variants(parse_vary(["crest_width=wide"]))
    with pytest.raises(ValueError, match="NAME=V1"):
        parse_vary(["landside_slope"])


def test_invalid_combination_is_reported_not_fatal():
    valid, invalid = build_variants({"landside_slope": [2.0, 50.0]})
    assert [p for p, _ in valid] == [{"landside_slope": 2.0}]
    (p, reason), = invalid
    assert p == {"landside_slope": 50.0} and "foundation" in reason
