"""The data of one figure: named series of SI arrays, with plot metadata.

Plotting and file writing live in :mod:`compare.figures.output`; this
module only holds the numbers (so that tests can check docs/model.md §8
on them without drawing anything).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vecontact.drive import APPROACH
from vecontact.result import Result

__all__ = ["FigureData", "Series", "approach_series", "loop_series"]


@dataclass
class Series:
    """One curve (or point set) of a figure.

    Attributes
    ----------
    label : str
        Legend text.
    kind : str
        ``viscoelastic``, ``static``, ``cda``, ``rigid`` or ``fem``.
    data : dict of str to array
        Columns in SI (``h0_m``, ``force_N``, ``u0_m``, ``branch``, ...).
    params : dict
        What the curve is for (``speed_m_s``, ``hamaker_J``, ``modulus_Pa``,
        ``turn_m``, ``h0_m``, ``branch``); written to every CSV row.
    panel : int
        Subplot index.
    """

    label: str
    kind: str
    data: dict[str, np.ndarray]
    params: dict[str, Any] = field(default_factory=dict)
    panel: int = 0

    def __len__(self) -> int:
        return len(next(iter(self.data.values()))) if self.data else 0


@dataclass
class FigureData:
    """Everything behind one published figure (docs/model.md §8).

    ``x`` and ``y`` name the data columns drawn; ``xscale``/``yscale``
    convert SI to the published units of ``xlabel``/``ylabel``; limits are
    in published units.
    """

    number: int
    title: str
    x: str
    y: str
    xlabel: str
    ylabel: str
    xscale: float = 1e9
    yscale: float = 1e9
    logx: bool = False
    panels: tuple[str, ...] = ("",)
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None
    series: list[Series] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def select(self, kind: str | None = None, **params) -> list[Series]:
        """Series of ``kind`` whose params equal the given ones."""
        return [s for s in self.series if (kind is None or s.kind == kind)
                and all(s.params.get(k) == v for k, v in params.items())]


_FIELDS = ("h0", "force", "u0", "h_center", "contact_radius")


def _columns(result: Result, mask: np.ndarray) -> dict[str, np.ndarray]:
    cols = {f"{f}_m" if f != "force" else "force_N": getattr(result, f)[mask] for f in _FIELDS}
    cols["branch"] = result.branch[mask]
    return cols


def approach_series(result: Result, label: str, kind: str, **params) -> Series:
    """The approach branch of a run."""
    return Series(label, kind, _columns(result, result.on_branch(APPROACH)), params)


def loop_series(result: Result, label: str, kind: str, **params) -> Series:
    """The whole loop of a run (both branches, in drive order)."""
    return Series(label, kind, _columns(result, np.ones(len(result), dtype=bool)), params)
