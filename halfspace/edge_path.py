r"""Static contact curves parametrized by the contact radius (model units).

On the edge-following grid (:mod:`halfspace.edge_grid`) the static curve in
contact is traced in the contact radius ``a`` instead of the arclength:
every point lives on the reference grid scaled to ``lambda = a``, with the
contact edge pinned on the band-centre node ``k``,

.. math::

    F(u; h_0) = 0, \qquad h_0 + r_k^2/2 - u_k = 1.1 \quad (r_k = a),

solved by Newton for ``(u, h0)`` (bordered Jacobian ``[[J, dF/dh0],
[-e_k^T, 1]]``). Why: the fields in the stretched coordinate ``rho = r/a``
vary smoothly with ``a``, while on any grid that stays put between points
the edge crosses nodes, each crossing a kink of the discrete curve that
caps the step at a fraction of the node spacing. Here the predictor (the
nodal fields extrapolated in ``a`` at fixed ``rho``) is accurate and the
step is limited by the physics (h0 and force changes). A JKR-like curve is
a graph over ``a``, so no arclength is needed; a point is stable under
drive control exactly when h0 decreases as ``a`` grows
(``d delta / d a > 0`` in JKR terms).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.linalg import lu_factor

from halfspace.continuation import CurvePoint, golden_section
from halfspace.edge_grid import EDGE_GAP, MovingGrid
from halfspace.equilibrium import (
    CHORD_CONTRACTION,
    Evaluation,
    StepProblem,
    lu_solve,
    max_step_fraction,
)
from halfspace.transfer import transfer
from vecontact.errors import NewtonFailure

#: past points of the contact-radius predictor (3: quadratic extrapolation in a;
#: the linear one misses the edge profile, which sharpens in rho = r/a as a grows,
#: by ~0.1-1 z0 per step)
PREDICTOR_POINTS = 3
#: on the unstable branch, h0 may change this many times ``dh0_max`` per point
UNSTABLE_DH0_FACTOR = 8.0

__all__ = ["PinnedLU", "contact_edge_of", "land_pinned", "on_model", "pinned_at_h0",
           "trace_in_radius"]


def _lagrange_weights(nodes: list[float], x: float) -> list[float]:
    """Weights of the Lagrange polynomial through ``nodes`` evaluated at ``x``."""
    return [math.prod((x - nodes[j]) / (nodes[i] - nodes[j]) for j in range(len(nodes)) if j != i)
            for i in range(len(nodes))]


class PinnedLU:
    """The latest bordered-Jacobian factorization of the pinned solves.

    A numerics cache shared by consecutive pinned solves (trace points,
    fold and level searches): in the stretched coordinate the bordered
    Jacobian of a neighbouring contact radius on the same reference grid
    differs little, so its LU serves as a chord matrix and most solves
    need no factorization (O(N^2) per iteration instead of O(N^3)). It is
    used only for the same reference operators and pinned node; poor
    contraction refactors (as :func:`halfspace.equilibrium.newton` does).
    """

    def __init__(self) -> None:
        self.lu = None
        self.key = None
        self.n_factorizations = 0

    def factor(self, problem: StepProblem, ev: Evaluation, k: int):
        n = len(ev.u)
        J, dF_dh0 = problem.jacobian(ev)
        A = np.zeros((n + 1, n + 1))
        A[:n, :n], A[:n, n], A[n, k], A[n, n] = J, dF_dh0, -1.0, 1.0
        self.lu = lu_factor(A, check_finite=False)
        self.key = (id(problem.model.operator_family), k)
        self.n_factorizations += 1
        return self.lu

    def usable(self, problem: StepProblem, k: int):
        """The cached LU if it belongs to the same reference operators and node."""
        return self.lu if self.key == (id(problem.model.operator_family), k) else None


def on_model(problem: StepProblem, model) -> StepProblem:
    """``problem`` on another grid; a zero history (elastic) needs no transfer."""
    if model is problem.model:
        return problem
    if not problem.u_hist.any():
        return StepProblem(model, problem.compliance, np.zeros(model.n))
    return problem.moved(model)


def _pinned_newton(problem: StepProblem, k: int, u: np.ndarray, h0: float, *, tol: float,
                   max_iter: int, cache: PinnedLU | None = None) -> tuple[Evaluation, int]:
    """Newton on ``[F(u; h0) = 0, gap_k = EDGE_GAP]`` from (u, h0).

    Chord iterations on ``cache``'s factorization while they contract by
    ``CHORD_CONTRACTION``; converged when the estimated remaining error
    is below ``tol`` (z0).
    """
    cache = cache if cache is not None else PinnedLU()
    rk2 = problem.model.undeformed_all[k]  # the undeformed gap minus h0 at the pinned node
    lu = cache.usable(problem, k)
    fresh = lu is None
    previous = None
    if not np.all(h0 + problem.model.undeformed_all[:len(u)] - u > 0):
        raise NewtonFailure("the guess of a pinned solve closes the gap")
    ev = problem.evaluate(u, h0)
    for it in range(1, max_iter + 1):
        rhs = np.append(ev.residual, h0 + rk2 - u[k] - EDGE_GAP)
        if lu is None:
            lu, fresh = cache.factor(problem, ev, k), True
        dz = -lu_solve(lu, rhs)
        size = float(np.abs(dz).max())
        if previous is not None and size > CHORD_CONTRACTION * previous:
            lu, previous = None, None  # poor contraction: refactor at this iterate
            continue
        alpha = max_step_fraction(ev.gap, dz[:-1] - dz[-1])
        if alpha < 1.0 and not fresh:
            lu, previous = None, None  # a stale matrix: refactor before damping
            continue
        u, h0 = u + alpha * dz[:-1], h0 + alpha * dz[-1]
        ev = problem.evaluate(u, h0)
        ratio = min(size / previous, 0.9) if previous else 0.0
        remaining = size * ratio / (1 - ratio) if previous else size
        if alpha == 1.0 and remaining < tol:
            return ev, it
        previous = size if alpha == 1.0 else None
        if alpha < 1.0:
            lu = None
        fresh = False
    raise NewtonFailure(f"pinned-edge Newton did not converge at a = {problem.model.r[k]:.6g}")


def trace_in_radius(
    problem: StepProblem,
    grid: MovingGrid,
    start: Evaluation,
    a_start: float,
    stop: Callable[[CurvePoint], bool],
    *,
    dh0_max: float,
    dforce_max: float,
    force_scale: float,
    tol: float,
    max_iter: int = 25,
    max_points: int = 20000,
    cache: PinnedLU | None = None,
) -> list[CurvePoint]:
    """Points of the contact curve for ``a`` increasing from ``a_start``.

    ``start`` is an equilibrium near contact radius ``a_start`` (ell) on
    any grid; the first point is it re-solved with the edge pinned at
    ``a_start``. Step control: a step in ``a`` is rejected (halved) when
    Newton fails or h0 moves by more than its cap (``dh0_max``, or
    ``UNSTABLE_DH0_FACTOR`` times it on the unstable branch) or the force
    by more than ``dforce_max (1 + |F| / force_scale)``; after an accepted
    step the next one aims at 0.8 of the tighter of the two limits (from
    the slopes just measured), growing at most by 1.5. Stops after the
    point for which ``stop(point)`` is true. ``cache``: the pinned solves'
    factorization, shared with later searches on these points.
    """
    cache = cache if cache is not None else PinnedLU()
    points = [_first_point(problem, grid, start, a_start, tol=tol, max_iter=max_iter,
                           cache=cache)]
    # the history in the stretched frame: (a, u at fixed rho indices, h0, rho)
    past = [(a_start, points[0].ev.u, points[0].ev.h0, grid.rho)]
    a, da = a_start, 0.02 * a_start
    while len(points) < max_points:
        a_new = a + da
        model, rho, past, guess_u, guess_h = _predicted(past, grid, a_new)
        cur = points[-1].ev
        try:
            ev, its = _pinned_newton(on_model(problem, model), grid.edge_index, guess_u, guess_h,
                                     tol=tol, max_iter=max_iter, cache=cache)
            use = _step_use(ev, cur, dh0_max, dforce_max, force_scale)
        except NewtonFailure:
            use, its = math.inf, max_iter
        if use > 1.0:  # too far: halve the step
            da *= 0.5
            if da < 1e-9 * a:
                raise NewtonFailure(f"contact-radius continuation stalled at a = {a:.6g}")
            continue
        stable = ev.h0 < cur.h0  # pushing in grows the contact
        point = CurvePoint(ev, np.zeros(model.n), -1.0 if stable else 1.0, stable, its)
        if len(points) >= 2 and stable != points[-1].stable:
            # a fold (jump point) between points[-2] and this one: insert it exactly
            points.append(_fold(problem, grid, points[-2].ev, ev, maximum=stable, tol=tol,
                                max_iter=max_iter, cache=cache, extra=(points[-1].ev,)))
        points.append(point)
        past = (past + [(a_new, ev.u, ev.h0, rho)])[-PREDICTOR_POINTS:]
        a = a_new
        if stop(point):
            return points
        # aim at 0.8 of the binding limit; a hard solve (or a stable/unstable
        # change, where the slopes just measured do not hold) does not grow
        grow = 1.5 if its <= 8 and len(points) >= 3 and points[-2].stable == stable else 1.0
        da *= float(np.clip(0.8 / max(use, 1e-12), 0.5, grow))
    raise NewtonFailure(f"contact-radius continuation exceeded {max_points} points")


def _first_point(problem: StepProblem, grid: MovingGrid, start: Evaluation, a_start: float, *,
                 tol: float, max_iter: int, cache: PinnedLU) -> CurvePoint:
    """``start`` re-solved with the edge pinned at ``a_start`` (a stable point)."""
    model = grid.at_edge(a_start)
    u0 = transfer(start.u, start.model.r, model.r)
    ev, its = _pinned_newton(on_model(problem, model), grid.edge_index, u0, start.h0, tol=tol,
                             max_iter=max_iter, cache=cache)
    return CurvePoint(ev, np.zeros(model.n), -1.0, True, its)


def _predicted(past: list[tuple], grid: MovingGrid, a_new: float):
    """The grid pinned at ``a_new`` and the guess there from the past points.

    Returns ``(model, rho, past, u, h0)``: the model and its reference
    nodes (a fold search may rebuild them later), the past points moved
    onto those nodes if the operators were rebuilt since, and the
    predictor, the past points' polynomial in ``a`` (Lagrange, up to
    quadratic) at fixed rho.
    """
    model = grid.at_edge(a_new)
    rho = grid.rho
    past = [(ap, up if rp is rho else transfer(up, rp, rho), hp, rho) for ap, up, hp, rp in past]
    weights = _lagrange_weights([p[0] for p in past], a_new)
    guess_u = sum(wi * p[1] for wi, p in zip(weights, past, strict=True))
    guess_h = sum(wi * p[2] for wi, p in zip(weights, past, strict=True))
    return model, rho, past, guess_u, guess_h


def _step_use(ev: Evaluation, cur: Evaluation, dh0_max: float, dforce_max: float,
              force_scale: float) -> float:
    """The step from ``cur`` to ``ev`` as a fraction of its h0 and force caps (> 1: too far)."""
    # the unstable branch is never a stable path point: it only has to
    # carry the curve to the next fold, so h0 may move further there
    cap = dh0_max * (1 if ev.h0 < cur.h0 else UNSTABLE_DH0_FACTOR)
    force_cap = dforce_max * (1 + abs(cur.force) / force_scale)
    return max(abs(ev.h0 - cur.h0) / cap, abs(ev.force - cur.force) / force_cap)


class _Segment:
    """Pinned solves between two pinned states, guessed from the nearest solved states.

    Searches (fold, level) solve at many radii of one segment. Each guess
    is the quadratic (Lagrange, in the contact radius, stretched frame)
    through the three solved states nearest to the new radius: the
    segment's ends, ``extra`` pinned states of the same branch next to
    them, and the search's own earlier solves. As the bracket closes the
    guesses become exact to its cube, so late solves take one or two
    chord iterations (the linear interpolation of the ends alone misses
    by ~0.1-1 z0 at the edge).
    """

    def __init__(self, problem, grid, a: Evaluation, b: Evaluation, *, tol, max_iter, cache,
                 extra: tuple[Evaluation, ...] = ()):
        self.problem, self.grid, self.tol, self.max_iter = problem, grid, tol, max_iter
        self.cache = cache
        self.ea, self.eb = contact_edge_of(a), contact_edge_of(b)
        self.solved = [(contact_edge_of(ev), ev) for ev in (a, b, *extra)]

    def solve(self, w: float) -> Evaluation:
        """The pinned state at the fraction ``w`` of the segment."""
        return self.solve_at(self.ea + w * (self.eb - self.ea))

    def solve_at(self, edge: float) -> Evaluation:
        """The pinned state with the contact edge at ``edge`` (ell)."""
        model = self.grid.at_edge(edge)
        rho = model.r / edge
        near = []
        for x in sorted(self.solved, key=lambda x: abs(x[0] - edge)):
            if all(abs(x[0] - y[0]) > 1e-12 * edge for y in near):  # distinct nodes
                near.append(x)
        near = near[:PREDICTOR_POINTS]
        weights = _lagrange_weights([x[0] for x in near], edge)
        guess_u = sum(wi * _stretched(ev, e, model, rho)
                      for wi, (e, ev) in zip(weights, near, strict=True))
        guess_h = sum(wi * ev.h0 for wi, (_, ev) in zip(weights, near, strict=True))
        ev, _ = _pinned_newton(on_model(self.problem, model), self.grid.edge_index, guess_u,
                               guess_h, tol=self.tol, max_iter=self.max_iter, cache=self.cache)
        self.solved.append((edge, ev))
        return ev


def _fold(problem, grid, a: Evaluation, b: Evaluation, *, maximum: bool, tol: float,
          max_iter: int, cache: PinnedLU | None = None,
          extra: tuple[Evaluation, ...] = ()) -> CurvePoint:
    """The extremum of h0 in the contact radius between two pinned states.

    Golden-section search on pinned solves; the fold ends the stable
    branch (the point of a jump), so it is returned as stable. Without
    it, the last traced stable point would stand for the fold, and the
    force there (the pull-off at moderate mu) would depend on the step.
    """
    sign = 1.0 if maximum else -1.0
    segment = _Segment(problem, grid, a, b, tol=tol, max_iter=max_iter, cache=cache, extra=extra)
    best = golden_section(segment.solve, 0.0, 1.0, lambda ev: -sign * ev.h0, tol=1e-4)
    return CurvePoint(best, np.zeros(best.model.n), 0.0, True, 0)


def _stretched(ev: Evaluation, edge: float, model, rho: np.ndarray) -> np.ndarray:
    """The deformation of the pinned state ``ev`` at the stretched nodes ``rho``.

    A state on the same reference operators has its nodes at the same rho
    (both pinned on the band centre): no interpolation.
    """
    if ev.model.operator_family is model.operator_family:
        return ev.u
    return transfer(ev.u, ev.model.r / edge, rho)


def contact_edge_of(ev: Evaluation) -> float:
    """The pinned edge radius of a state from :func:`trace_in_radius` (ell)."""
    return float(ev.model.r[np.argmin(np.abs(ev.gap - EDGE_GAP))])


def land_pinned(problem: StepProblem, grid: MovingGrid, a: Evaluation, b: Evaluation,
                h0: float, *, tol: float, max_iter: int, cache: PinnedLU | None = None,
                extra: tuple[Evaluation, ...] = ()) -> Evaluation:
    """The pinned equilibrium with drive ``h0`` between two pinned states.

    Regula falsi (Illinois) in the contact radius on ``h0(a)``: pinned
    solves are well conditioned, while Newton at fixed h0 is not for a
    large soft contact (the edge position is a near-null mode of the
    drive-controlled Jacobian: its restoring stiffness is ~x_edge/a of the
    local one). Converged when h0 is within ``10 tol`` (z0) of the target
    (the pinned solves are converged to ``tol``, so h0 carries that noise)
    or the bracket in the contact radius has closed to 1e-9 of the segment.
    """
    lo, hi = (0.0, a.h0 - h0), (1.0, b.h0 - h0)
    if lo[1] == 0:
        return a
    if hi[1] == 0:
        return b
    side = 0
    segment = _Segment(problem, grid, a, b, tol=tol, max_iter=max_iter, cache=cache, extra=extra)
    for _ in range(60):
        w = lo[0] - lo[1] * (hi[0] - lo[0]) / (hi[1] - lo[1])
        ev = segment.solve(w)
        f = ev.h0 - h0
        if abs(f) < 10 * tol or hi[0] - lo[0] < 1e-9:
            return ev
        if f * lo[1] > 0:
            lo = (w, f)
            if side == -1:
                hi = (hi[0], hi[1] / 2)
            side = -1
        else:
            hi = (w, f)
            if side == 1:
                lo = (lo[0], lo[1] / 2)
            side = 1
    raise NewtonFailure(f"no pinned equilibrium at h0 = {h0:.6g} z0 between the points")


def _is_pinned(ev: Evaluation, k: int) -> bool:
    """Whether ``ev`` has its contact edge on node ``k`` (a pinned state)."""
    return abs(float(ev.gap[k]) - EDGE_GAP) < 1e-3


def pinned_at_h0(problem: StepProblem, grid: MovingGrid, guess: Evaluation, a0: float, h0: float,
                 *, tol: float, max_iter: int, cache: PinnedLU | None = None,
                 known: tuple[Evaluation, ...] = (), h0_tol: float | None = None,
                 max_solves: int = 30) -> Evaluation:
    """The stable pinned equilibrium at drive ``h0``, its contact radius sought from ``a0``.

    For a large soft contact Newton at fixed h0 is ill conditioned: the
    edge position is a near-null mode of the drive-controlled Jacobian
    (its restoring stiffness is ~x_edge/a of the local one), and the sign
    of that mode's eigenvalue is the discretization's, not the physics'
    (measured at Tabor 59: -5e-4 against 0.7 for the next mode on a state
    whose h0 falls by 20 z0 per ell of contact radius). Pinned solves are
    well conditioned: the contact radius with ``h0(a) = h0`` is found by the
    secant method on pinned solves (the first at ``a0``, then a probe one
    fine spacing toward the target), and the state is stable when h0 falls
    as ``a`` grows between the last two solves. Converged when h0 is within
    ``h0_tol`` (default ``tol``, z0) of the target.

    Guesses: the quadratic in the contact radius (stretched frame) through
    the nearest solved states, among them ``known`` pinned states of this
    branch on the grid's rung (the last steps: a guess whose edge is off
    the pinned node needs many iterations to move it there); without
    those, ``guess`` re-solved at ``a0``.

    Raises :class:`NewtonFailure` when a pinned solve fails, when h0 rises
    with ``a`` (the unstable branch, or a fold between), or after
    ``max_solves`` solves.
    """
    cache = cache if cache is not None else PinnedLU()
    h0_tol = tol if h0_tol is None else h0_tol
    model = grid.at_edge(a0)
    k = grid.edge_index
    known = tuple(ev for ev in known
                  if ev.model.operator_family is model.operator_family and _is_pinned(ev, k))
    if known:
        segment = _Segment(problem, grid, known[0], known[-1], tol=tol, max_iter=max_iter,
                           cache=cache, extra=known)
        first = segment.solve_at(a0)
    else:
        first = _first_point(problem, grid, guess, a0, tol=tol, max_iter=max_iter,
                             cache=cache).ev
        segment = _Segment(problem, grid, first, first, tol=tol, max_iter=max_iter, cache=cache)
    spacing = float(first.model.r[k + 1] - first.model.r[k])
    # on the stable branch a larger contact has a lower h0
    probe = a0 + (spacing if first.h0 > h0 else -spacing)
    solves = [(a0, first), (probe, segment.solve_at(probe))]
    while len(solves) <= max_solves:
        (a_prev, prev), (a_cur, cur) = solves[-2], solves[-1]
        slope = (cur.h0 - prev.h0) / (a_cur - a_prev)
        if not slope < 0:
            raise NewtonFailure(f"no stable pinned equilibrium near a = {a_cur:.6g}: h0 rises "
                                "with the contact radius")
        if abs(cur.h0 - h0) < h0_tol:
            return cur
        # at most a factor 2 in the contact radius per solve (the secant of a curved h0(a)
        # can overshoot far), never below the grid's smallest contact
        a_new = float(np.clip(a_cur + (h0 - cur.h0) / slope, 0.5 * a_cur, 2.0 * a_cur))
        if a_new < grid.min_scale:
            raise NewtonFailure(f"no pinned equilibrium at h0 = {h0:.6g} z0: the contact radius "
                                f"would fall below the grid's smallest ({grid.min_scale:.3g})")
        solves.append((a_new, segment.solve_at(a_new)))
    raise NewtonFailure(f"no pinned equilibrium at h0 = {h0:.6g} z0 within {max_solves} solves")
