"""The parallel runner behind ``make verify``: units as worker processes, progress and ETA.

``run_parallel`` starts ``python -m verification _worker NAME`` for each unit, at most ``jobs``
at once, longest expected first, forwards their output and hands each result to a callback;
``Progress`` turns expected and finished times into a bar with an ETA. The case registry and
the merging of results live in ``suite.py``.
"""
from __future__ import annotations

import json
import math
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from pathlib import Path

# Environment of a worker process. One numba thread per worker (the variable must be set before
# numba is imported, hence a fresh process): results do not depend on the thread count or on the
# other workers, and N workers on N cores do not oversubscribe. BLAS pools likewise, unless set.
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
WORKER_ENV_DEFAULTS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

def default_jobs() -> int:
    """The cores this process may use (os.cpu_count() where affinity is unknown)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def hms(s) -> str:
    if s is None or not math.isfinite(s):
        return "?"
    s = int(round(max(s, 0.0)))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class Progress:
    """Whole-run progress, weighted by each unit's expected seconds, as plain log lines.

    ETA: the remaining work is scheduled as the runner does it (running units finish first, pending
    ones go longest-first to the first free worker), with expected times scaled by how the finished
    units compared with their expectation on this machine today.
    """

    def __init__(self, expected: dict, jobs: int, width: int = 24):
        self.expected = dict(expected)
        self.jobs = jobs
        self.width = width
        self.t0 = time.perf_counter()
        self.done = {}        # name -> actual wall [s]
        self.running = {}     # name -> start time

    def start(self, name):
        self.running[name] = time.perf_counter()

    def finish(self, name, wall):
        self.running.pop(name, None)
        self.done[name] = wall

    def _speed(self) -> float:
        exp = sum(self.expected[n] for n in self.done)
        if exp <= 0 or exp < 0.1 * sum(self.expected.values()):
            return 1.0    # too little finished to say
        return min(max(sum(self.done.values()) / exp, 0.5), 2.0)

    def _remaining(self, name, elapsed, k) -> float:
        """Seconds left of a running unit; one past its expected time gets 15% of its elapsed time
        (so the ETA keeps growing while it overruns, instead of sticking at 'nearly done')."""
        return max(k * self.expected[name] - elapsed, 0.15 * elapsed, 2.0)

    def state(self):
        now = time.perf_counter()
        k = self._speed()
        total = sum(self.expected.values()) or 1.0
        frac = sum(self.expected[n] for n in self.done)
        free = []
        for n, t in self.running.items():
            el = now - t
            rem = self._remaining(n, el, k)
            frac += self.expected[n] * el / (el + rem)
            free.append(rem)
        free += [0.0] * max(self.jobs - len(free), 0)
        pending = sorted((n for n in self.expected if n not in self.done and n not in self.running),
                         key=lambda n: -self.expected[n])
        for n in pending:
            free.sort()
            free[0] += k * self.expected[n]
        eta = max(free) if (pending or self.running) else 0.0
        frac /= total
        if pending or self.running:
            frac = min(frac, 0.99)     # 100% only when everything has ended
        return frac, now - self.t0, eta

    def line(self) -> str:
        frac, elapsed, eta = self.state()
        fill = int(round(frac * self.width))
        bar = "#" * fill + "-" * (self.width - fill)
        now = time.perf_counter()
        k = self._speed()
        running = ", ".join(f"{n} {hms(now - t)}/~{hms(now - t + self._remaining(n, now - t, k))}"
                            for n, t in self.running.items())
        finish = time.strftime("%H:%M", time.localtime(time.time() + eta))
        return (f"[progress] [{bar}] {100 * frac:3.0f}% | {len(self.done)}/{len(self.expected)} done | "
                f"elapsed {hms(elapsed)} | ETA {hms(eta)} (~{finish})"
                + (f" | running: {running}" if running else ""))


def run_parallel(units, quick, out_dir, ablation, jobs, expected, log, on_result, progress_every):
    """Run each unit as a worker process, at most ``jobs`` at once, longest expected first.

    Worker output is forwarded line by line, prefixed with the unit's name. ``on_result(res)`` is
    called in this process as each unit ends (it merges the results), so a failed or crashed
    worker costs only its own unit.
    """
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ)
    for k, v in WORKER_ENV_DEFAULTS.items():
        env.setdefault(k, v)
    env.update(WORKER_ENV)
    order = sorted(units, key=lambda u: -expected[u])
    prog = Progress(expected, jobs)
    lines: queue.Queue = queue.Queue()
    running = {}
    width = max(len(u) for u in units)

    def reader(name, stream):
        for line in stream:
            lines.put((name, line.rstrip("\n")))
        lines.put((name, None))

    with tempfile.TemporaryDirectory(prefix="sphfem-verify-") as tmp:
        try:
            last = time.perf_counter()
            while order or running:
                while order and len(running) < jobs:
                    name = order.pop(0)
                    result = Path(tmp) / f"{name}.json"
                    cmd = [sys.executable, "-m", "verification", "_worker", name, "--out", str(out_dir),
                           "--result", str(result)] + (["--quick"] if quick else []) + \
                          (["--ablation"] if ablation else [])
                    p = subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT, text=True, bufsize=1, errors="replace")
                    running[name] = {"p": p, "result": result, "t0": time.perf_counter(),
                                     "tail": deque(maxlen=20)}
                    threading.Thread(target=reader, args=(name, p.stdout), daemon=True).start()
                    prog.start(name)
                    log(f"[verify] {name} started (pid {p.pid}, expected ~{hms(expected[name])})")
                    log(prog.line())
                try:
                    name, text = lines.get(timeout=1.0)
                except queue.Empty:
                    name, text = None, ""
                if name is not None and text is not None:
                    running[name]["tail"].append(text)
                    log(f"{name:>{width}s} | {text}")
                elif name is not None:      # the worker closed its output: it has ended
                    r = running.pop(name)
                    rc = r["p"].wait()
                    wall = time.perf_counter() - r["t0"]
                    try:
                        res = json.loads(r["result"].read_text())
                    except (OSError, ValueError):
                        tail = " / ".join(t for t in list(r["tail"])[-3:] if t.strip())
                        res = {"name": name, "status": "failed", "wall_s": wall, "rows": [], "info": {},
                               "error": f"worker exited with code {rc} without a result"
                                        + (f"; last output: {tail}" if tail else "")}
                    res["process_wall_s"] = wall
                    prog.finish(name, wall)
                    on_result(res)
                    log(prog.line())
                    last = time.perf_counter()
                if progress_every and time.perf_counter() - last >= progress_every:
                    log(prog.line())
                    last = time.perf_counter()
        except BaseException:      # Ctrl-C or an error here: stop the workers this runner started
            for r in running.values():
                r["p"].terminate()
            for r in running.values():
                try:
                    r["p"].wait(timeout=10)
                except subprocess.TimeoutExpired:
                    r["p"].kill()
            raise
    return prog
