"""The drive: nominal separation h0(t) imposed on the two bodies.

Sign convention: h0 is the undeformed separation on the axis, m (it may be
negative: overlap of the undeformed shapes). Decreasing h0 is *approach*,
increasing h0 is *retract*.

Kinds
-----
``triangle``
    ``start -> turn -> start`` at constant ``speed`` (m/s, > 0), ``turn <
    start``.
``path``
    piecewise-linear ``points = [[t_s, h0_m], ...]`` with strictly
    increasing times; equal consecutive h0 values are holds.
``static``
    quasi-static equilibrium path ``start -> turn -> start`` (no speed):
    the elastic modulus E, or E_inf (the relaxed limit) of a viscoelastic
    material.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from vecontact.errors import CaseError

__all__ = ["Drive", "APPROACH", "RETRACT"]

APPROACH = "approach"
RETRACT = "retract"
KINDS = ("triangle", "path", "static")


def _finite(field: str, value: float) -> float:
    if isinstance(value, bool | str):  # float(True) = 1.0, float("1e-9") = 1e-9: not numbers here
        raise CaseError(field, f"must be a finite number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise CaseError(field, f"must be a finite number, got {value!r}") from None
    if not math.isfinite(value):
        raise CaseError(field, f"must be a finite number, got {value}")
    return value


@dataclass(frozen=True)
class Drive:
    """A validated drive; see the module docstring for the kinds.

    Parameters
    ----------
    kind
        ``"triangle"``, ``"path"`` or ``"static"``.
    start, turn
        Nominal separations, m (triangle and static).
    speed
        Drive speed, m/s, positive (triangle only).
    points
        ``((t_s, h0_m), ...)`` (path only).
    """

    kind: str = "triangle"
    start: float | None = None  #: m
    turn: float | None = None  #: m
    speed: float | None = None  #: m/s
    points: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            hint = difflib.get_close_matches(str(self.kind), KINDS, n=1)
            extra = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise CaseError(
                "drive.kind", f"must be one of {', '.join(map(repr, KINDS))}; got {self.kind!r}{extra}"
            )
        if self.kind in ("triangle", "static"):
            for key in ("start", "turn"):
                if getattr(self, key) is None:
                    raise CaseError(f"drive.{key}", f"is required for kind = {self.kind!r}")
                object.__setattr__(self, key, _finite(f"drive.{key}", getattr(self, key)))
            if not self.turn < self.start:
                raise CaseError(
                    "drive.turn",
                    f"must be below drive.start ({self.start:g} m); got {self.turn:g} m",
                )
            if self.points is not None:
                raise CaseError("drive.points", f"is only for kind = 'path', not {self.kind!r}")
        if self.kind == "triangle":
            if self.speed is None:
                raise CaseError("drive.speed", "is required for kind = 'triangle'")
            speed = _finite("drive.speed", self.speed)
            if speed <= 0:
                raise CaseError("drive.speed", f"must be > 0 m/s; got {speed:g}")
            object.__setattr__(self, "speed", speed)
        elif self.kind == "static":
            if self.speed is not None:
                raise CaseError("drive.speed", "a static drive has no speed; remove the key")
        elif self.kind == "path":
            self._check_path()

    def _check_path(self) -> None:
        if self.points is None:
            raise CaseError("drive.points", "is required for kind = 'path'")
        if self.speed is not None or self.start is not None or self.turn is not None:
            raise CaseError("drive", "kind = 'path' takes only 'points' (no start, turn, speed)")
        try:
            pts = [(float(t), float(h)) for t, h in self.points]
        except (TypeError, ValueError):
            raise CaseError("drive.points", "must be a list of [t_s, h0_m] pairs") from None
        if len(pts) < 2:
            raise CaseError("drive.points", "needs at least two [t_s, h0_m] points")
        arr = np.array(pts)
        if not np.all(np.isfinite(arr)):
            raise CaseError("drive.points", "must be finite numbers")
        if np.any(np.diff(arr[:, 0]) <= 0):
            raise CaseError("drive.points", "times must be strictly increasing")
        if np.all(arr[:, 1] == arr[0, 1]):
            raise CaseError("drive.points", "h0 never changes: nothing to drive")
        object.__setattr__(self, "points", tuple(pts))

    # -- piecewise-linear representation ---------------------------------
    @property
    def is_static(self) -> bool:
        return self.kind == "static"

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Times (s) and h0 values (m) of the corners of h0(t).

        For a static drive the "times" are a pseudo-time (one unit per m of
        travel), so that the same machinery orders the path.
        """
        if self.kind == "path":
            arr = np.array(self.points, dtype=float)
            return arr[:, 0].copy(), arr[:, 1].copy()
        speed = self.speed if self.kind == "triangle" else 1.0
        half = (self.start - self.turn) / speed
        return np.array([0.0, half, 2 * half]), np.array([self.start, self.turn, self.start])

    @property
    def duration(self) -> float:
        """Total drive time, s."""
        t, _ = self.knots()
        return float(t[-1] - t[0])

    @property
    def h0_start(self) -> float:
        return float(self.knots()[1][0])

    @property
    def h0_min(self) -> float:
        return float(self.knots()[1].min())

    def h0(self, t: float | np.ndarray) -> np.ndarray:
        """Nominal separation at time t, m."""
        tk, hk = self.knots()
        return np.interp(t, tk, hk)

    def rate(self, t: float) -> float:
        """dh0/dt on the segment that starts at or before t, m/s."""
        tk, hk = self.knots()
        i = int(np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2))
        return float((hk[i + 1] - hk[i]) / (tk[i + 1] - tk[i]))

    def branches(self, t: np.ndarray) -> np.ndarray:
        """Branch label per time: ``approach`` while h0 last moved down.

        A hold keeps the label of the motion before it; a hold at the start
        of a path takes the label of the first motion (so a path that
        dwells and then retracts is all on the retract branch).
        """
        tk, hk = self.knots()
        slopes = np.diff(hk)
        moving = slopes[slopes != 0]  # never empty: a path must move
        current = APPROACH if moving[0] < 0 else RETRACT
        seg_label = []
        for s in slopes:
            if s < 0:
                current = APPROACH
            elif s > 0:
                current = RETRACT
            seg_label.append(current)
        t = np.asarray(t, dtype=float)
        # a point exactly on a corner belongs to the segment that ends there
        idx = np.clip(np.searchsorted(tk, t, side="left") - 1, 0, len(slopes) - 1)
        labels = np.array(seg_label, dtype=object)[idx]
        return labels.astype(str)

    def to_dict(self) -> dict:
        if self.kind == "path":
            return {"kind": "path", "points": [list(p) for p in self.points]}
        d = {"kind": self.kind, "start": self.start, "turn": self.turn}
        if self.kind == "triangle":
            d["speed"] = self.speed
        return d
