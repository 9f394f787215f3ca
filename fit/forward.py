"""The forward model of a fit: the half-space solver on a measured trajectory.

This module is the one place where a measured curve becomes a solver
run. The drive is the tip-sample separation h0(t) of the curve (base
positions were converted with h0 = Z + F/k in :mod:`fit.data`), as a
``path`` drive through a few knots. The solvers also take the base
trajectory Z(t) through a ``[cantilever]`` spring; driving the fit that
way would change only :func:`drive_for`.

Knots: each segment of the curve is cut into ``n_knots`` equal time
intervals and the drive passes through the mean (t, h0) of each, and
through the first and last sample of the segment (so that the turning
points keep their depth): that smooths the measurement noise of h0 out
of the drive while keeping the speed of every segment.

Lead-in: a curve cut to a window close to the surface can start below
where the body jumps in, where no relaxed state exists to start from
(:class:`~vecontact.errors.NoRelaxedStart`). The experiment came from
higher up: the run is repeated with the approach extended upward at the
first segment's speed (:func:`with_lead_in`; 10 z0, then 4x longer, up to
:data:`LEAD_IN_TRIES` times) and evaluated at the samples' times only.

Numerics: the fit coarsens the case's settings by :data:`FIT_COARSENING`,
a 10x looser step tolerance and a 2x longer largest drive step, and
freezes the radial grid for the whole fit (:func:`frozen_grid`: the
automatic grid of the starting values with ``grid_coarsening`` x its
finest spacing), so that the residual does not jump when a parameter
moves the automatic grid, and every run is cheaper. docs/fit.md gives
the error this introduces.
"""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from fit.data import Curve
from halfspace.settings import Numerics
from vecontact.case import Case
from vecontact.errors import NoRelaxedStart, SolverError
from vecontact.solvers import SOLVERS

__all__ = [
    "FIT_COARSENING",
    "TIME_LIMIT_MESSAGE",
    "Drive",
    "ForwardRunner",
    "RunTimeLimit",
    "DRIVE_MODES",
    "drive_for",
    "drive_mode",
    "fit_numerics",
    "frozen_grid",
    "model_force",
]

#: coarse-but-converged settings for the many runs of a fit: factors on the case's values
#: the solver of the fit's forward model (from the registry; its section is ``[numerics]``)
FIT_SOLVER = "halfspace"
FIT_COARSENING = {"step_tol": 10.0, "max_drive_step": 2.0}


def fit_numerics(numerics: Numerics, *, coarse: bool = True) -> dict[str, float]:
    """Overrides that coarsen ``numerics`` for fitting (empty if not ``coarse``)."""
    if not coarse:
        return {}
    return {f"numerics.{k}": f * getattr(numerics, k) for k, f in FIT_COARSENING.items()}


@dataclass(frozen=True)
class Drive:
    """Knots of a measured drive: times (s) and positions (m).

    ``spring_constant`` None: the positions are the measured separation h0
    (a rigid drive along that path). Else they are the measured base
    position Z, which drives the cantilever of that stiffness (N/m): the
    experiment as the forward model, with jumps in and out where the
    physics puts them.
    """

    t: np.ndarray
    h0: np.ndarray  # the driven position: h0, or the base Z with a spring constant
    spring_constant: float | None = None

    @property
    def through_cantilever(self) -> bool:
        return self.spring_constant is not None


#: how a curve becomes a drive: "auto" (the base through the cantilever when the curve has a
#: base position and a spring constant, else the h0 path), "base" or "h0"
DRIVE_MODES = ("auto", "base", "h0")


def drive_mode(curve: Curve, mode: str = "auto") -> str:
    """"base" or "h0" for ``curve`` (:data:`DRIVE_MODES`)."""
    has_base = curve.base is not None and curve.spring_constant is not None
    if mode == "auto":
        return "base" if has_base else "h0"
    if mode == "base" and not has_base:
        from vecontact.errors import CaseError

        raise CaseError(curve.file, "--drive base needs a base position (base_m or an AFM height) "
                        "and a spring constant")
    return mode


