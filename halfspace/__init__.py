"""Half-space (boundary-integral) solver: the production path.

``halfspace.solve(case, progress=None) -> Result`` (see
:mod:`halfspace.solver`); its settings are the ``[numerics]`` section
(:mod:`halfspace.settings`). ``solve`` is imported on first use, so that
reading the settings imports no solver code.
"""

__all__ = ["solve"]


def __getattr__(name: str):
    if name == "solve":
        from halfspace.solver import solve

        return solve
    raise AttributeError(f"module 'halfspace' has no attribute {name!r}")
