"""The seven published figures of docs/model.md §8, from the half-space solver.

``make_figures(out_dir)`` computes and writes all of them (CSV + PNG);
``FIGURES[n](reduced=..., cache=...)`` returns the data of one figure.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from compare.figures.cases import FULL, REDUCED, FigureSettings, published_case
from compare.figures.data import (
    FIGURES,
    figure_1,
    figure_2,
    figure_3,
    figure_4,
    figure_5,
    figure_6,
    figure_7,
)
from compare.figures.model import FigureData, Series
from compare.figures.output import figure_csv, plot_figure, write_figure
from compare.runner import RunCache

__all__ = [
    "FIGURES",
    "FULL",
    "REDUCED",
    "FigureData",
    "FigureSettings",
    "Series",
    "figure_1",
    "figure_2",
    "figure_3",
    "figure_4",
    "figure_5",
    "figure_6",
    "figure_7",
    "figure_csv",
    "make_figures",
    "plot_figure",
    "published_case",
    "write_figure",
]

log = logging.getLogger(__name__)


def make_figures(
    out_dir: str | Path, *, only: Iterable[int] | None = None, reduced: bool = False,
    cache: RunCache | None = None, fem: bool = False, plots: bool = True,
    progress: Callable[[float], None] | None = None,
) -> dict[int, tuple[FigureData, float]]:
    """Compute and write the figures; return ``{n: (data, seconds)}``.

    Parameters
    ----------
    out_dir : path
        Folder for ``figure_N.csv`` and ``figure_N.png``.
    only : iterable of int, optional
        Figure numbers (default all seven).
    reduced : bool
        Fewer speeds and a looser step tolerance (CI).
    cache : RunCache, optional
        Shared runs (default: the real solvers, fresh).
    fem : bool
        Add the cheap FEM points (if the FEM solver is available).
    plots : bool
        Write the PNGs.
    progress : callable, optional
        Called with the fraction of figures done.
    """
    numbers = sorted(set(only) if only else FIGURES)
    cache = cache or RunCache()
    done = {}
    for k, n in enumerate(numbers):
        started = time.perf_counter()
        data = FIGURES[n](reduced=reduced, cache=cache, fem=fem and cache.has("fem"))
        write_figure(data, out_dir, plots=plots)
        done[n] = (data, time.perf_counter() - started)
        log.info("figure %d: %.1f s, %d series", n, done[n][1], len(data.series))
        if progress is not None:
            progress((k + 1) / len(numbers))
    return done
