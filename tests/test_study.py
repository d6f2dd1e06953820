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


def test_base_case_alone_needs_no_vary():
    from verification.case_file import default_case
    (params, g), = build_variants({})[0]
    assert params == {} and g == default_case().geometry


def test_named_sections_of_the_case_follow_each_variant():
    from verification.case_file import SectionsTable, default_case
    base = default_case()
    valid, _ = build_variants({"crest_width": [0.2, 0.3]}, base.geometry, sections=SectionsTable(at=("crest_edge", 1.6, "toe")))
    (p1, g1), (p2, g2) = valid
    assert g1.section_x[0] == pytest.approx(g1.x_landside_crest) and g2.section_x[0] == pytest.approx(g2.x_landside_crest)
    assert g2.section_x[0] - g1.section_x[0] == pytest.approx(0.1)   # the crest edge moves with crest_width
    assert g1.section_x[1] == g2.section_x[1] == 1.6                  # a position stays put


def test_study_table_has_resolution_and_settled_columns(study):
    df, _ = study
    assert set(df.dx) == {DX} and set(df.element_size) == {0.01}   # the default case's FEM element size
    conv = df[(df.metric == "converged") & (df.model == "sph_corrected")]
    assert (conv.value == 1.0).all() and df[df.model == "sph_corrected"].settled.all()


def test_unsettled_run_is_marked_in_the_figure(tmp_path, monkeypatch):
    import matplotlib.axes
    import pandas as pd
    from verification.study import summary_figure
    rows = [{"variant": f"landside_slope={v:g}", "landside_slope": v, "case": "dike_dry", "model": "sph_corrected",
             "quantity": "syy", "section": str(s), "metric": "rel_l2_vs_fem", "value": 0.01 * s, "dx": DX,
             "settled": v != 3.0} for v in (2.0, 3.0) for s in (1, 2, 3)]
    labels = []
    orig = matplotlib.axes.Axes.plot

    def plot(self, *a, **k):
        labels.append((k.get("label"), len(a[0]) if a else 0))
        return orig(self, *a, **k)
    monkeypatch.setattr(matplotlib.axes.Axes, "plot", plot)
    summary_figure(pd.DataFrame(rows), ["landside_slope"], tmp_path / "f.png")
    assert ("not settled", 1) in labels          # one red cross on the unsettled variant, labelled once
    assert (tmp_path / "f.png").stat().st_size > 0


def test_local_cluster_starts_no_dashboard_and_leaves_8787_free():
    from verification.study import _client
    with _client(n_workers=1) as a, _client(n_workers=1) as b:     # a second study beside a first
        ports = [c.cluster.scheduler.http_server.port for c in (a, b)]
        assert 8787 not in ports and ports[0] != ports[1]
        import importlib.util
        import urllib.error
        import urllib.request
        if importlib.util.find_spec("bokeh") is None:   # without bokeh no dashboard can start at all
            return
        with pytest.raises(urllib.error.HTTPError) as e:     # the dashboard's page is not served
            urllib.request.urlopen(f"http://127.0.0.1:{ports[0]}/status", timeout=10)
        assert e.value.code == 404


def test_default_spacing_is_the_verified_one(monkeypatch):
    """Without --dx the study runs SPH at the case file's spacing, the verified 0.01 m (issue 15:
    the study once defaulted to 0.02 m, where corrected syy misses 2% on section 3), and the FEM
    at the case's element size. Fake tasks on an in-process cluster hand back what they were given."""
    from dask.distributed import LocalCluster

    import verification.study as study
    from verification.case_file import default_case
    monkeypatch.setattr(study, "fem_task", lambda g, gw, h, mat: ("prof", 0.0, 0, h))
    monkeypatch.setattr(study, "sph_task", lambda g, gw, m, dx, mat, k: dx)
    monkeypatch.setattr(study, "rows_task", lambda params, case, m, g, fem, sph: [
        {"variant": "base case", "section_x": "", "dx": sph, "element_size": fem[3], "settled": True, "case": case,
         "model": m, "quantity": "syy", "section": "1", "metric": "rel_l2_vs_fem", "value": 0.01, "unit": "-"}])
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        df = study.run_study({}, scheduler=cl.scheduler_address, out_dir=None, log=lambda *_: None)
    res = default_case().resolution
    assert res.particle_spacing == 0.01
    assert set(df.model) == set(default_case().models.corrections)   # the fake rows carry the correction
    assert set(df.dx) == {res.particle_spacing}
    assert set(df.element_size) == {res.element_size}


