"""Transient unconfined seepage: storage + Darcy, backward Euler, Picard per step.

Model of :mod:`fem_reference.seepage`: ``d theta(psi)/dt + div q = 0`` with the water
content ``theta = S_y S(psi) + S_s max(psi, 0)``: the specific yield (default the porosity)
is released or taken up across the smoothed phreatic surface, the specific storage S_s
(compressibility) acts below it. Time: backward (implicit) Euler, first order, unconditionally
stable, so the step can grow towards the steady state (a step whose iteration fails is
split in halves, up to six times, each half with half the relaxation: Picard can cycle at
the wetting front of a fast rise). Each step is solved by the
mass-conservative modified Picard iteration (Celia et al. 1990), Anderson-accelerated, with
lumped storage and the
seepage-face switching of :mod:`fem_reference.seepage_steady`; head levels may follow a
schedule in time (a rising river), the head nodes are re-classified at every step.

The steady limit (levels constant, t >> S_y L^2 / (k H)) is the steady solve: the storage
term vanishes and the same equations, boundaries and switching rule remain.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .seepage import P1Operator, SeepageBoundaries, SeepageMaterial, node_sets, water_content
from .seepage_result import SeepageResult
from .seepage_steady import check_iteration, head_range, picard, solve_steady


def ramp(start: float, end: float, duration: float) -> Callable[[float], float]:
    """Level rising linearly from ``start`` at t = 0 to ``end`` at t = ``duration``, then
    constant."""
    if not duration > 0:
        raise ValueError(f"duration = {duration} must be > 0 (s)")
    return lambda t: start + (end - start) * min(max(t / duration, 0.0), 1.0)


def time_grid(t_end: float, dt0: float, growth: float = 1.2, dt_max: float | None = None,
              include=()) -> np.ndarray:
    """Step times 0 < t_1 < ... = t_end: first step ``dt0``, each next one ``growth`` times
    longer (capped at ``dt_max``); the times in ``include`` are hit exactly."""
    if not (t_end > 0 and 0 < dt0 <= t_end and growth >= 1.0):
        raise ValueError(f"t_end = {t_end}, dt0 = {dt0}, growth = {growth}: need "
                         "0 < dt0 <= t_end and growth >= 1")
    dt_max = t_end if dt_max is None else dt_max
    ts, t, dt = [], 0.0, dt0
    while t < t_end * (1 - 1e-12):
        t = min(t + dt, t_end)
        ts.append(t)
        dt = min(dt * growth, dt_max)
    return np.unique(np.concatenate([ts, [float(v) for v in include if 0 < v <= t_end]]))


@dataclass
class TransientResult:
    """Snapshots (``SeepageResult`` with ``time``) at the output times, step record, and the
    cumulative water balance: ``storage_change`` (m^2 per m) against ``net_inflow`` (the time
    integral of inflow - outflow, m^2 per m)."""
    snapshots: list
    steps: list = field(default_factory=list, repr=False)
    storage_change: float = 0.0
    net_inflow: float = 0.0
    total_inflow: float = 0.0

    @property
    def times(self) -> np.ndarray:
        return np.array([s.time for s in self.snapshots])

    @property
    def final(self) -> SeepageResult:
        return self.snapshots[-1]

    @property
    def mass_balance_rel_err(self) -> float:
        """|storage change - net inflow| / total inflow over the run."""
        return abs(self.storage_change - self.net_inflow) / max(self.total_inflow, 1e-300)

    def at(self, t: float) -> SeepageResult:
        i = int(np.argmin(np.abs(self.times - t)))
        if abs(self.times[i] - t) > 1e-9 * max(1.0, abs(t)):
            raise ValueError(f"t = {t} is not an output time; have {self.times.tolist()}")
        return self.snapshots[i]


def solve_transient(mesh, bcs: SeepageBoundaries, mat: SeepageMaterial, steps, *,
                    schedule: dict | None = None, output_times=(), h0=None, tol: float = 1e-7,
                    max_iter: int = 200, relax: float = 0.7, op: P1Operator | None = None,
                    anderson: int = 5) -> TransientResult:
    """Backward-Euler run over the step times ``steps`` (increasing, > 0).

    ``schedule``: {head boundary name: level(t)} (others keep their level). Initial state
    ``h0`` (default: the steady solution at the t = 0 levels): the nodal total head at t = 0,
    any field, e.g. a given water table ``h0 = y_w(x)`` (hydrostatic below it, dry above it:
    ``h0 - y < 0`` there is the unsaturated side of the band); the head and seepage-face
    conditions act from the first step on. ``output_times`` must be step
    times; the last step is always kept. ``tol``, ``max_iter``, ``relax`` as in
    :func:`fem_reference.seepage_steady.solve_steady`, per step (``anderson``: depth of the
    Anderson acceleration, which the wetting front of a fast rise needs).
    """
    check_iteration(tol, max_iter, relax, anderson)
    steps = np.asarray(steps, float)
    if steps.ndim != 1 or len(steps) == 0 or steps[0] <= 0 or np.any(np.diff(steps) <= 0):
        raise ValueError("steps must be a non-empty increasing array of times > 0 (s)")
    schedule = dict(schedule or {})
    names = {b.name for b in bcs.head}
    if set(schedule) - names:
        raise ValueError(f"schedule names {sorted(set(schedule) - names)} are not head "
                         f"boundaries; have {sorted(names)}")
    out_t = [float(t) for t in output_times]
    missing = [t for t in out_t if np.min(np.abs(steps - t)) > 1e-9 * max(1.0, t)]
    if missing:
        raise ValueError(f"output_times {missing} are not step times (use time_grid(include=))")
    op = op if op is not None else P1Operator(mesh)
    band = mat.band if mat.band is not None else op.h_mean
    y = mesh.p[1]
    cache: dict = {}
    levels = lambda t: bcs.with_levels(**{n: f(t) for n, f in schedule.items()})  # noqa
    if h0 is None:
        s0 = solve_steady(mesh, levels(0.0), mat, tol=tol, op=op, anderson=anderson)
        h, active_nodes = s0.h.copy(), set(s0.face_nodes.tolist())
    else:
        h = np.asarray(h0, float).copy()
        if h.shape != y.shape or not np.all(np.isfinite(h)):
            raise ValueError(f"h0 must be a finite nodal head array of shape {y.shape} (m); got "
                             f"shape {h.shape}")
        active_nodes = set()
    scale = max(head_range(levels(0.0)), head_range(levels(steps[-1])))
    theta0 = water_content(h - y, mat, band)[0]
    snaps, record, t_prev = [], [], 0.0
    net_in = total_in = 0.0
    for t in steps:
        b_t = levels(t)
        # a step whose Picard iteration fails is split in halves (at most 6 times)
        pending, depth = [(t_prev, t, 0)], 0
        while pending:
            ta, tb, depth = pending.pop(0)
            sets = node_sets(mesh, levels(tb), cache)
            cand = sets.candidates
            active = np.array([c in active_nodes for c in cand], dtype=bool) \
                | (h[cand] - y[cand] > 0)
            dt = tb - ta
            hn, act, hist, ok, kr, r = picard(op, mat, band, sets, h, active, scale=scale,
                                              tol=tol, max_iter=max_iter,
                                              relax=relax / 2 ** depth, storage=(h, dt),
                                              anderson=anderson)
            if not ok:
                if depth >= 6:
                    raise RuntimeError(
                        f"transient seepage: Picard did not converge at t = {tb:.4g} s (dt = "
                        f"{dt:.3g} s, step split {depth} times) in {max_iter} iterations "
                        f"(last max |dh| / range = {hist[-1]['max_dh_rel']:.3g})")
                tm = 0.5 * (ta + tb)
                pending[:0] = [(ta, tm, depth + 1), (tm, tb, depth + 1)]
                continue
            h, active = hn, act
            D = np.union1d(sets.head_nodes, cand[active])
            rin = r[D]
            net_in += dt * float(rin.sum())
            total_in += dt * float(rin[rin > 0].sum())
            active_nodes = set(cand[active].tolist())
            record.append({"time": float(tb), "dt": float(dt), "iterations": len(hist),
                           "split": depth})
        if t == steps[-1] or np.any(np.abs(np.asarray(out_t) - t) <= 1e-9 * max(1.0, t)):
            snaps.append(SeepageResult(mesh, op, mat, b_t, band, h.copy(), kr, r, sets,
                                       cand[active], hist, ok, tol, time=float(t)))
        t_prev = t
    storage = float(op.lumped @ (water_content(h - y, mat, band)[0] - theta0))
    return TransientResult(snaps, record, storage, net_in, total_in)