def drive_for(curve: Curve, n_knots: int = 12, mode: str = "auto") -> Drive:
    """Resampled drive path of ``curve`` (module docstring)."""
    through = drive_mode(curve, mode) == "base"
    axis = curve.base if through else curve.h0
    ts, hs = [], []
    for s in range(curve.n_segments):
        m = curve.segment == s
        t, h = curve.t[m], axis[m]
        k = min(n_knots, max(1, len(t) // 4))
        edges = np.linspace(t[0], t[-1], k + 1)
        idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, k - 1)
        count = np.bincount(idx, minlength=k)
        ok = count > 0
        ts += [t[:1], np.bincount(idx, t, minlength=k)[ok] / count[ok], t[-1:]]
        hs += [h[:1], np.bincount(idx, h, minlength=k)[ok] / count[ok], h[-1:]]
    t, h = np.concatenate(ts), np.concatenate(hs)
    keep = np.concatenate([[True], np.diff(t) > 0])
    return Drive(t[keep], h[keep], curve.spring_constant if through else None)


def _path_case(case: Case, drive: Drive, h0_offset: float, *, coarse: bool) -> Case:
    points = [[float(t), float(h + h0_offset)] for t, h in zip(drive.t, drive.h0, strict=True)]
    overrides = {"drive": {"kind": "path", "points": points}, **fit_numerics(case.numerics, coarse=coarse)}
    if drive.through_cantilever:  # the same offset: base Z + offset puts h0 = Z + F/k + offset
        overrides["cantilever"] = {"spring_constant": drive.spring_constant}
    if coarse:
        # profiles are not used: space their levels by the largest |h0| of the path, so that
        # the only levels are h0 = 0 and that extreme point (a knot anyway; the solver needs at
        # least one level on the path). Levels at half the travel forced extra step ends that
        # biased the SLS round trip (E_0 5x high), so the coarse step control is not meant to
        # be cut at arbitrary points.
        spacing = float(np.max(np.abs(drive.h0 + h0_offset)))
        # the FEM's key too: the fit runs the half space only, so the deprecated carry-over
        # of numerics.profile_spacing to [fem] has nothing to keep
        overrides.update({"numerics.profile_spacing": spacing, "fem.profile_spacing": spacing})
    return case.with_overrides(overrides)


#: lead-ins tried on a drive with no relaxed start: 10 z0, 40 z0, 160 z0 of extra approach
LEAD_IN_TRIES = 3


def with_lead_in(drive: Drive, length: float) -> tuple[Drive, float]:
    """``drive`` with its approach extended upward by ``length`` (m) at the speed of its
    first knot interval, and the time (s) that adds before the first sample."""
    speed = abs(float((drive.h0[1] - drive.h0[0]) / (drive.t[1] - drive.t[0])))
    if not speed > 0.0:
        raise NoRelaxedStart("the drive starts below the jump in and does not move at its start: "
                             "no approach to extend upward", t=float(drive.t[0]))
    lead = length / speed
    t = np.concatenate([drive.t[:1], drive.t + lead])
    h0 = np.concatenate([drive.h0[:1] + length, drive.h0])
    return Drive(t, h0, drive.spring_constant), lead


def _solve_path(case: Case, drive: Drive, h0_offset: float, *, coarse: bool):
    """The solver's result on ``drive`` and the time shift (s) of its samples (a lead-in)."""
    solve = SOLVERS[FIT_SOLVER].load()
    try:
        return solve(_path_case(case, drive, h0_offset, coarse=coarse)), 0.0
    except NoRelaxedStart as exc:
        failure = exc
    length = 10.0 * case.forces.z0
    for _ in range(LEAD_IN_TRIES):
        longer, lead = with_lead_in(drive, length)
        try:
            return solve(_path_case(case, longer, h0_offset, coarse=coarse)), lead
        except NoRelaxedStart as exc:
            failure = exc
        length *= 4.0
    raise failure


def frozen_grid(case: Case, drive: Drive, h0_offset: float, *,
                grid_coarsening: float = 2.0) -> dict[str, float]:
    """Numerics overrides that fix the radial grid of one calibration run.

    The run uses the automatic grid for ``case`` on this drive; the
    overrides set ``dr`` = ``grid_coarsening`` x its finest spacing, its
    extent ``r_max`` and its pressure order, unless the case sets them.
    Where the automatic grid is the one that follows the contact edge (a
    large Tabor parameter: a fixed fine zone would have to cover wherever
    the edge goes), that choice is what is frozen: a ``dr`` would turn the
    automatic switch off and put the runs on a graded grid that cannot
    carry their jumps.
    """
    if case.numerics.dr is not None or case.numerics.grid != "graded":
        return {}
    settings = _solve_path(case, drive, h0_offset, coarse=True)[0].settings
    if settings.get("grid") == "edge":
        return {"numerics.grid": "edge"}
    return {
        "numerics.dr": grid_coarsening * settings["dr_min_m"],
        "numerics.r_max": case.numerics.r_max or settings["r_max_m"],
        "numerics.pressure_order": case.numerics.pressure_order or settings["pressure_order"],
    }


def model_force(case: Case, drive: Drive, h0_offset: float, t_eval: np.ndarray,
                *, coarse: bool = True) -> np.ndarray:
    """Model force (N) at the times ``t_eval`` with the drive shifted by ``h0_offset``."""
    result, lead = _solve_path(case, drive, h0_offset, coarse=coarse)
    return np.interp(t_eval + lead, result.t, result.force)


class RunTimeLimit(SolverError):
    """A forward run that exceeded its time limit (a rejected trial point)."""


#: prefix of the message of a run that exceeded its time limit (counted by the fit)
TIME_LIMIT_MESSAGE = "forward run exceeded its time limit"


@contextmanager
def _time_limit(seconds: float | None):
    """Raise :class:`RunTimeLimit` in this (main) thread after ``seconds`` of CPU time.

    CPU time of this process (SIGPROF), not wall time: on a shared machine
    the wall time of a run says more about the other jobs than about the
    run. A signal, so that a run stuck inside one step (a long
    continuation) is stopped too; where there is no SIGPROF the run is not
    limited.
    """
    if not seconds or not hasattr(signal, "setitimer") or not hasattr(signal, "SIGPROF"):
        yield
        return

    def expired(signum, frame):
        raise RunTimeLimit(f"{TIME_LIMIT_MESSAGE} ({seconds:g} s of CPU time)")

    previous = signal.signal(signal.SIGPROF, expired)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)