# ----------------------------------------------------------------------------- seepage (issue 12)
# The default dike: ground 0.09 m, crest 0.41 m; river at 50 / 80% of the dike height = 0.25 / 0.346 m.
def _default_geometry():
    from verification.case_file import default_case
    return default_case().geometry


def test_sloped_water_runs_seepage_level_water_runs_groundwater():
    from verification.study import default_cases, plan_runs
    variants = {"river_level": [0.09, 0.25]}
    valid, _ = build_variants(variants, _default_geometry())
    cases = default_cases(variants)
    assert cases == ("dike_groundwater",)            # a water study: no dry case (it ignores the water)
    runs, refused = plan_runs(valid, cases, variants, dx=0.045)
    assert refused == []
    assert [(r.params["river_level"], r.case) for r in runs] == [(0.09, "dike_groundwater"), (0.25, "dike_seepage")]
    plan = runs[1].plan
    assert plan.river_fraction == pytest.approx(0.5) and plan.dx == 0.045 and plan.k == 1.0   # the case's k
    assert plan.geometry.river_level == pytest.approx(0.25) and plan.geometry.landside_water_level == 0.09
    # a geometry field beside the water one keeps the dry case; the dry case runs on every variant
    assert default_cases({"crest_width": [0.2], "river_level": [0.25]}) == ("dike_dry", "dike_groundwater")
    assert default_cases({"crest_width": [0.2]}) == ("dike_dry",)


def test_k_is_a_seepage_field_static_cases_run_once():
    from verification.study import plan_runs
    variants = {"k": [0.5, 1.0], "river_level": [0.09, 0.346]}
    valid, _ = build_variants(variants, _default_geometry())
    runs, refused = plan_runs(valid, ("dike_groundwater",), variants, dx=0.045)
    seep = [r for r in runs if r.case == "dike_seepage"]
    gw = [r for r in runs if r.case == "dike_groundwater"]
    assert sorted(r.plan.k for r in seep) == [0.5, 1.0] and refused == []
    assert len(gw) == 1 and gw[0].params["k"] is None and gw[0].label == "river_level=0.09"
    # half the k, twice the time scale and the steps (same dt: it does not depend on k)
    a, b = sorted(seep, key=lambda r: r.plan.k)
    assert a.plan.time_scale == pytest.approx(2 * b.plan.time_scale) and a.plan.dt == b.plan.dt


@pytest.mark.parametrize("value, match", [(-1.0, r"'k'.*finite number > 0 \(got -1.0\); allowed: 0 < k"),
                                          (0.0, r"'k'.*> 0"), (float("inf"), r"'k'.*finite"),
                                          ("fast", r"'k'.*not a number")])
def test_bad_k_names_k_and_its_range(value, match):
    with pytest.raises(ValueError, match=match):
        build_variants({"k": [1.0, value], "river_level": [0.25]})


def test_k_without_sloped_water_is_refused_before_any_work():
    from verification.study import run_study
    with pytest.raises(ValueError, match="'k' only enters the dike_seepage case.*vary river_level"):
        run_study({"k": [0.5, 1.0]}, out_dir=None, log=lambda *_: None, scheduler="tcp://127.0.0.1:1")


