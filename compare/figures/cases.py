"""The published cases of docs/model.md §8 as Case objects, and their settings.

Common: R = 10 um, z0 = 0.5 nm, tau = 1 ms, E_inf = 1 GPa, E_0 = 10 GPa;
triangle drives from 10 nm to ``turn`` and back. Static (equilibrium)
curves are the ``drive.kind = "static"`` path of an elastic body with
the modulus in question (E_inf for the relaxed limit, E_0 for the
instantaneous one); for the E_inf curve this is the same equilibrium
problem as the static path of the viscoelastic material.

Speeds are in m/s here; the figures show um/s.
"""

from __future__ import annotations

from compare.runner import RunCache
from vecontact.case import Case, default_case
from vecontact.errors import SolverError
from vecontact.result import Result

__all__ = [
    "E_0",
    "E_INF",
    "FULL",
    "REDUCED",
    "FigureSettings",
    "published_case",
    "try_run",
]

E_INF = 1e9  #: Pa
E_0 = 1e10  #: Pa
UM_S = 1e-6  #: m/s per um/s
NM = 1e-9


class FigureSettings:
    """Speeds, turning points and numerics of the full or reduced figures."""

    def __init__(self, *, reduced: bool) -> None:
        self.reduced = reduced
        #: numerics overrides for every half-space run
        self.numerics = {"numerics.step_tol": 2e-11} if reduced else {}
        s = UM_S
        self.fig1_speeds = tuple(v * s for v in ((0.2, 1, 5) if reduced else (0.1, 0.2, 0.5, 1, 2, 5)))
        self.fig2_speeds = tuple(v * s for v in ((0.2, 1, 5) if reduced else (0.1, 0.5, 1, 5)))
        self.fig3_speeds = tuple(v * s for v in ((1, 5) if reduced else (1, 2, 5)))
        self.fig5_speed = 2 * s
        self.fig5_levels = tuple(NM * h for h in range(10, -11, -2))
        self.fig6_turns = tuple(NM * h for h in ((-2.5, -10) if reduced else (0, -2.5, -5, -7.5, -10)))
        self.fig6_speed = 1 * s
        self.fig7_hamakers = (1e-20, 1e-19) if reduced else (1e-20, 5e-20, 1e-19)
        self.fig7_speeds = tuple(v * s for v in (
            (0.01, 0.1, 1, 10) if reduced
            else (0.01, 0.03, 0.1, 0.3, 1, 3, 10, 30, 100)))


FULL = FigureSettings(reduced=False)
REDUCED = FigureSettings(reduced=True)


def published_case(
    settings: FigureSettings, *, hamaker: float, speed: float | None = None,
    static_modulus: float | None = None, turn: float = -10 * NM, method: str | None = None,
) -> Case:
    """One run of the published figures.

    Parameters
    ----------
    settings : FigureSettings
        Full or reduced (numerics overrides).
    hamaker : float
        Hamaker constant A, J.
    speed : float, optional
        Drive speed, m/s (triangle drive). Omit with ``static_modulus``.
    static_modulus : float, optional
        Static (equilibrium) path of an elastic body of this E, Pa.
    turn : float
        Turning point of the drive, m.
    method : str, optional
        Half-space method (``"cda"``); default Newton.
    """
    over = {"forces.hamaker": hamaker, "drive.turn": turn, **settings.numerics}
    if static_modulus is not None:
        over.update({"drive.kind": "static", "material": {"E": static_modulus}})
    else:
        over["drive.speed"] = speed
    if method is not None:
        over["numerics.method"] = method
    return default_case().with_overrides(over)


def try_run(cache: RunCache, case: Case, notes: list[str], what: str,
            solver: str = "halfspace") -> Result | None:
    """Run ``case``; on failure add a note naming ``what`` and return None."""
    if not cache.has(solver):
        notes.append(f"{what}: not drawn ({cache.missing_reason(solver)})")
        return None
    try:
        return cache.run(solver, case)
    except SolverError as exc:
        notes.append(f"{what}: run failed ({exc})")
        return None
