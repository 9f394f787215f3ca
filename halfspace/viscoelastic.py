r"""Implicit viscoelastic time stepping of eq 3 (model units).

Each step is the static-like problem ``u = u_hist - c_eff q`` of the
creep history over the step (exponential integrator, second order:
:mod:`halfspace.creep`), solved by damped Newton. Where that step problem
has no nearby solution even for tiny steps (a fold of the instantaneous
response: a genuine jump), the state is carried across by continuation
in h0 of the same step problem to the next stable branch. On the edge
grid in contact, steps that the error estimate collapses toward a fold
are taken by that continuation too, doubling until one crosses the fold
(the fold mode of :meth:`halfspace.step_control.StepControl.near_fold`).
A large soft contact on the edge grid, whose edge position is a near-null
mode of Newton at fixed h0, is stepped by pinned-edge solves instead
(:meth:`ViscoelasticStepper.solve_pinned`), and past the fold of its
pinned curve it jumps out to the state out of contact.

Step control: the local error is estimated by the distance between the
Newton solution and the linear extrapolation of the two previous steps,
kept near ``step_tol * clip(max|u| / z0, 0.01, 1)`` (so that it is
relative to the deformation while the surfaces only bulge); steps never cross drive corners or the h0 levels
at which profiles are saved. The step size is set by
:class:`halfspace.step_control.StepControl`.

On the edge-following grid (:mod:`halfspace.edge_follow`) the states are
compared in a frame that follows the measured contact edge (:func:`halfspace.edge_grid.aligned`):
each past state on its own grid, its edge mapped onto the edge the step
predicts. There the fields near the edge change smoothly in time and the
estimate is ``~ dt^2 d2u/dt2`` of the shape that moves with the edge, so
the step is set by how fast that shape changes, not by how far the edge
moves relative to its adhesive zone (the edge moves tens of fine
spacings per step). What it bounds: the deformation's second difference
in that frame, ``<= 4 step_tol`` per step; the pull-off converges at
about second order in the step (order 0.91 in step_tol, measured on case
3 at mu ~ 12.7 in tests/test_halfspace_edge_viscoelastic.py). A change of reference rung
restarts the estimate (the states differ there by the discretization).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from halfspace.continuation import land, trace
from halfspace.creep import CreepHistory, CreepState, CreepStep
from halfspace.edge_follow import EdgeFollower
from halfspace.edge_grid import FixedGrid, MovingGrid, aligned, contact_edge
from halfspace.equilibrium import Evaluation, FactorCache, StepProblem, newton
from halfspace.model import Model
from halfspace.output import KeptState
from halfspace.static import A_SWITCH
from halfspace.step_control import StepControl, StepStats
from halfspace.transfer import transfer
from vecontact.errors import NewtonFailure, NoRelaxedStart, SolverError
from vecontact.progress import report

__all__ = ["StepRecord", "ViscoelasticStepper"]

log = logging.getLogger(__name__)

#: what a drive that starts below the jump in needs
START_HIGHER = ("the drive starts inside the range of the surface force, below the jump in: "
                "start it higher (drive.start or the first path point)")
#: largest change of u (z0) over a step at the floor solved by the non-monotone
#: Newton (a larger one has jumped inside the step: it is taken by continuation),
#: as the largest change between two points of a continuation trace
FLOOR_DU = 0.5


def _lagrange(ts: list[float], us: list[np.ndarray], t: float) -> np.ndarray:
    out = np.zeros_like(us[0])
    for i, (ti, ui) in enumerate(zip(ts, us, strict=True)):
        weight = 1.0
        for j, tj in enumerate(ts):
            if j != i:
                weight *= (t - tj) / (ti - tj)
        out = out + weight * ui
    return out


def _predict(past: list[tuple[float, np.ndarray]], t: float):
    """Newton guess (quadratic extrapolation) and the linear extrapolation.

    The linear one measures the step error: ``|u - linear| = O(dt^2 u'')``
    tracks the curvature that the exponential integrator's linear-in-time
    ``q`` assumption misses. ``None`` when there is no history.
    """
    ts = [p[0] for p in past]
    us = [p[1] for p in past]
    if len(past) == 1:
        return us[0], None
    linear = _lagrange(ts[-2:], us[-2:], t)
    return (_lagrange(ts[-3:], us[-3:], t) if len(past) >= 3 else linear), linear


def _step_error(ev: Evaluation, linear: np.ndarray | None, model: Model, width: float) -> float:
    """Distance of the solution from the linear extrapolation on the step's
    grid ``model`` (0 without one). A solution on another scaling of that
    grid (a pinned step) is compared in the frame that follows the edge
    (:func:`halfspace.edge_grid.aligned`, frame ``width``), as the
    predictor's states are; on the step's own grid it is ``ev.u`` itself."""
    if linear is None:
        return 0.0
    return float(np.abs(aligned(ev, model, width, True) - linear).max())


@dataclass(frozen=True)
class StepRecord:
    """One accepted step (model units); once a newer one is recorded, its state is what
    the result keeps of it (:class:`halfspace.output.KeptState`)."""

    t: float
    ev: Evaluation | KeptState
    iterations: int
    residual: float
    dt: float
    jumped: bool = False


@dataclass(frozen=True)
class Trial:
    """A proposed step: from ``start`` (the state on the step's grid ``model``)
    over ``dt`` to ``t_new`` and the drive ``h0_new``; Newton's ``guess`` and
    the linear extrapolation that measures the error (model units)."""

    t_new: float
    dt: float
    h0_new: float
    rate: float  # |dh0/dt| on the segment
    model: Model
    start: CreepState
    guess: np.ndarray
    linear: np.ndarray | None
    near_fold: bool = False  # steps collapsed toward a fold (StepControl.near_fold)


@dataclass(frozen=True)
class Solved:
    """A trial solved: its creep step, the solution and Newton's info.

    ``jumped``: carried across a fold by continuation; ``continued``: a step
    at the floor that only continuation solved, with no fold on the way
    (the state is next to one).
    """

    step: CreepStep
    ev: Evaluation
    info: dict
    jumped: bool = False
    continued: bool = False
    pinned: bool = False  # solved by pinned solves (ViscoelasticStepper.solve_pinned)


@dataclass
class ViscoelasticStepper:
    """Adaptive exponential-integrator stepping along a drive.

    Parameters
    ----------
    model
        Nondimensional model (grid, operators, units).
    c0, ck, tauk
        Instantaneous compliance, Kelvin-Voigt amplitudes and times
        (model units). ``ck`` empty = elastic body.
    """

    model: Model
    c0: float
    ck: np.ndarray
    tauk: np.ndarray
    step_tol: float
    max_dh0: float
    newton_tol: float
    max_iter: int
    fixed_dh0: float | None = None
    grid: FixedGrid | MovingGrid | None = None  # None = the fixed grid of ``model``

    def __post_init__(self) -> None:
        if self.grid is None:
            self.grid = FixedGrid(self.model)
        #: the creep history of the material (:mod:`halfspace.creep`)
        self.history = CreepHistory(self.c0, self.ck, self.tauk)
        #: the grid of each step and the edge's recent history
        self.edge = EdgeFollower(self.grid, newton_tol=self.newton_tol, max_iter=self.max_iter)

    @property
    def c_inf(self) -> float:
        return self.history.c_inf

    def relaxed(self, h0: float) -> CreepState:
        """Fully relaxed equilibrium at h0 (static solution with c_inf).

        On a moving grid, re-solved on the grid the solution asks for until
        it stays put.
        """
        model, u = self.grid.model, None
        for _ in range(8):
            problem = StepProblem(model, self.c_inf, np.zeros(model.n))
            guess = np.zeros(model.n) if u is None else u
            try:
                ev, _ = newton(problem, guess, h0, tol=self.newton_tol, max_iter=self.max_iter)
            except NewtonFailure as exc:
                if self.edge.moving and u is None:
                    try:
                        ev = self.edge.relaxed_in_contact(h0, self.c_inf)
                    except NewtonFailure as exc2:
                        raise NoRelaxedStart(
                            f"no relaxed equilibrium at the start of the drive ({exc}; in "
                            f"contact: {exc2}); {START_HIGHER}", t=0.0, h0=h0 * self.model.z0) from None
                    return self.history.relaxed(ev)
                raise NoRelaxedStart(f"no relaxed equilibrium at the start of the drive ({exc}); "
                                     f"{START_HIGHER}", t=0.0, h0=h0 * self.model.z0) from None
            new = self.grid.model_for(ev)
            if new is model:
                break
            u, model = transfer(ev.u, model.r, new.r), new
        return self.history.relaxed(ev)

    def moved(self, state: CreepState, model: Model) -> CreepState:
        """The state on another grid (:meth:`halfspace.creep.CreepHistory.moved`)."""
        return self.history.moved(state, model)

    def solve_step(self, state: CreepState, dt: float, h0: float, guess: np.ndarray,
                   cache: FactorCache | None = None,
                   retry: bool = False) -> tuple[CreepStep, Evaluation, dict]:
        """One implicit step from ``state`` over ``dt`` to the drive ``h0``.

        Returns ``(step, ev, info)``: the creep step (its problem, history
        fixed, and the update), the converged state and the Newton info.
        Raises :class:`NewtonFailure` when Newton fails or lands on an
        unstable equilibrium. The slope of the force against h0 at fixed
        history is :func:`halfspace.equilibrium.force_slope` of
        ``(step.problem, ev)`` (pass ``cache.lu`` to reuse the step's factor).
        ``retry``: the non-monotone retry of :func:`halfspace.equilibrium.newton`.
        """
        step = self.history.step(state, dt)
        ev, info = newton(step.problem, guess, h0, tol=self.newton_tol, max_iter=self.max_iter,
                          cache=cache, retry=retry)
        if info["det_sign"] < 0:
            raise NewtonFailure("converged to an unstable equilibrium")
        return step, ev, info

    def solve_pinned(self, state: CreepState, dt: float, h0: float, guess: Evaluation,
                     a0: float, known: tuple[Evaluation, ...] = ()
                     ) -> tuple[CreepStep, Evaluation, dict]:
        """One step to the drive ``h0`` in contact on the edge grid, by pinned
        solves (:meth:`halfspace.edge_follow.EdgeFollower.pinned`) from the
        contact radius ``a0`` (ell), where Newton at fixed h0 fails on a large
        soft contact. The creep step is that of the grid the step lands on
        (the state moved there and the step solved again). Returns
        ``(step, ev, info)`` as :meth:`solve_step`.
        """
        step = self.history.step(state, dt)
        ev, info = self.edge.pinned(step.problem, guess, h0, a0, known)
        if ev.model is not state.ev.model:
            state = self.moved(state, ev.model)
            step = self.history.step(state, dt)
            ev, info = self.edge.pinned(step.problem, ev, h0, contact_edge(ev), (ev,))
        return step, ev, info

    def _jump(self, state: CreepState, dt: float, h0_next: float, pinning: bool = False):
        """Carry the state across a fold of the step problem by continuation.

        Returns ``(step, ev, info, crossed)``. ``crossed`` is False when the
        traced curve reaches ``h0_next`` without passing a fold: a step that
        fixed-h0 Newton failed only because the Jacobian is nearly singular
        close to a fold (not a jump: the extrapolation and the step size
        carry on). ``pinning``: the last steps needed pinned solves (a large
        soft contact, :meth:`solve_pinned`); pulled, it is carried by them
        or, past its fold, it jumps out to the state out of contact at
        ``h0_next`` (:meth:`halfspace.edge_follow.EdgeFollower.detached`).
        """
        pulled = self.edge.moving and h0_next > state.ev.h0 and contact_edge(state.ev) > 0
        if pinning and pulled:
            try:
                return (*self.solve_pinned(state, dt, h0_next, state.ev, contact_edge(state.ev),
                                           (state.ev,)), False)
            except NewtonFailure:
                return (*self._jump_out(state, dt, h0_next), True)
        try:
            return self._trace_across(state, dt, h0_next)
        except NewtonFailure:
            if not pulled:
                raise
            return (*self._jump_out(state, dt, h0_next), True)

    def _jump_out(self, state: CreepState, dt: float,
                  h0_next: float) -> tuple[CreepStep, Evaluation, dict]:
        """The jump out of a contact on the edge grid past its fold: the step
        to the state out of contact at ``h0_next``
        (:meth:`halfspace.edge_follow.EdgeFollower.detached`)."""
        step = self.history.step(state, dt)
        ev, info = self.edge.detached(step.problem, h0_next)
        if ev.model is not state.ev.model:
            state = self.moved(state, ev.model)
            step, ev, info = self.solve_step(state, dt, h0_next, ev.u)
        return step, ev, info

    def _trace_across(self, state: CreepState, dt: float, h0_next: float):
        """:meth:`_jump` by continuation in h0 (the contact spread, on the
        edge grid, in the contact radius)."""
        step = self.history.step(state, dt)
        problem = step.problem
        # for dt -> 0 the current state solves the step problem at its own h0
        # (u_hist - c_eff q -> u): start there, even if it sits on the fold
        start = problem.evaluate(state.ev.u, state.ev.h0)
        sense = 1.0 if h0_next > state.ev.h0 else -1.0

        def passed(point) -> bool:
            return point.stable and (point.h0 - h0_next) * sense >= 0

        moving = self.grid if self.edge.moving else None
        pushing = moving is not None and sense < 0
        into_contact = pushing and contact_edge(state.ev) == 0

        def passed_or_contact(point) -> bool:
            return passed(point) or contact_edge(point.ev) >= A_SWITCH * moving.min_scale

        crossed = True
        if pushing and not into_contact:
            # in contact and pushing in: the contact spreads (a step too long
            # for Newton right after a jump in, with fixed drive steps)
            try:
                ev, info = self.edge.spread(problem, start, passed, h0_next)
            except NewtonFailure:
                pushing = False
        if not pushing or into_contact:
            points = trace(problem, start, sense, passed_or_contact if into_contact else passed,
                           ds=0.02, ds_max=0.5, dh0_max=abs(h0_next - state.ev.h0) + 0.5,
                           du_max=0.5, tol=self.newton_tol, grid=moving)
            if into_contact and not passed(points[-1]):
                ev, info = self.edge.spread(problem, points[-1].ev, passed, h0_next)
            else:
                ev, info = land(problem, points, len(points) - 1, h0_next, tol=self.newton_tol,
                                max_iter=self.max_iter)
            crossed = into_contact or not all(point.stable for point in points)
        if ev.model is not state.ev.model:
            # landed on another grid: the step again from the transferred state
            if info.get("pinned"):
                step, ev, info = self.solve_pinned(state, dt, h0_next, ev, contact_edge(ev))
            else:
                state = self.moved(state, ev.model)
                step, ev, info = self.solve_step(state, dt, h0_next, ev.u)
        return step, ev, info, crossed

    def run(
        self,
        h0_of_t: Callable[[float], float],
        rate_of_t: Callable[[float], float],
        breaks: np.ndarray,
        corners: np.ndarray,
        h0_start: float,
        *,
        progress: Callable[[float], None] | None = None,
        to_si_time: float = 1.0,
        to_si_length: float = 1.0,
        on_step: Callable[[StepRecord], None] | None = None,
        stop: Callable[[float, Evaluation, bool], bool] | None = None,
        profile_at: Callable[[float], bool] | None = None,
    ) -> tuple[list[StepRecord], StepStats]:
        """Step from the relaxed state at ``h0_start`` through all ``breaks``.

        ``breaks`` are increasing times that steps must land on (drive
        corners and profile instants); the last one ends the run, unless
        ``stop(t, ev, jumped)`` is true after an accepted step (a retract
        until separated: :func:`halfspace.separation.stop_rule`). At the
        ``corners`` h0(t) has a kink, so the extrapolation restarts there.
        ``rate_of_t(t)`` is dh0/dt on the segment starting at t;
        ``on_step`` is called with each accepted step as it is taken.
        Returns the accepted steps and the counters of this run: the newest
        with its evaluation, the others as what the result keeps of them
        (:class:`halfspace.output.KeptState`), with their deformation where
        ``profile_at(t)`` is true (the result's profile instants; None: at
        every step).
        """
        walk = _Walk(self, h0_of_t, rate_of_t, breaks, corners, self.relaxed(h0_start),
                     (to_si_time, to_si_length), profile_at)
        while not walk.done:
            trial = walk.propose()
            solved = walk.solve(trial)
            if solved is None:  # no solution: a shorter step
                continue
            error = walk.judge(trial, solved)
            if error is None:  # rejected: the edge left the band, or the error is too large
                continue
            record = walk.record(trial, solved, *error)
            if on_step is not None:
                on_step(record)
            if progress is not None:
                t_end = walk.t_end
                report(progress, walk.state.t / t_end, contact=self.edge.in_contact(walk.state.ev),
                       corners=corners / t_end if len(walk.records) == 2 else None)
            if stop is not None and stop(record.t, record.ev, record.jumped):
                break
        return walk.records, walk.finish()


class _Walk:
    """One run of :class:`ViscoelasticStepper` along a drive: the state and
    the bookkeeping between the steps (step control, the past states of the
    predictor, the counters)."""

    def __init__(self, stepper: ViscoelasticStepper, h0_of_t, rate_of_t, breaks: np.ndarray,
                 corners: np.ndarray, state: CreepState, si: tuple[float, float],
                 profile_at: Callable[[float], bool] | None = None) -> None:
        self.stepper, self.h0_of_t, self.rate_of_t = stepper, h0_of_t, rate_of_t
        self.profile_at = profile_at
        self.breaks, self.corners = breaks, corners
        self.si = si  # (time, length) units to SI, for error messages
        self.stats, self.cache = StepStats(), FactorCache()
        self.state = state
        self.records = [StepRecord(0.0, state.ev, 0, 0.0, 0.0)]
        self.t_end = float(breaks[-1])
        self.control = StepControl.start(stepper.max_dh0, stepper.fixed_dh0,
                                         abs(rate_of_t(0.0)), self.t_end)
        self.past: list[tuple[float, Evaluation]] = []  # (t, state) since the last corner
        self.stay = False  # retry this step on the current grid
        self.pinning = False  # solve steps by pinned solves first (the last one needed them)
        self.k_break = 0
        stepper.edge.reset()

    @property
    def done(self) -> bool:
        return not self.state.t < self.t_end * (1 - 1e-14)

    def propose(self) -> Trial:
        """The next step: its size (step control), grid, start and guess."""
        state = self.state
        while self.breaks[self.k_break] <= state.t * (1 + 1e-14):
            self.k_break += 1
        rate = abs(self.rate_of_t(state.t))
        dt = self.control.propose(rate, state.t, float(self.breaks[self.k_break]))
        t_new = state.t + dt
        h0_new = float(self.h0_of_t(t_new))
        edge = self.stepper.edge
        # folds are taken by continuation on the edge grid in contact, where
        # the error estimate of steps collapsing toward them is grid noise
        near_fold = self.control.near_fold(rate, edge.moving and contact_edge(state.ev) > 0)
        # a step that failed on a moved grid is retried on the state's own:
        # close to a fold the transfer's error lies along the soft mode (a
        # residual of 7e-3 against the smallest singular value 1.4e-2 at mu
        # 59); a step next to one stays there too (the continuation's trace
        # moves its points onto grids at their edges)
        model = (state.ev.model if self.stay or near_fold
                 else edge.model_for_step(state.ev, t_new))
        start = self.stepper.moved(state, model)
        guess, linear = self._prediction(start, model, t_new, h0_new)
        return Trial(t_new, dt, h0_new, rate, model, start, guess, linear, near_fold)

    def _prediction(self, start: CreepState, model: Model, t_new: float,
                    h0_new: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Newton guess and linear extrapolation (see :func:`_predict`) at ``t_new``.

        The step starts from ``start``, the current state moved onto the
        step's grid ``model`` (lab frame: material fields at the same r);
        the predictor compares the states each on its own grid, in the frame
        that follows the measured edge (:func:`halfspace.edge_grid.aligned`).
        The moved deformation instead when the extrapolation would close the gap.
        """
        state = self.state
        recent = self.past + [(state.t, state.ev)]
        width, follow = self.stepper.edge.frame_width(model), contact_edge(state.ev) > 0
        guess, linear = _predict([(t, aligned(e, model, width, follow)) for t, e in recent],
                                 t_new)
        if np.any(h0_new + model.undeformed_all[:model.n] - guess < 0.5 * start.ev.gap):
            guess = start.ev.u  # extrapolation would close the gap: start from here
        return guess, linear

    def solve(self, trial: Trial) -> Solved | None:
        """The implicit step, or the jump across a fold when it has no solution.

        None after a failed solve that shrank the step (retry; on the
        state's own grid if this one had moved).
        """
        stepper, stats, start = self.stepper, self.stats, trial.start
        if trial.near_fold:
            # next to a fold: by continuation, which crosses the fold when the
            # step passes it (a jump) and lands past it otherwise (a continued
            # step), instead of Newton at fixed h0 on a nearly singular matrix
            try:
                solved = self._continue(trial)
            except NewtonFailure:
                stats.n_failed_newton += 1
                self.control.no_fold(trial.rate)
            else:
                self.stay = False
                return solved
        tried_pinned = self.pinning
        if self.pinning:
            # the last step needed pinned solves: this one will too
            try:
                solved = self._pinned(trial)
            except NewtonFailure:
                self.pinning = False
            else:
                self.stay = False
                return solved
        try:
            solved = Solved(*stepper.solve_step(start, trial.dt, trial.h0_new, trial.guess,
                                                self.cache))
        except NewtonFailure as exc:
            stats.n_failed_newton += 1
            if stepper.edge.moving and contact_edge(start.ev) > 0 and not tried_pinned:
                # a large soft contact: its edge is a near-null mode of Newton
                # at fixed h0, not of the pinned solves
                try:
                    solved = self._pinned(trial)
                except NewtonFailure:
                    pass
                else:
                    self.stay = False
                    return solved
            moved = start is not self.state
            if self.control.after_failure(trial.rate) or moved:
                # smaller; at the floor, on the state's own grid first
                stats.n_rejected += 1
                self.stay = moved
                return None
            try:
                solved = self._at_floor(trial)
            except NewtonFailure as exc2:
                raise SolverError(
                    f"the step problem has no stable solution ({exc}); crossing by "
                    f"continuation failed too ({exc2})",
                    t=start.t * self.si[0], h0=start.ev.h0 * self.si[1],
                ) from None
        self.stay = False
        return solved

    def _at_floor(self, trial: Trial) -> Solved:
        """A step at the floor that Newton failed: the non-monotone Newton,
        kept when its solution lies within ``FLOOR_DU`` of the start (no
        jump hidden in the step), else continuation.

        Next to a fold the monotone line search crawls (|F| stuck at 1e-3
        after 60 iterations at mu 59) where full Newton steps converge to
        round-off in 7 iterations; a step at the floor moves h0 by 1e-6 z0,
        so a fold it converged across is located to that.
        """
        start = trial.start
        try:
            step, ev, info = self.stepper.solve_step(start, trial.dt, trial.h0_new, trial.guess,
                                                     self.cache, retry=True)
        except NewtonFailure:
            pass
        else:
            if np.abs(ev.u - start.ev.u).max() <= FLOOR_DU:
                return Solved(step, ev, info)
        return self._continue(trial)

    def _pinned(self, trial: Trial) -> Solved:
        """The step by pinned solves from the contact radius the step predicts."""
        stepper, start = self.stepper, trial.start
        guess = stepper.history.step(start, trial.dt).problem.evaluate(trial.guess, trial.h0_new)
        known = tuple(ev for _, ev in reversed(self.past + [(self.state.t, self.state.ev)]))
        step, ev, info = stepper.solve_pinned(start, trial.dt, trial.h0_new, guess,
                                              trial.model.band_centre, known)
        self.cache.lu = None
        self.stats.n_pinned_steps += 1
        return Solved(step, ev, info, pinned=True)

    def _continue(self, trial: Trial) -> Solved:
        """The step by continuation in h0 (:meth:`ViscoelasticStepper._jump`)."""
        step, ev, info, crossed = self.stepper._jump(trial.start, trial.dt, trial.h0_new,
                                                     self.pinning)
        self.cache.lu = None
        if crossed:
            self.stats.n_continuation_jumps += 1
        else:
            self.stats.n_continued_steps += 1
        return Solved(step, ev, info, jumped=crossed, continued=not crossed)

    def judge(self, trial: Trial, solved: Solved) -> tuple[float, float] | None:
        """The step's error and its target, or None when the step is rejected.

        Rejected when its edge left the band (redone on a grid at the new
        edge) or when the error exceeds what step control allows.
        """
        stats, ev, model = self.stats, solved.ev, trial.model
        # a continued step's trace has put its grid at its edge already, as a
        # pinned step has
        if self.stepper.edge.missed(ev, model, trial.t_new,
                                    solved.jumped or solved.continued or solved.pinned):
            stats.n_rejected += 1
            stats.n_edge_misses += 1
            return None
        stats.n_newton += solved.info["iterations"]
        # step_tol relative to the deformation while it is below z0 (precontact
        # bulges), at least 1 % of it
        tol = self.stepper.step_tol * min(1.0, max(0.01, float(np.abs(ev.u).max())))
        linear = trial.linear
        # a pinned step lands on its own scaling of the step's rung: compared
        # in the frame that follows the edge (_step_error)
        regridded = ev.model is not model and not (
            solved.pinned and ev.model.operator_family is model.operator_family)
        if (solved.jumped or solved.continued or regridded
                or model.operator_family is not self.state.ev.model.operator_family):
            # a jump restarts the extrapolation (and may change grid); so
            # does a new rung of reference operators: the states differ
            # there by the change of discretization, which no step reduces;
            # and next to a fold the extrapolation error is the fold's
            # square-root singularity, which no step reduces either
            linear = None
        err = _step_error(ev, linear, model, self.stepper.edge.frame_width(model))
        if linear is not None and self.control.too_large(err, tol, trial.rate):
            stats.n_rejected += 1
            self.control.reject(err, tol)
            return None
        return err, tol

    def record(self, trial: Trial, solved: Solved, err: float, tol: float) -> StepRecord:
        """Accept the step: record it, advance the history, set the next step size."""
        ev, t_new = solved.ev, trial.t_new
        record = StepRecord(t_new, ev, solved.info["iterations"], solved.info["residual"],
                            trial.dt, solved.jumped)
        # the records before the newest keep what the result needs (KeptState): the walk
        # reads only the newest, its predictor and edge follower keep their own
        previous = self.records[-1]
        fields = self.profile_at is None or self.profile_at(previous.t)
        self.records[-1] = dataclasses.replace(previous, ev=KeptState(previous.ev, fields=fields))
        self.records.append(record)
        restart = solved.jumped or bool(np.any(np.abs(self.corners - t_new) <= 1e-12 * self.t_end))
        self.past = ([] if restart or solved.continued
                     else (self.past + [(self.state.t, self.state.ev)])[-2:])
        self.stepper.edge.accepted(t_new, ev, restart)
        self.stats.n_grid_moves += trial.start is not self.state
        self.state = solved.step.advance(ev, t_new)
        self.pinning = solved.pinned or bool(solved.info.get("pinned"))
        # next to a fold the steps double (err = 0) until one crosses it
        # and jumps: the error estimate would hold them at the floor,
        # crawling up to the fold in steps of MIN_DH0 (1e-6 z0)
        self.control.accept(err, tol, restart, trial.rate)
        return record

    def finish(self) -> StepStats:
        """The counters of the run."""
        self.stats.n_factorizations = self.cache.n_factorizations
        return self.stats
