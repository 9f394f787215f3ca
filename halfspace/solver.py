"""``halfspace.solve``: run a case with the half-space model, return a Result.

Methods (``numerics.method``):

- ``newton`` (default): implicit exponential-integrator stepping with
  damped Newton and continuation through jumps
  (:mod:`halfspace.viscoelastic`); for ``drive.kind = "static"`` the
  quasi-static path by continuation (:mod:`halfspace.static`) with the
  relaxed modulus E_inf (or E of an elastic body).
- ``picard``: the published algorithm (:mod:`halfspace.picard`).
- ``cda``: the central deformation approximation (:mod:`halfspace.cda`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from halfspace.equilibrium import Evaluation, NewtonFailure, StepProblem
from halfspace.model import Model, build_model
from halfspace.static import static_path, with_levels
from halfspace.viscoelastic import ViscoelasticStepper
from vecontact.case import Case
from vecontact.drive import APPROACH, RETRACT
from vecontact.errors import SolverError
from vecontact.observables import contact_radius, detect_jumps
from vecontact.result import Jump, Profiles, Result

__all__ = ["solve", "profile_times", "result_from_states"]


def profile_times(case: Case) -> np.ndarray:
    """Times (s) at which h0 crosses a multiple of ``profile_spacing``."""
    spacing = case.numerics.profile_spacing
    tk, hk = case.drive.knots()
    out = []
    for i in range(len(tk) - 1):
        h_a, h_b = hk[i], hk[i + 1]
        if h_a == h_b:
            continue
        lo, hi = sorted((h_a, h_b))
        levels = spacing * np.arange(np.ceil(lo / spacing - 1e-9), np.floor(hi / spacing + 1e-9) + 1)
        out.extend(tk[i] + (levels - h_a) / (h_b - h_a) * (tk[i + 1] - tk[i]))
    return np.unique(np.round(np.array(out), 15))


def result_from_states(
    model: Model,
    method: str,
    t: np.ndarray,
    states: list[Evaluation],
    branch: np.ndarray,
    *,
    profile_mask: np.ndarray | None = None,
    jumps: tuple[Jump, ...] | None = None,
    diagnostics: dict | None = None,
    settings: dict | None = None,
    wall_time: float = 0.0,
    unstable: list[Evaluation] | None = None,
) -> Result:
    """Convert model-unit states to the SI Result schema."""
    case, z0, ell = model.case, model.z0, model.ell
    gap = np.array([s.gap for s in states]) * z0
    u = np.array([s.u for s in states]) * z0
    h0 = np.array([s.h0 for s in states]) * z0
    force = np.array([s.force for s in states]) * model.force_unit
    r = model.r * ell
    a = contact_radius(r, gap, z0)
    profiles = None
    if profile_mask is not None and profile_mask.any():
        idx = np.flatnonzero(profile_mask)
        profiles = Profiles(
            r=r, t=t[idx], h0=h0[idx], branch=branch[idx], gap=gap[idx], deformation=u[idx],
            pressure=np.array([states[i].pressure for i in idx]) * model.pressure_unit,
        )
    if jumps is None:
        jumps = detect_jumps(t, h0, gap[:, 0], force, z0)
    unstable_arrays = None
    if unstable:
        ug = np.array([s.gap for s in unstable]) * z0
        unstable_arrays = {
            "h0": np.array([s.h0 for s in unstable]) * z0,
            "force": np.array([s.force for s in unstable]) * model.force_unit,
            "u0": np.array([s.u[0] for s in unstable]) * z0,
            "h_center": ug[:, 0],
            "contact_radius": contact_radius(r, ug, z0),
        }
    return Result(
        case=case, solver="halfspace", method=method, t=t, h0=h0, force=force, u0=u[:, 0],
        h_center=gap[:, 0], contact_radius=a, branch=branch, profiles=profiles, jumps=jumps,
        diagnostics=diagnostics or {}, settings={**model.settings(), **(settings or {})},
        wall_time=wall_time, unstable=unstable_arrays,
    )


def _solve_static(case: Case, model: Model, started: float, progress) -> Result:
    num = case.numerics
    z0 = model.z0
    problem = StepProblem(model, model.compliance(case.material.E_inf), np.zeros(model.n))
    path = static_path(problem, case.drive.start / z0, case.drive.turn / z0,
                       tol=num.newton_tol, max_iter=num.max_iterations,
                       dh0_max=num.max_drive_step / z0)
    # exact states at the profile levels of h0 (the traced points fall between them)
    spacing = num.profile_spacing / z0
    levels = spacing * np.arange(np.ceil(case.drive.turn / z0 / spacing),
                                 np.floor(case.drive.start / z0 / spacing) + 1)
    approach = with_levels(problem, path.approach, levels, num.newton_tol, num.max_iterations)
    retract = with_levels(problem, path.retract, levels, num.newton_tol, num.max_iterations)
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
    on_level = np.abs(h0 / spacing - np.round(h0 / spacing)) < 1e-6
    if progress:
        progress(1.0)
    return result_from_states(
        model, "static", t, states, branch, profile_mask=on_level, jumps=tuple(jumps),
        diagnostics={"n_continuation_points": path.n_points, "n_newton": path.iterations},
        settings={"modulus_Pa": case.material.E_inf},
        wall_time=time.perf_counter() - started,
        unstable=path.unstable if num.trace_unstable else None,
    )


def _solve_viscoelastic(case: Case, model: Model, started: float, progress) -> Result:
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
    )
    drive = case.drive
    tk, hk = drive.knots()
    snap = 1e-9 * drive.duration  # profile instants this close to a corner are the corner
    profiles = profile_times(case)
    near = np.abs(profiles[:, None] - tk[None, :]).min(axis=1) < snap
    breaks = np.union1d(tk[1:], profiles[~near]) / T
    breaks = breaks[breaks > 0]

    tk_model, hk_model = tk / T, hk / z0
    slopes = np.diff(hk_model) / np.diff(tk_model)

    def h0_of_t(t: float) -> float:
        return float(np.interp(t, tk_model, hk_model))

    def rate_of_t(t: float) -> float:  # dh0/dt on the segment starting at t
        i = min(max(int(np.searchsorted(tk_model, t, side="right")) - 1, 0), len(slopes) - 1)
        return float(slopes[i])

    records = stepper.run(h0_of_t, rate_of_t, breaks, tk[1:-1] / T, hk[0] / z0,
                          progress=progress, to_si_time=T, to_si_length=z0)
    t = np.array([r.t for r in records]) * T
    states = [r.ev for r in records]
    profile_mask = np.abs(t[:, None] - profiles[None, :]).min(axis=1) < snap
    diagnostics = {
        "iterations": np.array([r.iterations for r in records]),
        "residual": np.array([r.residual for r in records]),
        "dt_s": np.array([r.dt for r in records]) * T,
        **stepper.stats,
        "max_residual": float(max(r.residual for r in records)),
    }
    return result_from_states(
        model, "newton", t, states, drive.branches(t), profile_mask=profile_mask,
        diagnostics=diagnostics, wall_time=time.perf_counter() - started,
        settings={"step_tol_m": num.step_tol, "max_drive_step_m": num.max_drive_step},
    )


def solve(case: Case, *, progress: Callable[[float], None] | None = None) -> Result:
    """Solve ``case`` with the half-space model (method from ``case.numerics``).

    Raises
    ------
    vecontact.errors.SolverError
        When a step cannot be solved: says where in the drive and why.
    """
    try:
        return _solve(case, progress)
    except NewtonFailure as exc:  # a path without its own context: still say what failed
        method = case.numerics.method
        where = "static path" if case.drive.is_static else "time stepping"
        raise SolverError(f"halfspace/{method} {where}: {exc}") from None


def _solve(case: Case, progress) -> Result:
    started = time.perf_counter()
    # small dense LAPACK calls: extra BLAS threads only add contention
    with threadpool_limits(limits=1, user_api="blas"):
        method = case.numerics.method
        # issue 10 hook: a cantilever or load control wraps the step solve (constraint.py)
        from halfspace.constraint import needs_constraint, solve_constrained

        if needs_constraint(case):
            return solve_constrained(case, started=started, progress=progress)
        if method == "cda":
            from halfspace.cda import solve_cda

            return solve_cda(case, started=started, progress=progress)
        if method == "picard":
            from halfspace.picard import solve_picard

            return solve_picard(case, started=started, progress=progress)
        model = build_model(case)
        if case.drive.is_static:
            return _solve_static(case, model, started, progress)
        return _solve_viscoelastic(case, model, started, progress)
