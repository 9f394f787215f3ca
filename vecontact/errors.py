"""Exceptions with a meaning for the user (mapped to exit codes by the CLI)."""

from __future__ import annotations

__all__ = ["CaseError", "NewtonFailure", "SolverError"]


class CaseError(ValueError):
    """An invalid case value or key (exit status 2).

    Parameters
    ----------
    field
        Dotted name of the offending entry, e.g. ``"material.E_0"``.
    message
        What is wrong and the allowed range.
    """

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)


class SolverError(RuntimeError):
    """A solver that could not produce a trustworthy answer (exit status 1).

    Parameters
    ----------
    message
        Why it failed.
    t, h0
        Where in the drive it failed: time (s) and nominal separation (m).
    """

    def __init__(self, message: str, *, t: float | None = None, h0: float | None = None):
        self.reason = message
        self.t = t
        self.h0 = h0
        where = []
        if t is not None:
            where.append(f"t = {t:.6g} s")
        if h0 is not None:
            where.append(f"h0 = {h0 * 1e9:.6g} nm")
        text = message if not where else f"{message} (at {', '.join(where)})"
        super().__init__(text)


class NoRelaxedStart(SolverError):
    """No relaxed equilibrium where a timed drive starts: it starts inside the
    range of the surface force, below where the body would have jumped in on
    its way there (a force curve cut to a window close to the surface). A
    caller that knows the approach (the fit, from the measured curve) runs it
    again from higher up."""


class NewtonFailure(RuntimeError):
    """A nonlinear step solve that did not converge, or converged to an
    unstable state.

    A signal inside a solver, from its Newton method to its stepper, which
    shrinks the step or crosses a jump. Both solvers use this one class
    (they share the meaning, not the method); one that cannot recover
    raises :class:`SolverError` instead, which says where and why.
    """
