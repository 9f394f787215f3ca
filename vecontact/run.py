"""Run a case with a named solver (kept for scripts; see :mod:`vecontact.solvers`).

The solver contract and the registry live in :mod:`vecontact.solvers`;
this module re-exports its :func:`~vecontact.solvers.run_case` and
:data:`~vecontact.solvers.SOLVERS`.
"""

from vecontact.solvers import SOLVERS, run_case

__all__ = ["SOLVERS", "run_case"]
