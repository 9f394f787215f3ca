"""The ``[geometry]`` section: the effective radius of the two bodies (SI).

``R = (1/R1 + 1/R2)^-1`` (docs/model.md section 3); a body given by its two
radii keeps them, so that the FEM can build it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vecontact.errors import CaseError
from vecontact.validate import check_keys, positive

__all__ = ["Geometry"]


@dataclass(frozen=True)
class Geometry:
    """Effective radius ``R = (1/R1 + 1/R2)^-1`` of the two bodies.

    Parameters
    ----------
    radius
        Effective radius R, m (> 0).
    radius_1, radius_2
        The two radii, m, when given that way (``inf`` = flat); kept so
        that the FEM can build the body.
    """

    radius: float  #: m
    radius_1: float | None = None  #: m
    radius_2: float | None = None  #: m

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("geometry.radius", self.radius))
        for key in ("radius_1", "radius_2"):
            v = getattr(self, key)
            if v is not None:
                object.__setattr__(self, key, positive(f"geometry.{key}", v, allow_inf=True))

    @classmethod
    def from_dict(cls, d: dict) -> Geometry:
        check_keys("geometry", d, ("radius", "radius_1", "radius_2"))
        if "radius" in d:
            if "radius_1" in d or "radius_2" in d:
                raise CaseError("geometry", "give either radius or radius_1 and radius_2, not both")
            return cls(radius=d["radius"])
        if "radius_1" not in d or "radius_2" not in d:
            raise CaseError("geometry.radius", "is required (or both radius_1 and radius_2)")
        # "inf" (a string) is accepted because JSON has no infinity
        r1, r2 = (
            positive(f"geometry.{k}", math.inf if d[k] == "inf" else d[k], allow_inf=True)
            for k in ("radius_1", "radius_2")
        )
        if math.isinf(r1) and math.isinf(r2):
            raise CaseError("geometry", "radius_1 and radius_2 cannot both be inf (two flats)")
        return cls(radius=1.0 / (1.0 / r1 + 1.0 / r2), radius_1=r1, radius_2=r2)

    def to_dict(self) -> dict:
        if self.radius_1 is not None:
            return {"radius_1": self.radius_1, "radius_2": self.radius_2}
        return {"radius": self.radius}
