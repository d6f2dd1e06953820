"""Benchmark of the SPH water core on the verified 3D dam break (issue 15): ``make bench``.

The set-up is the one ``make verify`` checks against Martin & Moyce: column n2 = 2 at the
paper's resolution (L/dx = 21), side walls, c0 = 10 U, its CFL time step, the corrected model
(Shepard + gradient correction), RK2 (``cases.dam_break_setup``). Prints and writes
``reports/bench.json``. Definitions:

- particle-steps per second = water particles x steps / wall time of the timed steps
  (compilation, the first list build and 2 warm-up steps excluded; walls not counted);
- pair interactions per second = (pairs i-j with i a water particle and r < 2h, j water or
  wall, counted at the start and end of the window and averaged) x (force evaluations) / wall
  time: the wall rows only feed the extrapolation, so they are not counted;
- ``neighbours_mean``: those pairs per water particle;
- the pass split times every call of the force passes (pressure, walls, continuity, momentum,
  body force), the integrator, the list rebuild and the density filter on one thread, by
  wrapping the module functions the run loop calls (the numbers are those of the real run);
- ``scaling``: ns per water particle-step at resolutions 21, 26 and 33 (same thread count as the
  headline), to show how the cost grows with N.

This VM's second core comes and goes: the headline is the median of ``repeats`` windows, each
window listed; compare versions by interleaved runs (``bench_steps``), not by single numbers.
"""
from __future__ import annotations

import argparse
import contextlib
import resource
import subprocess
import time

import numba
import numpy as np
from numba import njit, prange

from sph import boundary, eos, integrator, physics, water
from sph.kernels import SUPPORT
from sph.kinds import WATER
from sph.simulation import Simulation
from sph.vec import pair_vector

from .cases.dam_break_setup import dam_break_particles, make_config, time_step
from .results import REPORTS_DIR, write_json

SETUP = "dam_break_3d_n2_2 verified"
SCALING_RESOLUTIONS = (21, 26, 33)


@njit(parallel=True, cache=True)
def _water_pairs_within(x, kind, start, index, radius, box, periodic, water_kind):
    """Pairs (i water, any j) with r < radius in the list: the work of the water passes."""
    n, dim = x.shape
    counts = np.zeros(n, dtype=np.int64)
    r2max = radius * radius
    for i in prange(n):
        if kind[i] != water_kind:
            continue
        c = 0
        for q in range(start[i], start[i + 1]):
            dx, dy, dz, r2 = pair_vector(x, i, index[q], box, periodic, dim)
            if r2 < r2max:
                c += 1
        counts[i] = c
    return counts.sum()


def commit_id():
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except Exception:
        return "unknown"


def verified_simulation(correction="both", resolution=21, n2=2) -> Simulation:
    """The verified dam-break run (make verify's unit dam_break_n2_2_corrected) as a Simulation."""
    P, lo, hi, periodic, info = dam_break_particles(n2=n2, resolution=resolution)
    dt = time_step(n2, info["dx"], info["c0"])
    cfg = make_config(info, lo, hi, periodic, correction, dt)
    return Simulation(P, cfg, log=lambda *_: None)


# kept name: bench_steps and older scripts build the benchmark through it
bench_simulation = verified_simulation


def _water_pairs(sim):
    nl = sim.neighbour_list()
    P = sim.particles
    return int(_water_pairs_within(P.x, P.kind, nl.start, nl.index, SUPPORT * sim.config.h, nl.box, nl.periodic,
                                   WATER))


def _timed_window(steps, correction, resolution):
    """A fresh run: 2 untimed steps (compile or cache load, list build), then ``steps`` timed.
    Returns a dict of the window's figures."""
    sim = verified_simulation(correction, resolution)
    t0 = time.perf_counter()
    sim.run(2)
    compile_s = time.perf_counter() - t0
    pairs0 = _water_pairs(sim)
    evals0, rebuilds0 = sim.stats["force_evals"], sim.stats["rebuilds"]
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    pairs1 = _water_pairs(sim)
    n_water = int(np.count_nonzero(sim.particles.kind == WATER))
    return {"compile_s": compile_s, "wall_s": wall, "pairs": 0.5 * (pairs0 + pairs1),
            "evals": sim.stats["force_evals"] - evals0, "rebuilds": sim.stats["rebuilds"] - rebuilds0,
            "n_water": n_water, "n_particles": int(sim.particles.n), "steps": steps}


@contextlib.contextmanager
def _threads(n):
    old = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(old)


PASSES = (("pressure", eos, "pressure_from_density"), ("pressure", eos, "pressure_from_intrinsic_density"),
          ("walls", boundary, "extrapolate_wall_water"),
          ("continuity", water, "continuity_and_velocity_gradient"), ("momentum", water, "water_momentum"),
          ("ratios", water, "per_particle_ratios"), ("continuity", water, "continuity_pairs"),
          ("momentum", water, "water_momentum_pairs"), ("continuity", water, "continuity_half"),
          ("continuity", water, "continuity_finish"), ("momentum", water, "momentum_half"),
          ("momentum", water, "momentum_finish"), ("half_list", physics, "half_pairs"),
          ("body_force", physics, "add_body_force"), ("density_filter", physics, "shepard_density_filter"),
          ("integrator", integrator, "save_state"), ("integrator", integrator, "advance"))


