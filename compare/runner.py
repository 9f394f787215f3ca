"""Running the solvers for `compare`: a run cache over the solver registry.

A solver here is any callable ``solve(case, *, progress=None) -> Result``
(the contract of :mod:`vecontact.solvers`). Studies take a mapping
``{"halfspace": solve, "fem": solve}`` so that tests can pass stand-ins;
by default the real solvers are loaded by name from
:data:`vecontact.solvers.SOLVERS`, whose entries also say which case
sections each one ignores (so that its runs are shared).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping

from vecontact.case import Case, fingerprint
from vecontact.errors import CaseError, SolverError
from vecontact.result import Result
from vecontact.solvers import SOLVERS, SolverUnavailable

__all__ = ["RunCache", "SolverUnavailable", "Solve", "default_solvers", "load_solver", "solver_status"]

log = logging.getLogger(__name__)

Solve = Callable[..., Result]

def ignored_sections(solver: str) -> tuple[str, ...]:
    """Case sections that ``solver`` never reads (from its registry entry)."""
    entry = SOLVERS.get(solver)
    return entry.ignored() if entry is not None else ()


def load_solver(name: str) -> Solve:
    """The ``solve`` function of the named solver (raises SolverUnavailable)."""
    if name not in SOLVERS:
        raise SolverUnavailable(f"{name}: unknown solver (known: {', '.join(SOLVERS)})")
    return SOLVERS[name].load()


def solver_status(name: str) -> tuple[bool, str]:
    """``(available, reason)`` of the named solver."""
    try:
        load_solver(name)
    except SolverUnavailable as exc:
        return False, str(exc)
    return True, "available"


def default_solvers() -> dict[str, Solve]:
    """The real solvers that can be imported now (missing ones left out)."""
    out = {}
    for name in SOLVERS:
        try:
            out[name] = load_solver(name)
        except SolverUnavailable as exc:
            log.warning("%s", exc)
    return out


def _key(solver: str, case: Case) -> str:
    # the case as the solver reads it (its registry entry's ignored sections left out)
    if solver not in SOLVERS:
        return f"{solver}:{fingerprint(case, length=20)}"
    return f"{solver}:{fingerprint(case, solver, length=20)}"


class RunCache:
    """Runs each (solver, case) once per session and remembers the Result.

    Parameters
    ----------
    solvers : mapping, optional
        Name -> solve function; default :func:`default_solvers`.
    on_run : callable, optional
        Called as ``on_run(solver, case, result)`` after each new run.
    """

    def __init__(self, solvers: Mapping[str, Solve] | None = None, *,
                 on_run: Callable[[str, Case, Result], None] | None = None) -> None:
        self.solvers = dict(default_solvers() if solvers is None else solvers)
        self._results: dict[str, Result] = {}
        self._failures: dict[str, SolverError] = {}
        self.on_run = on_run
        self.wall_time = 0.0
        self.n_runs = 0

    def has(self, solver: str) -> bool:
        return solver in self.solvers

    def missing_reason(self, solver: str) -> str:
        return solver_status(solver)[1] if solver in SOLVERS else f"{solver}: no such solver"

    def run(self, solver: str, case: Case) -> Result:
        """The Result of ``solver`` on ``case`` (computed on first use).

        Raises SolverUnavailable when the solver is not in the table and
        SolverError when the run fails (a failure is remembered too).
        """
        if solver not in self.solvers:
            raise SolverUnavailable(self.missing_reason(solver))
        key = _key(solver, case)
        if key in self._results:
            return self._results[key]
        if key in self._failures:
            raise self._failures[key]
        started = time.perf_counter()
        try:
            result = self.solvers[solver](case)
        except CaseError:
            raise
        except SolverError as exc:
            self._failures[key] = exc
            raise
        except Exception as exc:  # a solver bug is a solver failure of this run
            err = SolverError(f"{solver}: {type(exc).__name__}: {exc}")
            self._failures[key] = err
            raise err from exc
        finally:
            self.wall_time += time.perf_counter() - started
        self.n_runs += 1
        log.info("%s run in %.2f s (%d steps)", solver, time.perf_counter() - started, len(result))
        self._results[key] = result
        if self.on_run is not None:
            self.on_run(solver, case, result)
        return result
