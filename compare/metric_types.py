"""The result types of :mod:`compare.metrics`: one metric, one comparison."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Comparison", "Metric", "undefined"]


@dataclass(frozen=True)
class Metric:
    """One difference between two runs.

    Attributes
    ----------
    name : str
        Key, e.g. ``"pull_off"``, ``"force_max_retract"``.
    value : float or None
        The headline number in ``unit`` (``""`` = a fraction), or None.
    unit : str
        ``""`` (relative), ``"m"`` (lengths) or ``"z0"``.
    absolute : float or None
        The signed or largest absolute difference, SI.
    reference : float or None
        The reference value a relative difference is taken against, SI.
    status : str
        ``"ok"``, ``"undefined"`` (cannot be compared) or ``"n/a"``.
    note : str
        Why a metric is undefined, or what it was measured against.
    """

    name: str
    value: float | None
    unit: str = ""
    absolute: float | None = None
    reference: float | None = None
    status: str = "ok"
    note: str = ""

    @property
    def defined(self) -> bool:
        return self.value is not None

    def to_dict(self) -> dict:
        return {
            "metric": self.name, "value": self.value, "unit": self.unit,
            "absolute": self.absolute, "reference": self.reference,
            "status": self.status, "note": self.note,
        }


@dataclass(frozen=True)
class Comparison:
    """All metrics of one test run against one reference run."""

    test: str
    reference: str
    metrics: dict[str, Metric] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Metric:
        return self.metrics[name]

    def value(self, name: str) -> float | None:
        return self.metrics[name].value

    def rows(self) -> list[dict]:
        """One dict per metric (for a CSV table)."""
        return [m.to_dict() for m in self.metrics.values()]


def undefined(name: str, note: str, unit: str = "", status: str = "undefined") -> Metric:
    """A metric that cannot be computed (or ``status="n/a"``: does not apply), with why."""
    return Metric(name, None, unit, status=status, note=note)
