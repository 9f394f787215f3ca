r"""Cantilever and load control: the step problem under a force constraint.

Every step of :mod:`halfspace.viscoelastic` solves the step problem
``R(u; h0) = 0`` (:class:`~halfspace.equilibrium.StepProblem`) at a
prescribed h0. An instrument prescribes something else (model units of
:mod:`halfspace.model`):

- a cantilever of stiffness k whose base is driven to Z(t):
  ``g(h0) = k (h0 - Z) - F(h0) = 0`` (h0 = Z + F/k);
- load control, the force P(t): ``g(h0) = P - F(h0) = 0`` (k = 0; a
  cantilever under load control is the same constant force, its base
  only follows as Z = h0 - F/k).

So each step wraps the fixed-h0 step solve in a scalar Newton on h0,
``h0 <- h0 - g / g'`` with ``g' = k - dF/dh0``, where the total
derivative ``dF/dh0`` comes from one back-substitution with the step
Jacobian: ``du/dh0 = -J^-1 dR/dh0`` (the Schur complement of the bordered
system ``[[J, dR/dh0], [-dF/du, k - dF/dh0]]``). The coupled state is
stable when J is (det J > 0 at fixed h0) and ``g' > 0`` (the spring is
stiffer than the force gradient; under load control, dF/dh0 < 0). At a
fold ``g' = 0`` (dF/dh0 = k) the probe jumps at the same Z: the fixed-h0
curve of the step problem (history frozen) is traced by continuation
from the last stable state in the direction of the jump (h0 down on
approach, up on retraction) until g changes sign on a stable point, and
the constrained Newton lands there. Under load control the fold is the
pull-off: the jump out is recorded and the run ends.

``drive.kind = "static"`` with a cantilever is the same stepping with the
relaxed compliance and no history (a quasi-static sequence of stable
states and the jumps between them).

The stepper is its own loop (not
:meth:`halfspace.viscoelastic.ViscoelasticStepper.run`) because its
control variable is Z or P rather than h0; it shares the creep history
(:class:`halfspace.creep.CreepHistory`: the step problem and the
Kelvin-Voigt update) and the Newton and continuation, and the step error
is measured the same way (distance of u from its linear extrapolation).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from halfspace.continuation import trace
from halfspace.creep import CreepHistory, CreepState
from halfspace.equilibrium import (
    Evaluation,
    FactorCache,
    StepProblem,
    force_slope_along,
    lu_solve,
    newton,
)
from halfspace.grids import build_model, grid_case
from halfspace.model import Model
from halfspace.output import result_from_states
from halfspace.separation import stop_rule
from halfspace.static import DMT_FORCE
from vecontact.case import Case
from vecontact.errors import NewtonFailure, SolverError
from vecontact.observables import no_stable_lever_start, retract_cap_reached
from vecontact.result import Jump, Result

__all__ = ["ConstraintFold", "solve_constrained", "solve_step"]

#: outer (h0) Newton iterations per step
MAX_OUTER = 30
#: a step shorter than this share of the drive that still fails is a fold
FOLD_DT = 1e-9
#: a vanishing step (or the state found at the same base after a failed one) is a jump when
#: h0 moves by more than the step cap or the deformation by more than this (z0); a smaller
#: change is a step next to a fold (measured at a soft lever's pull-off: h0 0.024 z0 and a
#: force change of 3e-6, which was recorded as a jump out of its own)
JUMP_MIN_DU = 0.5


class ConstraintFold(NewtonFailure):
    """The constrained state has lost stability (g' <= 0): a jump."""


@dataclass(frozen=True)
class Target:
    """``g(h0) = k (h0 - Z) + P - F(h0)`` (model units)."""

    k: float
    base: float
    load: float

    def g(self, ev: Evaluation) -> float:
        return self.k * (ev.h0 - self.base) + self.load - ev.force


def solve_step(problem: StepProblem, u: np.ndarray, h0: float, target: Target, *, tol: float,
               max_iter: int, cache: FactorCache) -> tuple[Evaluation, dict]:
    """The step problem with ``target.g = 0`` from the guess (u, h0).

    Returns the evaluation and info (``iterations``: inner Newton
    iterations, ``outer``, ``residual``, ``slope`` = g').

    Raises
    ------
    NewtonFailure
        The fixed-h0 problem failed or is unstable; :class:`ConstraintFold`
        when g' <= 0 at a converged state.
    """
    iterations = 0
    for outer in range(1, MAX_OUTER + 1):
        ev, info = newton(problem, u, h0, tol=tol, max_iter=max_iter, cache=cache)
        iterations += info["iterations"]
        if info["det_sign"] < 0:
            raise NewtonFailure("unstable at fixed h0")
        J, dR_dh0 = problem.jacobian(ev)
        du_dh0 = -lu_solve(cache.factor(J), dR_dh0)
        slope = target.k - force_slope_along(problem.model, ev, du_dh0)
        if slope <= 0:
            raise ConstraintFold(f"g' = {slope:.3g} <= 0 at h0 = {ev.h0:.6g} z0")
        dh = -target.g(ev) / slope
        if abs(dh) < tol:
            return ev, {"iterations": iterations, "outer": outer, "residual": info["residual"],
                        "slope": slope}
        # approach: never close more than half the smallest gap; separate freely
        gmin = float(ev.gap.min())
        dh = max(dh, -0.5 * gmin) if dh < 0 else min(dh, max(4.0 * gmin, 1.0 + abs(h0)))
        u, h0 = ev.u + du_dh0 * dh, h0 + dh
        if np.any(h0 + problem.model.geometry() - u <= 0):
            u = ev.u
    raise NewtonFailure(f"constraint Newton: no convergence in {MAX_OUTER} iterations")


class ConstrainedStepper:
    """Adaptive stepping of a cantilever or load drive (module docstring)."""

    def __init__(self, case: Case, model: Model):
        self.case, self.model = case, model
        num, mat, z0 = case.numerics, case.material, model.z0
        self.static = case.drive.is_static
        self.load = case.drive.is_load
        E = mat.E_inf if self.static else mat.E_0
        self.history = CreepHistory(
            c0=model.compliance(E),
            ck=np.zeros(0) if self.static else model.compliance_unit * mat.creep_amplitudes,
            tauk=np.zeros(0) if self.static else mat.taus / model.time_unit)
        self.step_tol, self.max_dh0 = num.step_tol / z0, num.max_drive_step / z0
        self.newton_tol, self.max_iter = num.newton_tol, num.max_iterations
        lever = case.cantilever
        self.k = 0.0 if (lever is None or self.load) else lever.spring_constant * z0 / model.force_unit
        # time axis: model time units, or for a static drive travel in z0
        self.time_unit = z0 if self.static else model.time_unit
        self.drive = case.drive.curve(self.time_unit, model.force_unit if self.load else z0)
        self.tk, self.vk = self.drive.t, self.drive.value
        self.cache = FactorCache()
        self.stats = {"n_rejected": 0, "n_newton": 0, "n_outer": 0, "n_jumps": 0}

    def target(self, t: float) -> Target:
        value = float(self.drive.at(t))
        return Target(0.0, 0.0, value) if self.load else Target(self.k, value, 0.0)

    def _solve(self, problem, u, h0, t):
        ev, info = solve_step(problem, u, h0, self.target(t), tol=self.newton_tol,
                              max_iter=self.max_iter, cache=self.cache)
        self.stats["n_newton"] += info["iterations"]
        self.stats["n_outer"] += info["outer"]
        return ev, info

    def start(self) -> CreepState:
        """First state: relaxed at the first base position, or (load) a
        contact made at t = 0 at the first load with an unstressed history."""
        m, history = self.model, self.history
        n = m.n
        if not self.load:
            problem = StepProblem(m, history.c_inf, np.zeros(n))
            try:
                ev, _ = self._solve(problem, np.zeros(n), float(self.vk[0]), 0.0)
            except NewtonFailure as exc:
                raise no_stable_lever_start(self.case, "halfspace", float(self.vk[0]) * m.z0,
                                            str(exc)) from None
            return history.relaxed(ev)
        # the contact made at t = 0 (dt -> 0 from an unstressed history: the
        # instantaneous compliance): trace the fixed-h0 curve in from 5 z0 past the
        # jump in, to the first state that is stable and carries the first load with
        # the force rising as h0 falls (stable under load control)
        problem = StepProblem(m, history.c0, np.zeros(n))
        load = float(self.vk[0])
        try:
            far, _ = newton(problem, np.zeros(n), 5.0, tol=self.newton_tol,
                            max_iter=self.max_iter)
            previous = [far.force]

            def holds(point) -> bool:
                rising = point.ev.force > previous[0]
                previous[0] = point.ev.force
                return point.stable and rising and point.ev.force >= load

            points = trace(problem, far, -1.0, holds, ds=0.05, ds_max=self.max_dh0 * 4,
                           dh0_max=self.max_dh0, du_max=0.2, dforce_max=0.02 * DMT_FORCE,
                           force_scale=DMT_FORCE, tol=self.newton_tol)
            ev, _ = self._solve(problem, points[-1].ev.u, points[-1].h0, 0.0)
        except NewtonFailure as exc:
            raise SolverError(f"halfspace: no stable contact at the first load ({exc}); a "
                              "tension beyond the pull-off cannot start a load drive",
                              t=0.0) from None
        return history.unstressed(ev)

    def _jump(self, state: CreepState, dt: float, t_new: float):
        """Carry the probe across a fold of g at frozen history (module docstring)."""
        step = self.history.step(state, dt)
        problem = step.problem
        target = self.target(t_new)
        start = problem.evaluate(state.ev.u, state.ev.h0)
        sense = -1.0 if target.base < self.target(state.t).base else 1.0
        g0 = np.sign(target.g(start))
        far = abs(target.base - state.ev.h0)

        def crossed(point) -> bool:
            return point.stable and np.sign(target.g(point.ev)) != g0

        points = trace(problem, start, sense, crossed, ds=0.02, ds_max=0.25 * far + 1.0,
                       dh0_max=far + 2.0, du_max=0.5, tol=self.newton_tol)
        a, b = points[-2].ev, points[-1].ev
        ga, gb = target.g(a), target.g(b)
        w = ga / (ga - gb) if ga != gb else 1.0
        ev, info = self._solve(problem, a.u + w * (b.u - a.u), a.h0 + w * (b.h0 - a.h0), t_new)
        self.stats["n_jumps"] += 1
        return step, ev, info

    def run(self, progress=None) -> tuple[list, list[tuple[int, Jump]], bool]:
        """Step through the drive; return records, jumps and whether it broke off.

        A retract until separated ends at the first separated state past
        ``drive.start`` (:func:`halfspace.separation.stop_rule`), and fails
        at the cap in contact.
        """
        z0 = self.model.z0
        stop = stop_rule(self.case, self.time_unit)
        state = self.start()
        records = [(state.t, state.ev, 0)]
        t_end = float(self.tk[-1])
        corners = self.tk[1:]
        dt = t_end * 1e-3
        past: list[tuple[float, np.ndarray, float]] = []  # (t, u, h0) since the last corner
        jumps: list[tuple[int, Jump]] = []
        while state.t < t_end * (1 - 1e-14):
            t_corner = float(corners[np.searchsorted(corners, state.t * (1 + 1e-14), side="right")])
            if t_corner - state.t < 1.2 * dt:
                dt = t_corner - state.t
            t_new = state.t + dt
            u_guess, h_guess, linear = self._predict(past, state, t_new)
            step = self.history.step(state, dt)
            jumped = False
            try:
                ev, info = self._solve(step.problem, u_guess, h_guess, t_new)
            except NewtonFailure as exc:
                try:  # the guess may be off: from the current state
                    ev, info = self._solve(step.problem, state.ev.u, state.ev.h0, t_new)
                except NewtonFailure:
                    if dt > FOLD_DT * t_end:
                        dt *= 0.25
                        self.stats["n_rejected"] += 1
                        continue
                    if self.load:  # pull-off: the contact cannot hold the load
                        jumps.append((len(records) - 1, self._jump_record(state, state, "out")))
                        return records, jumps, True
                    try:
                        step, ev, info = self._jump(state, dt, t_new)
                    except NewtonFailure as exc2:
                        raise SolverError(
                            f"halfspace: the probe lost stability ({exc}) and no stable state "
                            f"was found at the same base position ({exc2})",
                            t=state.t * self.time_unit, h0=state.ev.h0 * z0) from None
                    jumped = True
            tol = self.step_tol * min(1.0, max(0.01, float(np.abs(ev.u).max())))
            err = float(np.abs(ev.u - linear).max()) if linear is not None else 0.0
            moved = abs(ev.h0 - state.ev.h0)
            # far from contact the error estimate alone controls the step (the base of
            # a soft cantilever travels microns there): the cap grows with the gap
            cap = max(self.max_dh0, 0.05 * float(state.ev.gap.min()))
            if not jumped and (err > 4 * tol or moved > cap):
                if dt > FOLD_DT * t_end:
                    self.stats["n_rejected"] += 1
                    dt *= max(0.2, min(0.9 * math.sqrt(tol / err) if err > 0 else 1.0,
                                       0.9 * cap / max(moved, 1e-300)))
                    continue
                # a large change in a vanishing step: the globalized Newton has
                # crossed the fold by itself (a stiff spring: h0 stays, u jumps)
                jumped = True
            if jumped and moved <= cap and float(np.abs(ev.u - state.ev.u).max()) <= JUMP_MIN_DU:
                jumped = False  # a vanishing step next to a fold, not across it
            new = step.advance(ev, t_new)
            records.append((t_new, ev, info["iterations"]))
            kind = None
            if jumped:
                kind = "in" if ev.gap[0] < state.ev.gap[0] else "out"
                jumps.append((len(records) - 1, self._jump_record(state, new, kind)))
            if stop is not None and stop(t_new, ev, kind == "out"):
                return records, jumps, False
            restart = jumped or bool(np.any(np.abs(corners - t_new) <= 1e-12 * t_end))
            past = [] if restart else (past + [(state.t, state.ev.u, state.ev.h0)])[-2:]
            state = new
            if progress is not None:
                progress(state.t / t_end)
            grow = 2.0 if err == 0.0 else min(2.0, max(0.3, 0.9 * math.sqrt(tol / err)))
            if moved > 0:
                grow = min(grow, max(0.3, cap / moved))
            dt *= 0.5 if restart else grow
        if stop is not None:
            raise retract_cap_reached(self.case, "halfspace", t=state.t * self.time_unit, h0=state.ev.h0 * z0)
        return records, jumps, False

    @staticmethod
    def _predict(past, state, t):
        """Guess (u, h0) and the linear extrapolation of u (the error measure)."""
        if not past:
            return state.ev.u, state.ev.h0, None
        t1, u1, h1 = past[-1]
        w = (t - state.t) / (state.t - t1)
        u_lin = state.ev.u + w * (state.ev.u - u1)
        return u_lin, state.ev.h0 + w * (state.ev.h0 - h1), u_lin

    def _jump_record(self, before: CreepState, after: CreepState, kind: str) -> Jump:
        m, z0 = self.model, self.model.z0
        lever = self.case.cantilever
        f = m.force_unit
        base = None if lever is None else float(lever.base(before.ev.h0 * z0, before.ev.force * f))
        return Jump(kind=kind, t=after.t * self.time_unit, h0=float(before.ev.h0 * z0),
                    h0_end=float(after.ev.h0 * z0), force_before=before.ev.force * f,
                    force_after=after.ev.force * f, h_center_before=before.ev.gap[0] * z0,
                    h_center_after=after.ev.gap[0] * z0, base=base)


def solve_constrained(case: Case, *, progress=None) -> Result:
    """Solve a cantilever or load-controlled case (module docstring)."""
    started = time.perf_counter()
    model = build_model(grid_case(case))
    stepper = ConstrainedStepper(case, model)
    records, jumps, broke = stepper.run(progress)
    t = np.array([r[0] for r in records]) * stepper.time_unit
    states = [r[1] for r in records]
    h0 = np.array([s.h0 for s in states]) * model.z0
    spacing = case.numerics.profile_spacing
    level = np.floor(h0 / spacing)
    profile_mask = np.r_[True, level[1:] != level[:-1]]
    profile_mask[-1] = True
    branch = case.drive.branches(t)  # static: t is the pseudo-time, m of base travel
    if progress:
        progress(1.0)
    diagnostics = {"iterations": np.array([r[2] for r in records]), **stepper.stats,
                   "broke_off": broke}
    result = result_from_states(
        model, "static" if case.drive.is_static else "newton", t, states, branch,
        profile_mask=profile_mask, jumps=tuple(j for _, j in jumps), diagnostics=diagnostics,
        wall_time=time.perf_counter() - started,
        settings={"control": "load" if case.drive.is_load else "cantilever",
                  "step_tol_m": case.numerics.step_tol,
                  "max_drive_step_m": case.numerics.max_drive_step})
    return dataclasses.replace(result, case=case)