@pytest.mark.parametrize("fields, k, dx, match", [
    ({"river_level": 0.41}, 1.0, 0.03, r"overtopping: river_level = 0.41 m leaves 0.0000 m of freeboard.*"
                                       r"allowed river_level <= crest - dx = 0.38 m"),
    ({"river_level": 0.378}, 0.5, 0.045, r"overtopping: .*0.0320 m of freeboard.*dx = 0.045 m"),
    ({"river_level": 0.25, "landside_water_level": 0.05}, 1.0, 0.03,
     r"landside_water_level = 0.05 m is below the original ground \(0.09 m\).*allowed landside_water_level = 0.09"),
    ({"river_level": 0.12}, 1.0, 0.03, r"less than two rows of river water \(2 sqrt\(n\) dx = 0.0379 m"),
    ({"river_level": 0.346}, 2.0, 0.03, r"inertia number Pi = .* = 0.348 is above 0.1 \(--max-inertia\).*"
                                        r"allowed k <= 1.07 m/s"),
    ({"river_level": 0.346}, 0.1, 0.03, r"needs about 168,361 steps, above the budget of 100,000 steps "
                                        r"\(--max-steps\); allowed k >= 0.168 m/s"),
    ({"river_level": 0.09}, 1.0, 0.03, r"no flow: river_level = 0.09 m is at or below landside_water_level"),
])
def test_seepage_refusals_say_why(fields, k, dx, match):
    """Each limit of study_seepage.plan_seepage, with its numbers: the 168,361 steps at k = 0.1 m/s are
    2 t_s = 34.4 s over dt = 2.04e-4 s (the default dike at dx = 0.03 m: docs/sph_seepage.md measured
    16,837 steps at k = 1 m/s, ten times fewer); Pi = 0.087 k^2 (0.348 at 2 m/s)."""
    import dataclasses

    from verification.study_seepage import SeepageRefused, plan_seepage
    g = dataclasses.replace(_default_geometry(), **fields)
    with pytest.raises(SeepageRefused, match=match):
        plan_seepage(g, k, dx)


