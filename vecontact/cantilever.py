"""The probe's spring: ``[cantilever]`` of the case (SI).

With a cantilever of spring constant k the drive moves the cantilever's
*base* Z, not the nominal separation: the probe hangs on the spring, so
at equilibrium

    F(h0) = k (h0 - Z),   i.e.   h0 = Z + F/k,

with F > 0 repulsive (it pushes the probe away, bending the spring up:
deflection F/k > 0). The probe is stable while ``dF/dh0 < k``; where
dF/dh0 reaches k (a fold of the curve Z = h0 - F/k) it jumps at the same
Z: in on approach, out on retraction. A rigid drive is k -> infinity.
Under load control (``drive.kind = "load"``) the force is prescribed, so
a spring changes nothing but the base position, reported as
``base = h0 - F/k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vecontact.errors import CaseError

__all__ = ["Cantilever"]


@dataclass(frozen=True)
class Cantilever:
    """A linear spring between the drive (base) and the probe.

    Parameters
    ----------
    spring_constant
        k, N/m (finite, > 0).
    """

    spring_constant: float  #: N/m

    def __post_init__(self) -> None:
        k = self.spring_constant
        if isinstance(k, bool) or not isinstance(k, int | float) or not math.isfinite(k) or k <= 0:
            raise CaseError("cantilever.spring_constant",
                            f"must be a finite number > 0 (N/m); got {k!r}")
        object.__setattr__(self, "spring_constant", float(k))

    def base(self, h0, force):
        """Base position ``Z = h0 - F/k`` (m) of a probe at h0 (m) under F (N)."""
        return h0 - force / self.spring_constant

    def deflection(self, force):
        """Spring deflection ``F/k`` (m), > 0 bent away from the surface."""
        return force / self.spring_constant

    @classmethod
    def from_dict(cls, d: Any) -> Cantilever:
        if not isinstance(d, dict):
            raise CaseError("cantilever", f"must be a table, got {type(d).__name__}")
        for key in d:
            if key != "spring_constant":
                import difflib

                hint = difflib.get_close_matches(key, ("spring_constant",), n=1)
                extra = f"; did you mean {hint[0]!r}?" if hint else "; allowed: spring_constant"
                raise CaseError(f"cantilever.{key}", f"unknown key{extra}")
        if "spring_constant" not in d:
            raise CaseError("cantilever.spring_constant", "is required (N/m, > 0)")
        return cls(d["spring_constant"])

    def to_dict(self) -> dict:
        return {"spring_constant": self.spring_constant}
