"""The default method, ``newton``: Newton solves of the step problem along the drive.

- ``drive.kind = "static"``: the quasi-static path by continuation
  (:mod:`halfspace.static`) with the relaxed modulus E_inf (or E of an
  elastic body);
- a time drive: implicit exponential-integrator stepping with damped
  Newton and continuation through jumps (:mod:`halfspace.viscoelastic`);
- a cantilever or a load drive: the same step problem under the force
  constraint (:mod:`halfspace.constraint`).

On the grid of :func:`halfspace.grids.build_grid` (fixed or
edge-following); results through :mod:`halfspace.output`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from halfspace.constraint import solve_constrained
from halfspace.edge_grid import FixedGrid, MovingGrid
from halfspace.equilibrium import StepProblem
from halfspace.grids import build_grid
from halfspace.output import grid_settings, profile_times, result_from_states
from halfspace.separation import stop_rule
from halfspace.static import NoFreeStart, StaticPath, static_path, with_levels
from halfspace.viscoelastic import ViscoelasticStepper
from vecontact.case import Case
from vecontact.drive import APPROACH, RETRACT, levels_between, on_level
from vecontact.observables import retract_cap_reached
from vecontact.result import Jump, Result

__all__ = ["STATIC_TOL_FACTOR", "STATIC_TOP_FACTOR", "solve_newton", "solve_static", "solve_viscoelastic"]


def solve_newton(case: Case, *, progress: Callable[[float], None] | None = None) -> Result:
    """Run ``case`` with the ``newton`` method (module docstring)."""
    started = time.perf_counter()
    if case.is_constrained:
        return solve_constrained(case, progress=progress)
    grid = build_grid(case)
    if case.drive.is_static:
        return solve_static(case, grid, started, progress)
    return solve_viscoelastic(case, grid, started, progress)


#: static curves on the edge grid solve their equilibria to this fraction of
#: ``newton_tol`` (fixed grids, at mu <~ 3, keep it and their curves): the
#: force sums the interaction stiffness (dp/dh ~ 10 in the contact) times the
#: gap error over the whole contact, so the pull-off error of a solve is far
#: larger than its deformation error; measured at mu = 59 (E = 1e7): 1.8e-5 of
#: the pull-off at 1e-5 z0, unchanged to 1e-8 from 1e-6 z0 down to 1e-9 z0
STATIC_TOL_FACTOR = 0.1


#: a static curve whose body is in contact at ``drive.start`` already is traced
#: from this many times the JKR separation estimate (out of contact there:
#: the jump in lies below the jump out) and cut at ``start``
STATIC_TOP_FACTOR = 1.5


def _trace_static(case: Case, grid: FixedGrid | MovingGrid, progress) -> StaticPath:
    """The static path of ``case``: traced from ``start``, or from above it.

    From ``start + cap`` when the retract goes on until separated; from
    above ``start`` too when the body is in contact there already (a soft
    one: no stable state out of contact to start the trace from). The
    approach then begins, and a ``to_start`` retract ends, at ``start``.
    """
    num, drive = case.numerics, case.drive
    model = grid.model
    z0 = model.z0
    problem = StepProblem(model, model.compliance(case.material.E_inf), np.zeros(model.n))
    stop = stop_rule(case, z0)

    def separated(ev, jumped):  # the static path has no time: past start by construction
        return stop(np.inf, ev, jumped)

    def trace_from(top: float) -> StaticPath:
        return static_path(problem, top / z0, drive.turn / z0,
                           tol=num.newton_tol * (STATIC_TOL_FACTOR if grid.kind == "edge" else 1.0),
                           max_iter=num.max_iterations, dh0_max=num.max_drive_step / z0,
                           grid=grid if grid.kind == "edge" else None, progress=progress,
                           h0_drive=drive.start / z0, separated=None if stop is None else separated)

    top = drive.start + (drive.cap if drive.until_separated else 0.0)
    try:
        path = trace_from(top)
    except NoFreeStart:
        if drive.until_separated:  # in contact at the cap already
            raise retract_cap_reached(case, "halfspace", h0=top) from None
        path = trace_from(max(top, STATIC_TOP_FACTOR * case.retract_estimate))
    if path.retract is None:
        raise retract_cap_reached(case, "halfspace", h0=top)
    return path


def solve_static(case: Case, grid: FixedGrid | MovingGrid, started: float, progress) -> Result:
    """The quasi-static path of ``case`` on ``grid`` (modulus E_inf), as a Result.

    ``started``: ``time.perf_counter()`` at the start, for the wall time.
    """
    num = case.numerics
    model = grid.model
    z0 = model.z0
    path = _trace_static(case, grid, progress)
    # exact states at the profile levels of h0 (the traced points fall between them)
    spacing = num.profile_spacing / z0
    h0_top = max(s.h0 for s in path.retract)
    levels = levels_between(case.drive.turn / z0, max(case.drive.start / z0, h0_top), spacing,
                            slack=0.0)
    approach = with_levels(path.lander, path.approach, levels)
    retract = with_levels(path.lander, path.retract, levels)
    states = approach + retract[1:]
    h0 = np.array([s.h0 for s in states])
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(h0)))]) * z0  # pseudo-time: m of travel
    branch = np.array([APPROACH] * len(approach) + [RETRACT] * (len(retract) - 1))
    jumps = []
    for kind, before, after in path.jumps:
        i = next(k for k, s in enumerate(states) if s is after)
        jumps.append(Jump(
            kind=kind, t=float(t[i]), h0=before.h0 * z0, h0_end=after.h0 * z0,
            force_before=before.force * model.force_unit, force_after=after.force * model.force_unit,
            h_center_before=before.gap[0] * z0, h_center_after=after.gap[0] * z0,
        ))
    if progress:
        progress(1.0)
    return result_from_states(
        model, "static", t, states, branch, profile_mask=on_level(h0, spacing), jumps=tuple(jumps),
        diagnostics={"n_continuation_points": path.n_points, "n_newton": path.iterations,
                     **grid.stats()},
        settings={"modulus_Pa": case.material.E_inf, **grid_settings(grid)},
        wall_time=time.perf_counter() - started,
        unstable=path.unstable if num.trace_unstable else None,
    )


def solve_viscoelastic(case: Case, grid: FixedGrid | MovingGrid, started: float,
                       progress) -> Result:
    """The time-stepped run of ``case`` on ``grid`` (:mod:`halfspace.viscoelastic`), as a Result.

    ``started``: ``time.perf_counter()`` at the start, for the wall time.
    """
    model = grid.model
    num, mat, z0 = case.numerics, case.material, model.z0
    T = model.time_unit
    stepper = ViscoelasticStepper(
        model=model,
        c0=model.compliance(mat.E_0),
        ck=model.compliance_unit * mat.creep_amplitudes,
        tauk=mat.taus / T,
        step_tol=num.step_tol / z0,
        max_dh0=num.max_drive_step / z0,
        newton_tol=num.newton_tol,
        max_iter=num.max_iterations,
        fixed_dh0=None if num.drive_step is None else num.drive_step / z0,
        grid=grid,
    )
    drive = case.drive
    tk, hk = drive.knots()
    snap = 1e-9 * drive.duration  # profile instants this close to a corner are the corner
    profiles = profile_times(case)
    near = np.abs(profiles[:, None] - tk[None, :]).min(axis=1) < snap
    breaks = np.union1d(tk[1:], profiles[~near]) / T
    breaks = breaks[breaks > 0]

    curve = drive.curve(T, z0)  # h0(t) in model units

    def h0_of_t(t: float) -> float:
        return float(curve.at(t))

    stop = stop_rule(case, T)

    levels = np.sort(profiles)

    def near_profiles(t_si: np.ndarray) -> np.ndarray:
        """Which of the times (s) are profile instants; a path that crosses no profile
        level (a short approach) saves no profiles."""
        if not levels.size:
            return np.zeros(t_si.shape, dtype=bool)
        # the nearest instant on either side (a states x instants table of distances was
        # 270 MB for the 31k steps and 1087 profiles of the tack protocol)
        k = np.searchsorted(levels, t_si)
        before = levels[np.maximum(k - 1, 0)]
        after = levels[np.minimum(k, levels.size - 1)]
        return np.minimum(np.abs(t_si - before), np.abs(t_si - after)) < snap

    def profile_at(t: float) -> bool:  # model time
        return bool(near_profiles(np.array([t * T]))[0])

    records, stats = stepper.run(h0_of_t, curve.rate, breaks, tk[1:-1] / T, hk[0] / z0,
                                 progress=progress, to_si_time=T, to_si_length=z0, stop=stop,
                                 profile_at=profile_at)
    last = records[-1]
    if stop is not None and not stop(last.t, last.ev, last.jumped):
        raise retract_cap_reached(case, "halfspace", t=last.t * T, h0=last.ev.h0 * z0)
    t = np.array([r.t for r in records]) * T
    states = [r.ev for r in records]
    profile_mask = near_profiles(t)
    diagnostics = {
        "iterations": np.array([r.iterations for r in records]),
        "residual": np.array([r.residual for r in records]),
        "dt_s": np.array([r.dt for r in records]) * T,
        **stats.as_dict(),
        **grid.stats(),
        "max_residual": float(max(r.residual for r in records)),
    }
    return result_from_states(
        model, "newton", t, states, drive.branches(t), profile_mask=profile_mask,
        diagnostics=diagnostics, wall_time=time.perf_counter() - started,
        settings={"step_tol_m": num.step_tol, "max_drive_step_m": num.max_drive_step,
                  **grid_settings(grid)},
    )