def pass_split(steps=20, correction="both", resolution=21):
    """ms per step spent in each pass (one thread), by wrapping the functions the loop calls."""
    spent = {}
    originals = []

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
        return wrapper

    with _threads(1):
        sim = verified_simulation(correction, resolution)
        sim.run(2)
        for name, mod, attr in PASSES:
            if hasattr(mod, attr):
                originals.append((mod, attr, getattr(mod, attr)))
                setattr(mod, attr, timed(name, getattr(mod, attr)))
        build = sim._build_list
        sim._build_list = timed("list_rebuild", build)
        try:
            spent.clear()
            t0 = time.perf_counter()
            sim.run(steps)
            total = time.perf_counter() - t0
        finally:
            for mod, attr, fn in originals:
                setattr(mod, attr, fn)
            sim._build_list = build
    out = {k: 1e3 * v / steps for k, v in sorted(spent.items())}
    out["other"] = 1e3 * total / steps - sum(out.values())
    out["total"] = 1e3 * total / steps
    return out, sim.stats["rebuilds"]


def run_bench(steps=200, correction="both", resolution=21, repeats=3, split_steps=20, scaling_steps=20,
              scaling=SCALING_RESOLUTIONS, single_thread=True):
    threads = int(numba.get_num_threads())
    # The same window (the first ``steps`` steps of a fresh run) ``repeats`` times: the shared
    # VM's speed drifts by up to 1.5x between minutes, so the headline is the median window.
    runs = [_timed_window(steps, correction, resolution) for _ in range(max(1, repeats))]
    walls = [r["wall_s"] for r in runs]
    med = runs[int(np.argsort(walls)[len(walls) // 2])]
    n_w = med["n_water"]
    res = {
        "case": f"dam_break_3d_n2_2_{correction}", "setup": SETUP, "integrator": "RK2 (midpoint)",
        "resolution": resolution, "n_particles": med["n_particles"], "n_fluid": n_w,
        "neighbours_mean": float(med["pairs"] / n_w), "steps": int(steps), "threads": threads,
        "wall_s": med["wall_s"], "compile_s": runs[0]["compile_s"],
        "pair_interactions_per_s": med["pairs"] * med["evals"] / med["wall_s"],
        "particle_steps_per_s": n_w * steps / med["wall_s"],
        "particle_steps_per_s_windows": [n_w * steps / w for w in walls],
        "windows": len(walls), "neighbour_rebuilds": int(med["rebuilds"]),
    }
    if single_thread:
        with _threads(1):
            one = [_timed_window(max(1, steps // 4), correction, resolution) for _ in range(max(1, repeats))]
        w1 = sorted(r["wall_s"] / r["steps"] for r in one)[len(one) // 2]
        res["step_ms_1thread"] = 1e3 * w1
        res["particle_steps_per_s_1thread"] = n_w / w1
        res["speedup_threads"] = res["particle_steps_per_s"] / res["particle_steps_per_s_1thread"]
        split, rebuilds = pass_split(split_steps, correction, resolution)
        res["pass_ms_per_step_1thread"] = split
        res["pass_split_rebuilds"] = int(rebuilds)
    res["scaling"] = []
    for r in scaling:
        w = _timed_window(scaling_steps, correction, r)
        res["scaling"].append({"resolution": int(r), "n_fluid": w["n_water"],
                               "ns_per_particle_step": 1e9 * w["wall_s"] / (w["n_water"] * w["steps"])})
    res["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res["commit"] = commit_id()
    res["definition"] = ("particle_steps_per_s: water particles x steps / wall time of the timed steps (median of "
                         "`windows` repeats of the first `steps` steps of a fresh run, compilation excluded); "
                         "pair_interactions_per_s: pairs (i water, r < 2h) per force evaluation x force "
                         "evaluations / wall time; scaling: ns per water particle-step, same threads")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m verification bench",
                                 description="Benchmark the verified 3D dam break (n2 = 2, corrected, RK2).")
    ap.add_argument("--steps", type=int, default=200, help="timed steps per window (default 200)")
    ap.add_argument("--correction", default="both", help="none | shepard | gradient | both (default both)")
    ap.add_argument("--repeats", type=int, default=3, help="timed windows (median reported)")
    ap.add_argument("--resolution", type=int, default=21, help="L/dx of the column (default 21, the paper's)")
    ap.add_argument("--no-scaling", action="store_true", help="skip the resolution 21/26/33 scaling runs")
    ap.add_argument("--no-single-thread", action="store_true", help="skip the 1-thread rate and the pass split")
    ap.add_argument("--out", default=str(REPORTS_DIR / "bench.json"))
    a = ap.parse_args(argv)
    if a.steps < 1 or a.repeats < 1 or a.resolution < 4:
        raise SystemExit(f"--steps and --repeats must be >= 1 and --resolution >= 4 "
                         f"(got {a.steps}, {a.repeats}, {a.resolution})")
    res = run_bench(steps=a.steps, correction=a.correction, resolution=a.resolution, repeats=a.repeats,
                    scaling=() if a.no_scaling else SCALING_RESOLUTIONS, single_thread=not a.no_single_thread)
    for k, v in res.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            v = "; ".join(", ".join(f"{kk} {vv:.4g}" for kk, vv in d.items()) for d in v)
        elif isinstance(v, list):
            v = "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        elif isinstance(v, dict):
            v = ", ".join(f"{kk} {vv:.3g}" for kk, vv in v.items())
        print(f"{k:>28}: {v:.4g}" if isinstance(v, float) else f"{k:>28}: {v}")
    write_json(a.out, res)
    print(f"wrote {a.out}")
    return res


if __name__ == "__main__":
    main()