def test_refused_variants_are_listed_not_run(tmp_path, monkeypatch):
    """Through run_study (fake tasks on an in-process cluster): the admitted seepage variant reaches
    the seepage tasks with its plan, the level one the groundwater tasks, refusals go to the log and
    invalid_variants.csv with their reason; a run off the steadiness gate is settled = False."""
    from dask.distributed import LocalCluster

    import verification.study as study
    monkeypatch.setattr(study, "fem_task", lambda g, gw, h, mat: ("prof", 0.0, 0, h))
    monkeypatch.setattr(study, "sph_task", lambda g, gw, m, dx, mat, k: (gw, dx))
    monkeypatch.setattr(study, "rows_task", lambda params, case, m, g, fem, sph: [
        {**params, "variant": study._label(params), "section_x": "", "dx": sph[1], "element_size": fem[3],
         "settled": True, "case": case, "model": m, "quantity": "syy", "section": "1", "metric": "rel_l2_vs_fem",
         "value": 0.01, "unit": "-"}])
    monkeypatch.setattr(study, "fem_seepage_task", lambda plan, h: h)
    # the fake SPH task hands back what it was given; the fake rows carry it into the table
    monkeypatch.setattr(study, "sph_seepage_task", lambda plan, m: (plan.k, plan.river_fraction, m, plan.dx))
    monkeypatch.setattr(study, "seepage_rows_task", lambda params, lab, plan, fem, sph: [
        {**params, "variant": lab, "section_x": "", "dx": sph[3], "element_size": fem, "settled": False,
         "case": "dike_seepage", "model": f"sph_{sph[2]}", "quantity": "", "section": "", "metric": metric,
         "value": value, "unit": "1"} for metric, value in (("k_given", sph[0]), ("river_fraction_given", sph[1]))])
    log = []
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        df = study.run_study({"k": [1.0, 2.0], "river_level": [0.09, 0.346]}, models=("both",), dx=0.045,
                             scheduler=cl.scheduler_address, out_dir=tmp_path, log=log.append)
    assert set(zip(df.case, df.variant)) == {("dike_groundwater", "river_level=0.09"),
                                            ("dike_seepage", "k=1, river_level=0.346")}
    assert not df[df.case == "dike_seepage"].settled.any() and df[df.case == "dike_groundwater"].settled.all()
    assert set(df[df.case == "dike_seepage"].element_size) == {0.01}   # the seepage case's FEM mesh
    seep = df[df.case == "dike_seepage"].set_index("metric")
    assert set(seep.model) == {"sph_both"} and set(seep.dx) == {0.045}
    assert seep.value["k_given"] == 1.0 and seep.value["river_fraction_given"] == pytest.approx(0.8, abs=1e-12)
    inv = (tmp_path / "invalid_variants.csv").read_text()
    assert "k=2, river_level=0.346" in inv and "inertia number" in inv
    assert any(line.startswith("study: refused k=2, river_level=0.346: dike_seepage: k = 2 m/s: inertia") for line in log)
    assert (tmp_path / "study_seepage.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_seepage_step_estimate_is_run_dikes_own():
    """The step budget uses run_dike's dt: a 100-step run_dike at the plan reports the same dt."""
    from verification.cases.dike_seepage_sph import run_dike
    from verification.study_seepage import plan_seepage, with_levels
    pl = plan_seepage(with_levels(_default_geometry(), 0.346), 1.0, 0.045)
    r = run_dike(dx=pl.dx, k=pl.k, geometry=pl.geometry, river_fraction=pl.river_fraction, t_end=100 * pl.dt,
                 sample_every=10)
    assert r.dt == pytest.approx(pl.dt, rel=1e-12) and r.steps == 100
    assert r.geometry.river_level == pytest.approx(0.346, abs=1e-12)   # the variant's level reached run_dike


def test_seepage_rows_and_steadiness_gate_against_the_fem_itself():
    """seepage_rows_task on an SPH result made of the FEM's own fields (line, profiles, discharge):
    every comparison row is 0 (so the FEM summary that travels between workers is the FEM's
    reference: its phreatic line sampled every mm, its profiles); a 10% low inflow reads -10%, and
    an outflow 10% below the inflow misses the 2% steadiness gate (settled = False)."""
    import numpy as np

    from verification.cases.dike_seepage_sph import DikeSPHResult
    from verification.study_seepage import fem_seepage_task, plan_seepage, seepage_rows_task, with_levels
    pl = plan_seepage(with_levels(_default_geometry(), 0.346), 1.0, 0.045)
    fem = fem_seepage_task(pl, 0.04)
    assert fem.discharge == pytest.approx(0.0505, rel=0.02)   # docs/sph_seepage.md: 0.0505 m^2/s at 0.01 m

    def result(q_in, q_out):
        return DikeSPHResult(correction="both", dx=pl.dx, k=pl.k, geometry=pl.geometry, q_in=q_in, q_out=q_out,
                             q_sections=[fem.discharge_through(x) for x in pl.geometry.section_x],
                             phreatic=np.column_stack([fem.line_x, fem.line_y]), phreatic_drift_dx=0.1,
                             profiles=fem.profiles, time_scale=pl.time_scale, t_end=pl.t_end,
                             window=(0.6 * pl.t_end, pl.t_end), steps=pl.steps, wall_s=1.0, n_particles=900,
                             dt=pl.dt, leak_mass_rel=0.0, river_level_mean=pl.geometry.river_level,
                             inertia=pl.inertia)
    q = fem.discharge
    rows = {(r["model"], r["metric"], r["quantity"], r["section"]): r for r in
            seepage_rows_task({"k": 1.0}, "k=1", pl, fem, result(q, q))}
    acc = [v for (m, met, qq, s), v in rows.items() if m == "sph_corrected" and met in (
        "discharge_rel_err_vs_fem", "phreatic_mean_dist_dx", "phreatic_max_dist_dx", "steady_rate_mismatch",
        "rel_l2_vs_fem")]
    assert len(acc) == 4 + 9 and all(abs(r["value"]) < 1e-9 and r["settled"] and r["k"] == 1.0 for r in acc)
    low = {r["metric"]: r for r in seepage_rows_task({}, "x", pl, fem, result(0.9 * q, 0.9 * q))}
    assert low["discharge_rel_err_vs_fem"]["value"] == pytest.approx(-0.1) and low["discharge"]["settled"]
    off = {r["metric"]: r for r in seepage_rows_task({}, "x", pl, fem, result(q, 0.9 * q))}
    assert off["steady_rate_mismatch"]["value"] == pytest.approx(0.1 / 0.95) and not off["discharge"]["settled"]


# ----------------------------------------------------------------------------- FOS study (issue 13)
def test_strength_fields_route_to_the_fos_case_and_other_cases_run_once():
    """cohesion / friction_angle are fields of dike_failure_dry only: a strength study's default case
    is the FOS, and a static case beside it runs once for all strength values."""
    from verification.study import default_cases, plan_runs
    variants = {"friction_angle": [20.0, 30.0], "landside_slope": [2.0]}
    assert default_cases(variants) == ("dike_failure_dry",)
    valid, _ = build_variants(variants, _default_geometry())
    runs, refused = plan_runs(valid, ("dike_failure_dry", "dike_dry"), variants)
    fos = [r for r in runs if r.case == "dike_failure_dry"]
    dry = [r for r in runs if r.case == "dike_dry"]
    assert refused == [] and sorted(r.params["friction_angle"] for r in fos) == [20.0, 30.0]
    assert len(dry) == 1 and dry[0].params["friction_angle"] is None and dry[0].label == "landside_slope=2"


@pytest.mark.parametrize("field, value, match", [("cohesion", -1.0, r"'cohesion'.*>= 0 Pa \(got -1.0\)"),
                                                 ("friction_angle", 90.0, r"'friction_angle'.*\[0, 90\) degrees"),
                                                 ("friction_angle", "steep", r"'friction_angle'.*not a number")])
def test_bad_strength_names_the_field_and_its_range(field, value, match):
    with pytest.raises(ValueError, match=match):
        build_variants({field: [20.0, value]})


def test_fos_case_refuses_models_without_strength_reduction():
    with pytest.raises(ValueError, match="'dike_failure_dry'.*shepard.*allowed none, both"):
        run_study({"friction_angle": [20.0]}, models=("shepard",), out_dir=None, log=lambda *_: None,
                  scheduler="tcp://127.0.0.1:1")


def test_fos_study_runs_the_fem_strength_reduction_of_each_variant(tmp_path):
    """The FEM-only FOS study on the real engine (coarse P3 mesh, h = 0.08 m, in-process cluster):
    the variant's strength reaches the FEM, so the FOS rises with phi. Independent truth: for the
    same slope geometry a stronger material is safer, and at phi = 20 deg, c / (gamma H) = 0.05 the
    FOS equals the Griffiths & Lane slope family's (slope_fem: 1.386 on this mesh, 1.358 on the fine
    one); the study must reproduce the case's own FEM on the base variant to the bracket."""
    from dask.distributed import LocalCluster

    from verification.cases.failure_sph import case_spec, fem_fos
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        df = run_study({"friction_angle": [20.0, 30.0]}, fem_only=True, element_size=0.08,
                       scheduler=cl.scheduler_address, out_dir=tmp_path, log=lambda *_: None)
    fos = df[(df.metric == "fos") & (df.model == "fem")].set_index("friction_angle").value
    assert fos[30.0] > fos[20.0] + 0.2
    direct = fem_fos(case_spec("dike_failure_dry", fem_element_size=0.08))
    assert fos[20.0] == pytest.approx(direct.fos, abs=1e-12)
    assert 1.3 < fos[20.0] < 1.45                       # the G&L family (c/(gamma H) = 0.05, phi = 20)
    assert (tmp_path / "study_fos.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fem_failure_at_the_first_increment_is_flagged():
    """A bracket closing on SRF 1 is flagged (fem_first_increment = 1), any other is not."""
    from verification.study_failure import fem_rows
    base = {"fos": 1.0016, "fos_lo": 1.0, "fos_hi": 1.0031, "run_s": 1.0, "element_size": 0.04}
    flag = {r["metric"]: r["value"] for r in fem_rows(base, 250.0, 30.0)}["fem_first_increment"]
    assert flag == 1.0
    later = {**base, "fos": 1.3578, "fos_lo": 1.3562, "fos_hi": 1.3594}
    assert {r["metric"]: r["value"] for r in fem_rows(later, 250.0, 20.0)}["fem_first_increment"] == 0.0