def _guarded(run, limit: float | None):
    """``run()``, or the message of its failure (module docstring of :func:`_task`)."""
    started = time.perf_counter()
    try:
        with _time_limit(limit):
            return run()
    except SolverError as exc:
        return str(exc)
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        return (f"the solver failed after {time.perf_counter() - started:.1f} s "
                f"({type(exc).__name__}: {exc})")


def _calibration_task(args):
    """One calibration run (:func:`frozen_grid`); a failure is returned as its message."""
    case, drive, offset, grid_coarsening, limit = args
    return _guarded(lambda: frozen_grid(case, drive, offset, grid_coarsening=grid_coarsening),
                    limit)


def _task(args):
    """One run; a solver failure is returned as its message (the fit treats it as a
    rejected trial point), not raised, so one bad parameter set does not end the fit.
    So is a run over the time limit, and a solver error that is not a SolverError
    (an internal failure at an extreme trial point must not end the fit either)."""
    case, drive, offset, t_eval, coarse, limit = args
    return _guarded(lambda: model_force(case, drive, offset, t_eval, coarse=coarse), limit)


class FitStopped(Exception):  # noqa: N818 - a stop, not an error
    """The fit was stopped (``reason``: "time limit" or "interrupted") before it converged."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class ForwardRunner:
    """Runs batches of forward models, in parallel processes when ``workers > 1``.

    Parameters
    ----------
    workers
        Processes (default: at most 2, and not more than the CPUs).
    deadline
        ``time.perf_counter()`` of the fit's ``--max-time``, the one place it
        is kept: past it no batch starts, a batch still running is not
        waited for (its tasks are terminated) and :class:`FitStopped` ("time
        limit") is raised (in one process: checked before each run).
    """

    def __init__(self, workers: int | None = None, *, coarse: bool = True,
                 time_limit: float | None = None, deadline: float | None = None):
        self.coarse = coarse
        self.time_limit = time_limit
        self.deadline = deadline
        self.workers = max(1, workers if workers is not None else min(2, os.cpu_count() or 1))
        self.n_runs = 0
        self.n_timed_out = 0  # runs stopped at the time limit
        self.on_run = None  # callback after each batch: called with the number of runs done
        self._pool = ProcessPoolExecutor(self.workers) if self.workers > 1 else None

    def run(self, tasks: list[tuple[Case, Drive, float, np.ndarray]]) -> list[np.ndarray | str]:
        """Model forces for each ``(case, drive, h0_offset, t_eval)`` (a str: the solver failed)."""
        out = self._batch(_task, [(*t, self.coarse, self.time_limit) for t in tasks])
        self.n_timed_out += sum(isinstance(m, str) and m.startswith(TIME_LIMIT_MESSAGE) for m in out)
        if self.on_run is not None:
            self.on_run(self.n_runs)
        return out

    def frozen_grids(self, tasks: list[tuple[Case, Drive, float]], *,
                     grid_coarsening: float) -> list[dict[str, float] | str]:
        """:func:`frozen_grid` of each ``(case, drive, h0_offset)`` (a str: the
        calibration run failed), in parallel and within the deadline as the model runs."""
        return self._batch(_calibration_task,
                           [(*t, grid_coarsening, self.time_limit) for t in tasks])

    def _batch(self, task, args: list[tuple]) -> list:
        """``task(a)`` for each of ``args``, in the pool if there is one; counted as runs."""
        if self._pool is None:
            out = []
            for a in args:
                self._check_deadline()
                out.append(task(a))
        else:
            self._check_deadline()  # past it: no batch is started
            futures = [self._pool.submit(task, a) for a in args]
            timeout = None if self.deadline is None else max(0.0, self.deadline - time.perf_counter())
            done, waiting = wait(futures, timeout=timeout)
            if waiting:  # past the deadline: the batch is not waited for
                self.close(kill=True)
                raise FitStopped("time limit")
            out = [f.result() for f in futures]
        self.n_runs += len(args)
        return out

    def _check_deadline(self) -> None:
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise FitStopped("time limit")

    def close(self, *, kill: bool = False) -> None:
        """End the pool; ``kill``: terminate the workers' running tasks too (an
        interrupted fit must not leave processes behind)."""
        if self._pool is not None:
            procs = list(getattr(self._pool, "_processes", {}).values()) if kill else []
            for proc in procs:
                proc.terminate()
            self._pool.shutdown(wait=not kill, cancel_futures=True)
            for proc in procs:  # gone when this returns
                proc.join(timeout=10)
            self._pool = None

    def __enter__(self) -> ForwardRunner:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(kill=exc_type is not None)
