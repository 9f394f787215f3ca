"""Half-space (boundary-integral) solver: the production path.

``halfspace.solve(case, progress=None) -> Result`` (see
:mod:`halfspace.solver`).
"""

from halfspace.solver import solve

__all__ = ["solve"]
