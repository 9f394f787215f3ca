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

from halfspace.continuation import CurvePoint, between, golden_section, trace
from halfspace.edge_grid import contact_edge
from halfspace.edge_path import land_pinned, trace_in_radius
from halfspace.equilibrium import Evaluation, StepProblem, newton
from vecontact.errors import NewtonFailure

__all__ = ["Lander", "StaticPath", "static_path", "with_levels"]

#: the DMT pull-off 2 pi R gamma in model units (force unit A R / (6 pi z0^2))
DMT_FORCE = 3 * np.pi / 4
#: largest force change between traced points: this fraction of (DMT_FORCE + |F|)
FORCE_RESOLUTION = 0.02
#: on the edge-following grid, contact radius (in units of the grid's smallest
#: band radius) from which the curve is traced in the contact radius
#: (halfspace.edge_path) instead of the arclength
A_SWITCH = 2.0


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
    #: solves equilibria at a given h0 between two of the path's states
    lander: Lander | None = None


class Lander:
    """Equilibrium at a given drive h0 between two traced states.

    Newton at fixed h0 from their interpolation; between two states of
    the contact-radius trace (:mod:`halfspace.edge_path`, ids in
    ``pinned``) a regula falsi on pinned-edge solves instead.
    """

    def __init__(self, problem: StepProblem, tol: float, max_iter: int, grid=None,
                 pinned: set[int] | None = None) -> None:
        self.problem, self.tol, self.max_iter = problem, tol, max_iter
        self.grid, self.pinned = grid, pinned or set()

    def at_h0(self, a: Evaluation, b: Evaluation, h0: float) -> Evaluation:
        if id(a) in self.pinned and id(b) in self.pinned:
            ev = land_pinned(self.problem, self.grid, a, b, h0, tol=self.tol,
                             max_iter=self.max_iter)
            self.pinned.add(id(ev))
            return ev
        w = (h0 - a.h0) / (b.h0 - a.h0) if b.h0 != a.h0 else 1.0
        model, guess = between(a, b, float(np.clip(w, 0.0, 1.0)))
        return newton(self.problem.moved(model), guess, h0, tol=self.tol,
                      max_iter=self.max_iter)[0]


def _walk(lander: Lander, points, order, sense):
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
        landed = lander.at_h0(points[order[land_at - 1]].ev, points[order[land_at]].ev, h_jump)
        jumps.append((path[-1], landed))
        path.append(landed)
        k = land_at
    return path, jumps


def _refine_minimum(lander: Lander, path: list[Evaluation]) -> list[Evaluation]:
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
    bracket = (lo, path[k], hi)

    def solve(h0: float) -> Evaluation:
        # from the bracketing points on the side of h0
        i = 0 if (h0 - path[k].h0) * (lo.h0 - path[k].h0) > 0 else 1
        return lander.at_h0(bracket[i], bracket[i + 1], h0)

    best = golden_section(solve, lo.h0, hi.h0, lambda ev: ev.force, tol=1e-6)
    if best.force >= path[k].force:
        return path
    insert = k if (best.h0 - path[k].h0) * (path[-1].h0 - path[0].h0) < 0 else k + 1
    return path[:insert] + [best] + path[insert:]


def with_levels(lander: Lander, path: list[Evaluation], levels: np.ndarray):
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
            try:
                out.append(lander.at_h0(a, b, level))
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
    progress=None,
) -> StaticPath:
    """Trace the curve and extract the stable approach and retract paths.

    ``grid`` (optional :class:`~halfspace.edge_grid.MovingGrid`): the curve
    is traced on the grid that follows the contact edge; ``problem`` is
    then the problem on the grid's starting model.
    """
    n = problem.model.n
    start, _ = newton(problem, np.zeros(n), h0_start, tol=tol, max_iter=max_iter)

    done = [0.0]

    def reached(point: CurvePoint) -> bool:
        if progress is not None and point.stable:
            # drive travel reached on the stable path (the trace is most of the work)
            done[0] = max(done[0], (h0_start - point.h0) / (h0_start - h0_turn))
            progress(0.95 * min(done[0], 1.0))
        return point.stable and point.h0 <= h0_turn

    def reached_or_contact(point: CurvePoint) -> bool:
        return reached(point) or contact_edge(point.ev) >= A_SWITCH * grid.min_scale

    dforce = FORCE_RESOLUTION * DMT_FORCE
    points = trace(problem, start, -1.0, reached if grid is None else reached_or_contact,
                   ds=0.05, ds_max=4 * dh0_max, dh0_max=dh0_max, du_max=0.2, dforce_max=dforce,
                   force_scale=DMT_FORCE, tol=tol, grid=grid)
    pinned: set[int] = set()
    if grid is not None and not reached(points[-1]):
        # in contact: on along the contact radius, the edge pinned on a node
        more = trace_in_radius(problem, grid, points[-1].ev, contact_edge(points[-1].ev),
                               reached, dh0_max=dh0_max, dforce_max=dforce,
                               force_scale=DMT_FORCE, tol=tol, max_iter=max_iter)
        # the first is the switch point re-solved pinned (its stability unknown)
        pinned = {id(p.ev) for p in more[1:]}
        points = points + more[1:]
    lander = Lander(problem, tol, max_iter, grid, pinned)
    # land exactly on the turning point
    end = lander.at_h0(points[-2].ev, points[-1].ev, h0_turn)
    points[-1] = CurvePoint(end, points[-1].tangent_u, points[-1].tangent_h0, True, 0)
    idx = list(range(len(points)))
    approach, jumps_in = _walk(lander, points, idx, -1.0)
    retract, jumps_out = _walk(lander, points, idx[::-1], +1.0)
    retract = _refine_minimum(lander, retract)
    jumps = [("in", a, b) for a, b in jumps_in] + [("out", a, b) for a, b in jumps_out]
    return StaticPath(
        approach=approach,
        retract=retract,
        jumps=jumps,
        unstable=[p.ev for p in points if not p.stable],
        n_points=len(points),
        iterations=sum(p.iterations for p in points),
        lander=lander,
    )
