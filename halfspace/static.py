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

from halfspace.continuation import CurvePoint, between, land, trace
from halfspace.equilibrium import Evaluation, NewtonFailure, StepProblem, newton

__all__ = ["StaticPath", "static_path", "with_levels"]

#: the DMT pull-off 2 pi R gamma in model units (force unit A R / (6 pi z0^2))
DMT_FORCE = 3 * np.pi / 4
#: largest force change between traced points: this fraction of (DMT_FORCE + |F|)
FORCE_RESOLUTION = 0.02
#: largest nodal deformation change between traced points on the edge-following
#: grid (z0); 0.2 on fixed grids. The edge crosses DRIFT nodes between remeshes,
#: each node going from open (a few z0) to contact: a tighter limit would cost
#: many points per node crossed
EDGE_DU_MAX = 1.0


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
        landed, _ = land(problem, seq, land_at, h_jump, tol=tol, max_iter=max_iter)
        jumps.append((path[-1], landed))
        path.append(landed)
        k = land_at
    return path, jumps


def _refine_minimum(problem, path: list[Evaluation], tol, max_iter) -> list[Evaluation]:
    """Insert the exact force minimum (the pull-off) between traced points.

    Golden-section search in h0 on the stable branch around the lowest
    traced point; skipped where that point ends a branch (a jump).
    """
    forces = np.array([e.force for e in path])
    k = int(np.argmin(forces))
    if k == 0 or k == len(path) - 1:
        return path
    lo, hi = path[k - 1], path[k + 1]
    if abs(hi.h0 - lo.h0) > 2.5 * max(abs(path[k].h0 - lo.h0), abs(hi.h0 - path[k].h0)):
        return path  # a jump lands next to the minimum: not a smooth interior minimum
    golden = (np.sqrt(5) - 1) / 2

    bracket = (lo, path[k], hi)

    def solve(h0: float) -> Evaluation:
        # guess: u interpolated linearly in h0 between the bracketing points
        i = 0 if (h0 - path[k].h0) * (lo.h0 - path[k].h0) > 0 else 1
        a, b = bracket[i], bracket[i + 1]
        w = (h0 - a.h0) / (b.h0 - a.h0)
        return newton(problem.on_grid_of(b), between(a, b, w), h0, tol=tol,
                      max_iter=max_iter)[0]

    a, b = lo.h0, hi.h0
    c, d = b - golden * (b - a), a + golden * (b - a)
    fc, fd = solve(c), solve(d)
    for _ in range(40):
        if abs(b - a) < 1e-6:
            break
        if fc.force < fd.force:
            b, d, fd = d, c, fc
            c = b - golden * (b - a)
            fc = solve(c)
        else:
            a, c, fc = c, d, fd
            d = a + golden * (b - a)
            fd = solve(d)
    best = fc if fc.force < fd.force else fd
    if best.force >= path[k].force:
        return path
    insert = k if (best.h0 - path[k].h0) * (path[-1].h0 - path[0].h0) < 0 else k + 1
    return path[:insert] + [best] + path[insert:]


def with_levels(problem, path: list[Evaluation], levels: np.ndarray, tol, max_iter):
    """``path`` with exact equilibria inserted where h0 crosses ``levels``.

    Between consecutive path points (never across a jump, where h0 does
    not move) each level is solved by Newton from the linear
    interpolation; a level that does not converge is left out.
    """
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        lo, hi = sorted((a.h0, b.h0))
        inside = levels[(levels > lo + 1e-9) & (levels < hi - 1e-9)]
        for level in sorted(inside, key=lambda x: abs(x - a.h0)):
            w = (level - a.h0) / (b.h0 - a.h0)
            try:
                out.append(newton(problem.on_grid_of(b), between(a, b, w), level, tol=tol,
                                  max_iter=max_iter)[0])
            except NewtonFailure:
                continue
        out.append(b)
    return out


def static_path(
    problem: StepProblem,
    h0_start: float,
    h0_turn: float,
    *,
    tol: float,
    max_iter: int,
    dh0_max: float,
    grid=None,
) -> StaticPath:
    """Trace the curve and extract the stable approach and retract paths.

    ``grid`` (optional :class:`~halfspace.edge_grid.MovingGrid`): the curve
    is traced on the grid that follows the contact edge; ``problem`` is
    then the problem on the grid's starting model.
    """
    n = problem.model.n
    start, _ = newton(problem, np.zeros(n), h0_start, tol=tol, max_iter=max_iter)

    def reached(point: CurvePoint) -> bool:
        return point.stable and point.h0 <= h0_turn

    points = trace(problem, start, -1.0, reached, ds=0.05, ds_max=4 * dh0_max,
                   dh0_max=dh0_max, du_max=0.2 if grid is None else EDGE_DU_MAX, dforce_max=FORCE_RESOLUTION * DMT_FORCE,
                   force_scale=DMT_FORCE, tol=tol, grid=grid)
    # land exactly on the turning point
    end, _ = land(problem, points, len(points) - 1, h0_turn, tol=tol, max_iter=max_iter)
    points[-1] = CurvePoint(end, points[-1].tangent_u, points[-1].tangent_h0, True, 0)
    idx = list(range(len(points)))
    approach, jumps_in = _walk(problem, points, idx, -1.0, tol, max_iter)
    retract, jumps_out = _walk(problem, points, idx[::-1], +1.0, tol, max_iter)
    retract = _refine_minimum(problem, retract, tol, max_iter)
    jumps = [("in", a, b) for a, b in jumps_in] + [("out", a, b) for a, b in jumps_out]
    return StaticPath(
        approach=approach,
        retract=retract,
        jumps=jumps,
        unstable=[p.ev for p in points if not p.stable],
        n_points=len(points),
        iterations=sum(p.iterations for p in points),
    )
