"""Step times of two versions of the code on the same workloads: the interleaved A/B behind the
"no slower" checks (issue 11) and the optimisation commits (issue 15).

    python -m verification.bench_ab WORKLOAD [STEPS]

WORKLOAD is ``dam`` (the ``make bench`` set-up: verified 3D dam break, n2 = 2, resolution 21,
corrected, RK2), or ``dike_dry_<c>`` / ``dike_groundwater_<c>`` with ``<c>`` one of
``both`` (corrected) or ``none`` (uncorrected): the SPH dike of ``make verify`` at its verified
spacing, built by ``cases.dike.run_sph_dike`` exactly as the suite builds it, whose settle loop is
replaced by ``STEPS`` timed steps after 3 warm-up steps. Only public functions that every version
since the engine redesign has (``cases.dam_break_setup``, ``cases.dike.run_sph_dike``) are used,
so the same file runs against an older checkout:

    git worktree add /tmp/base <commit>
    cp verification/bench_ab.py /tmp/base/verification/
    for r in 1 2 3; do for t in /tmp/base .; do
        (cd $t && NUMBA_NUM_THREADS=1 python -m verification.bench_ab dike_dry_both 200); done; done

Prints one line: the checkout, threads, particles, minimum and median ms per step, particle
steps per second at the median (all particles that the step moves: water, soil), and the median
CPU time per step (``time.process_time``: all threads; on one thread the time the step computed,
without the waits for a core that other processes on this shared VM cause). Compare medians
of interleaved rounds, not single runs: this VM's second core comes and goes.

Bit-identity of two versions (issue 15: an optimisation must not change the numbers):

    python -m verification.bench_ab state STEPS OUT.npz [RESOLUTION]
    python -m verification.bench_ab compare A.npz B.npz

``state`` runs STEPS steps of the dam set-up (at RESOLUTION, default 21) and saves position,
velocity, density and pressure in id order with the list rebuild and fallback counts;
``compare`` prints the largest absolute difference of each field (0.0 = bit for bit).

Per-pass profile of a workload (issue 15: where a step's time goes):

    python -m verification.bench_ab profile WORKLOAD [STEPS]

runs WORKLOAD's 3 warm-up steps, then wraps every numba dispatcher that the modules of ``sph``
hold (Python-level calls only: calls between compiled kernels stay compiled) and the list rebuild
in a timer and runs STEPS steps; prints ms per step and share of each, the rest as ``python``
(the step's Python glue, numpy calls, the integrator's array copies).
"""
from __future__ import annotations

import sys
import time

import numba
import numpy as np


class _Timed(Exception):
    """Raised by the settle stand-in to leave run_sph_dike once the steps are timed."""


CPU = {}   # CPU seconds (all threads of the process) per timed step of the last workload


def _time_steps(sim, steps):
    for _ in range(3):
        sim.step()
    ts = np.empty(steps)
    cpu = np.empty(steps)
    for k in range(steps):
        c0 = time.process_time()
        t0 = time.perf_counter()
        sim.step()
        ts[k] = time.perf_counter() - t0
        cpu[k] = time.process_time() - c0
    CPU["ts"] = cpu
    return ts


def dam(steps):
    sim = dam_sim(21)
    moving = int(np.count_nonzero(sim.particles.kind == 0))
    return _time_steps(sim, steps), moving


def dike(groundwater, correction, steps):
    from .cases import dike as dike_case
    from .geometry import DikeGeometry
    out = {}

    def settle(sim, **_):
        kinds = sim.particles.kind
        out["moving"] = int(np.count_nonzero(kinds <= 1))   # WATER 0, SOIL 1 in every version
        out["ts"] = _time_steps(sim, steps)
        raise _Timed

    dike_case.settle = settle
    try:
        dike_case.run_sph_dike(DikeGeometry(), groundwater, correction=correction)
    except _Timed:
        pass
    return out["ts"], out["moving"]


