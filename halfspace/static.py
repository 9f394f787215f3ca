"""Quasi-static elastic loading-unloading path with jumps (model units).

The equilibrium curve ``F(u; h0) = 0`` for one modulus is traced once by
continuation from ``start`` down to ``turn``, unstable branches included.
Under drive (displacement) control the body follows a stable branch
until it ends at a fold, then jumps at the same h0 to the stable branch
that continues in the drive direction:

- approach (h0 decreasing): jumps into contact at local minima of h0
  along the curve;
- retract (h0 increasing): the same curve walked backwards, jumping out
  at local maxima.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from halfspace.continuation import CurvePoint, trace
from halfspace.equilibrium import Evaluation, StepProblem, newton

__all__ = ["StaticPath", "static_path"]


@dataclass(frozen=True)
class StaticPath:
    """Stable path (approach then retract), its jumps and the unstable points."""

    approach: list[Evaluation]
    retract: list[Evaluation]
    #: (kind, state before, state after) with kind "in" or "out"
    jumps: list[tuple[str, Evaluation, Evaluation]]
    unstable: list[Evaluation]
    n_points: int
    iterations: int


def _land(problem, points, j, h_jump, tol, max_iter) -> Evaluation:
    """Equilibrium at h_jump on the segment (j-1, j) of the traced curve."""
    a, b = points[j - 1].ev, points[j].ev
    w = (h_jump - a.h0) / (b.h0 - a.h0) if b.h0 != a.h0 else 1.0
    guess = a.u + np.clip(w, 0.0, 1.0) * (b.u - a.u)
    ev, _ = newton(problem, guess, h_jump, tol=tol, max_iter=max_iter)
    return ev


def _walk(problem, points, order, sense, tol, max_iter):
    """Stable path through ``points`` in ``order`` with h0 moving by ``sense``."""
    path: list[Evaluation] = []
    jumps = []
    k = 0
    while k < len(order):
        p = points[order[k]]
        if p.stable:
            if path and (p.h0 - path[-1].h0) * sense < 0:
                k += 1  # behind a landing point
                continue
            path.append(p.ev)
            k += 1
            continue
        # fold: the branch ends at the extreme h0 reached
        h_jump = path[-1].h0 if path else p.h0
        land_at = None
        for j in range(k + 1, len(order)):
            a, b = points[order[j - 1]], points[order[j]]
            if b.stable and (a.h0 - h_jump) * (b.h0 - h_jump) <= 0:
                land_at = j
                break
        if land_at is None:
            break  # the drive ends before another stable branch
        seq = [points[i] for i in order]
        landed = _land(problem, seq, land_at, h_jump, tol, max_iter)
        jumps.append((path[-1], landed))
        path.append(landed)
        k = land_at
    return path, jumps


def static_path(
    problem: StepProblem,
    h0_start: float,
    h0_turn: float,
    *,
    tol: float,
    max_iter: int,
    dh0_max: float,
) -> StaticPath:
    """Trace the curve and extract the stable approach and retract paths."""
    n = problem.model.n
    start, _ = newton(problem, np.zeros(n), h0_start, tol=tol, max_iter=max_iter)

    def reached(point: CurvePoint) -> bool:
        return point.stable and point.h0 <= h0_turn

    points = trace(problem, start, -1.0, reached, ds=0.05, ds_max=4 * dh0_max,
                   dh0_max=dh0_max, du_max=0.2, tol=tol)
    # land exactly on the turning point
    end = _land(problem, points, len(points) - 1, h0_turn, tol, max_iter)
    points[-1] = CurvePoint(end, points[-1].tangent_u, points[-1].tangent_h0, True, 0)
    idx = list(range(len(points)))
    approach, jumps_in = _walk(problem, points, idx, -1.0, tol, max_iter)
    retract, jumps_out = _walk(problem, points, idx[::-1], +1.0, tol, max_iter)
    jumps = [("in", a, b) for a, b in jumps_in] + [("out", a, b) for a, b in jumps_out]
    return StaticPath(
        approach=approach,
        retract=retract,
        jumps=jumps,
        unstable=[p.ev for p in points if not p.stable],
        n_points=len(points),
        iterations=sum(p.iterations for p in points),
    )
