"""The benchmark script runs, exits 0 and writes the keys design.md lists (no timing asserted:
speed is measured by `make bench`, not by tests)."""
import json

from verification.__main__ import main
from verification.bench import run_bench

KEYS = {"n_particles", "n_fluid", "neighbours_mean", "pair_interactions_per_s", "particle_steps_per_s",
        "compile_s", "peak_rss_mb", "threads", "particle_steps_per_s_windows", "definition"}


def test_bench_windows_repeat_the_same_work():
    res = run_bench(steps=3, repeats=2, n_across=6)
    assert KEYS <= set(res)
    assert len(res["particle_steps_per_s_windows"]) == 2
    assert res["n_fluid"] == 6 * 6 * 12
    assert res["particle_steps_per_s"] > 0 and res["pair_interactions_per_s"] > 0


def test_bench_command_exits_zero_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["bench", "--steps", "1", "--repeats", "1", "--out", str(out)]) == 0
    assert KEYS <= set(json.loads(out.read_text()))
