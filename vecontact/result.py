"""The Result schema that every solver returns and `compare` reads.

Units are SI: times in s, lengths in m, forces in N, pressures in Pa.
Signs follow docs/model.md §1: ``force`` > 0 is repulsive; ``u0`` (the
central deformation) > 0 is a bulge of the surfaces toward each other;
``h_center`` is the actual separation on the axis (> 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vecontact.case import Case
from vecontact.errors import SolverError

__all__ = ["Jump", "Profiles", "Result", "TRAJECTORY_FIELDS"]

#: trajectory columns: (attribute, csv column name)
TRAJECTORY_FIELDS = (
    ("t", "t_s"),
    ("h0", "h0_m"),
    ("force", "force_N"),
    ("u0", "u0_m"),
    ("h_center", "h_center_m"),
    ("contact_radius", "contact_radius_m"),
)


@dataclass(frozen=True)
class Profiles:
    """Surface profiles at selected instants, on one radial grid.

    Attributes
    ----------
    r : (n_r,) array
        Radial positions, m (reference configuration for the FEM).
    t, h0 : (n_p,) arrays
        Time (s) and nominal separation (m) of each profile.
    branch : (n_p,) array of str
        ``approach`` or ``retract``.
    gap, deformation, pressure : (n_p, n_r) arrays
        Local separation h(r) (m), deformation u(r) (m, > 0 toward the
        other body), pressure p(r) (Pa, > 0 repulsive).
    """

    r: np.ndarray
    t: np.ndarray
    h0: np.ndarray
    branch: np.ndarray
    gap: np.ndarray
    deformation: np.ndarray
    pressure: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Jump:
    """A jump into (``kind = "in"``) or out of (``"out"``) contact.

    ``h0`` is where the transition starts and ``h0_end`` where it ends (equal
    for a quasi-static, instantaneous jump). Forces in N, gaps in m.
    With a cantilever, ``base`` is the base position Z (m) of the jump
    (the same before and after: the spring lets the probe jump at fixed
    Z). Under load control the jump out ends the run: ``h0_end``,
    ``force_after`` and ``h_center_after`` are those of the last
    equilibrium (the surfaces then separate without bound).
    """

    kind: str
    t: float
    h0: float
    h0_end: float
    force_before: float
    force_after: float
    h_center_before: float
    h_center_after: float
    base: float | None = None  #: m, cantilever base Z

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "t_s": self.t,
            "h0_m": self.h0,
            "h0_end_m": self.h0_end,
            "force_before_N": self.force_before,
            "force_after_N": self.force_after,
            "h_center_before_m": self.h_center_before,
            "h_center_after_m": self.h_center_after,
            **({} if self.base is None else {"base_m": self.base}),
        }


@dataclass(frozen=True)
class Result:
    """One solver run: the trajectory, profiles, jumps and diagnostics.

    Every array is checked finite on construction: a NaN never reaches
    an output file.
    """

    case: Case
    solver: str  # "halfspace" or "fem"
    method: str  # e.g. "newton", "picard", "cda", "static"
    t: np.ndarray
    h0: np.ndarray
    force: np.ndarray
    u0: np.ndarray
    h_center: np.ndarray
    contact_radius: np.ndarray
    branch: np.ndarray
    profiles: Profiles | None = None
    jumps: tuple[Jump, ...] = ()
    diagnostics: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    wall_time: float = 0.0
    #: static drives with ``trace_unstable``: arrays of the unstable branch
    unstable: dict[str, np.ndarray] | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        for name, _ in TRAJECTORY_FIELDS:
            arr = np.asarray(getattr(self, name), dtype=float)
            object.__setattr__(self, name, arr)
            if arr.shape != (n,):
                raise ValueError(f"Result.{name} has shape {arr.shape}, expected ({n},)")
            bad = ~np.isfinite(arr)
            if bad.any():
                i = int(np.argmax(bad))
                raise SolverError(
                    f"{self.solver}/{self.method} produced a non-finite {name}",
                    t=float(self.t[i]) if np.isfinite(self.t[i]) else None,
                )
        object.__setattr__(self, "branch", np.asarray(self.branch).astype(str))
        if self.branch.shape != (n,):
            raise ValueError("Result.branch must have one label per step")
        if self.profiles is not None:
            for name in ("r", "t", "h0", "gap", "deformation", "pressure"):
                if not np.all(np.isfinite(np.asarray(getattr(self.profiles, name), dtype=float))):
                    raise SolverError(
                        f"{self.solver}/{self.method} produced a non-finite profiles.{name}"
                    )

    def __len__(self) -> int:
        return len(self.t)

    @property
    def base(self) -> np.ndarray | None:
        """Cantilever base position ``Z = h0 - F/k`` (m); None without one."""
        lever = self.case.cantilever
        return None if lever is None else lever.base(self.h0, self.force)

    @property
    def deflection(self) -> np.ndarray | None:
        """Cantilever deflection ``F/k`` (m, > 0 bent away); None without one."""
        lever = self.case.cantilever
        return None if lever is None else lever.deflection(self.force)

    def on_branch(self, branch: str) -> np.ndarray:
        """Boolean mask of the steps on ``branch`` (approach/retract)."""
        return self.branch == branch
