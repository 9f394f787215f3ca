"""The solver registry and the one entry point that runs a case.

A solver is a module exposing ``solve(case, *, progress=None) -> Result``
where ``progress`` (optional) is called with the completed fraction of the
drive in [0, 1]. Solvers are imported lazily so that this shared layer
does not depend on them at import time.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from vecontact.case import Case
from vecontact.errors import CaseError
from vecontact.result import Result

__all__ = ["SOLVERS", "run_case"]

#: solver name -> module implementing ``solve(case, *, progress=None)``
SOLVERS = {"halfspace": "halfspace", "fem": "fem"}


def run_case(
    case: Case, solver: str = "halfspace", *, progress: Callable[[float], None] | None = None
) -> Result:
    """Run ``case`` with the named solver and return its Result."""
    if solver not in SOLVERS:
        raise CaseError("solver", f"must be one of {', '.join(SOLVERS)}; got {solver!r}")
    module = importlib.import_module(SOLVERS[solver])
    return module.solve(case, progress=progress)