def profile(work, steps):
    """ms per step per pass after warm-up (module docstring); returns {name: ms per step}."""
    import numba.core.registry as reg
    spent = {}
    out = {}

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
        return wrapper

    def run(sim):
        for _ in range(3):
            sim.step()
        wrapped = []
        for mname, mod in list(sys.modules.items()):
            if not mname.startswith("sph") or mod is None:
                continue
            for attr, fn in list(vars(mod).items()):
                if isinstance(fn, reg.CPUDispatcher):
                    wrapped.append((mod, attr, fn))
                    setattr(mod, attr, timed(f"{fn.py_func.__module__.split('.')[-1]}.{fn.__name__}", fn))
        build = sim._build_list
        sim._build_list = timed("list_rebuild", build)
        try:
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            out["total"] = time.perf_counter() - t0
        finally:
            for mod, attr, fn in wrapped:
                setattr(mod, attr, fn)
            sim._build_list = build
        out["rebuilds"] = sim.stats["rebuilds"]

    if work == "dam":
        run(dam_sim(21))
    else:
        from .cases import dike as dike_case
        from .geometry import DikeGeometry
        layer, corr = work[len("dike_"):].rsplit("_", 1)

        def settle(sim, **_):
            run(sim)
            raise _Timed

        dike_case.settle = settle
        try:
            dike_case.run_sph_dike(DikeGeometry(), layer == "groundwater", correction=corr)
        except _Timed:
            pass
    total = out["total"]
    ms = {k: 1e3 * v / steps for k, v in spent.items()}
    ms["python"] = 1e3 * total / steps - sum(ms.values())
    print(f"profile {work}: {steps} steps, {1e3 * total / steps:.2f} ms per step, threads={numba.get_num_threads()}, "
          f"list builds so far {out['rebuilds']}")
    for k, v in sorted(ms.items(), key=lambda kv: -kv[1]):
        print(f"  {k:45s} {v:8.3f} ms  {100 * v / (1e3 * total / steps):5.1f}%")
    return ms


def dam_sim(resolution=21):
    from .cases.dam_break_setup import dam_break_particles, make_config, time_step
    from sph.simulation import Simulation
    P, lo, hi, periodic, info = dam_break_particles(n2=2, resolution=resolution)
    cfg = make_config(info, lo, hi, periodic, "both", time_step(2, info["dx"], info["c0"]))
    return Simulation(P, cfg, log=lambda *_: None)


def state(steps, out, resolution=21):
    sim = dam_sim(resolution)
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    P = sim.particles
    order = np.argsort(P.ids)
    np.savez(out, x=P.x[order], v=P.v[order], rho=P.rho[order], p=sim.ws.p[order],
             rebuilds=sim.stats["rebuilds"], fallbacks=sim.stats["fallbacks"])
    print(f"state {out}: {steps} steps at resolution {resolution}, {sim.stats['rebuilds']} list builds, "
          f"{sim.stats['fallbacks']} fallbacks, {wall:.1f} s", flush=True)


def compare(a, b):
    A, B = np.load(a), np.load(b)
    worst = 0.0
    parts = []
    for k in A.files:
        d = float(np.max(np.abs(A[k].astype(float) - B[k].astype(float))))
        worst = max(worst, d)
        parts.append(f"{k} {d:.3g}")
    print(f"max |difference|: {', '.join(parts)} -> {'bit for bit' if worst == 0.0 else 'DIFFERENT'}")
    return worst


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        raise SystemExit(__doc__)
    work = argv[0]
    if work == "state":
        state(int(argv[1]), argv[2], int(argv[3]) if len(argv) > 3 else 21)
        return
    if work == "compare":
        compare(argv[1], argv[2])
        return
    if work == "profile":
        profile(argv[1], int(argv[2]) if len(argv) > 2 else 100)
        return
    steps = int(argv[1]) if len(argv) > 1 else 100
    if steps < 1:
        raise SystemExit(f"STEPS must be >= 1 (got {steps})")
    if work == "dam":
        ts, n = dam(steps)
    elif work.startswith("dike_") and work.rsplit("_", 1)[-1] in ("both", "none"):
        layer, corr = work[len("dike_"):].rsplit("_", 1)
        if layer not in ("dry", "groundwater"):
            raise SystemExit(f"WORKLOAD dike_<dry|groundwater>_<both|none> (got {work})")
        ts, n = dike(layer == "groundwater", corr, steps)
    else:
        raise SystemExit(f"WORKLOAD must be dam, dike_dry_both, dike_dry_none, dike_groundwater_both or "
                         f"dike_groundwater_none (got {work})")
    import sph
    med = float(np.median(ts))
    print(f"{work} {sph.__file__.rsplit('/', 2)[0]} threads={numba.get_num_threads()} particles={n} "
          f"min_ms={ts.min() * 1e3:.2f} median_ms={med * 1e3:.2f} particle_steps_per_s={n / med:.0f} "
          f"cpu_median_ms={np.median(CPU['ts']) * 1e3:.2f}", flush=True)


if __name__ == "__main__":
    main()
