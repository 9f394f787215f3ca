"""Writing a plot leaves the caller's matplotlib alone: same backend, no pyplot figures.

A notebook user has chosen a backend and has figures of their own open.
Every PNG the package writes (one Result, the compare overlay, a study, a
figure) must be drawn on a bare ``Figure``: ``matplotlib.use(...)`` from
inside the library would switch the user's backend (and, through
``pyplot.switch_backend``, close all of their figures), and
``pyplot.subplots`` would register a figure of ours with pyplot.
"""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from foundation_helpers import synthetic_result

from compare.figures.model import FigureData, Series
from compare.figures.output import plot_figure
from compare.plots import plot_overlay
from compare.studies.common import Study
from compare.studies.output import plot_study
from vecontact.plots import plot_result

#: a non-interactive backend that is not Agg, so that a switch to Agg shows
USER_BACKEND = "svg"


@pytest.fixture
def user_session(monkeypatch):
    """A pyplot session on the ``svg`` backend with one figure of the user's open.

    Yields the list of ``pyplot.figure`` calls made while it is active.
    """
    before = matplotlib.get_backend()
    plt.close("all")
    plt.switch_backend(USER_BACKEND)
    mine = plt.figure()
    created = []
    real_figure = plt.figure
    monkeypatch.setattr(plt, "figure", lambda *a, **k: created.append((a, k)) or real_figure(*a, **k))
    try:
        yield mine, created
    finally:
        monkeypatch.undo()
        plt.close("all")
        plt.switch_backend(before)


def _study() -> Study:
    rows = [{"a_over_Rs": x, "pull_off": 0.3 * x**2, "dissipation": 0.2 * x, "force_rms": 0.01,
             "max_contact_radius": 0.1 * x} for x in (0.05, 0.1, 0.2)]
    return Study("finite_size", "finite size", rows=rows, columns=list(rows[0]), x="a_over_Rs",
                 fits={"pull_off": {"prefactor": 0.3, "exponent": 2.0}})


def _figure_data() -> FigureData:
    h0 = np.linspace(10e-9, -2e-9, 20)
    fig = FigureData(2, "force on approach", "h0_m", "force_N", "h0 (nm)", "F (nN)")
    fig.series.append(Series("visco", "viscoelastic", {"h0_m": h0, "force_N": -1e-9 * np.exp(-h0 / 1e-9)}))
    fig.series.append(Series("static", "static", {"h0_m": h0, "force_N": -2e-9 * np.exp(-h0 / 1e-9)}))
    return fig


def test_writing_plots_keeps_the_users_backend_and_figures(user_session, tmp_path):
    mine, created = user_session
    res = synthetic_result()
    written = [
        *plot_result(res, tmp_path),
        plot_overlay({"a": res, "b": res}, tmp_path / "overlay.png"),
        plot_study(_study(), tmp_path / "study.png"),
        plot_figure(_figure_data(), tmp_path / "figure.png"),
    ]
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    assert matplotlib.get_backend() == USER_BACKEND
    assert plt.get_fignums() == [mine.number], "the user's figure was closed or one of ours registered"
    assert plt.gcf() is mine
    assert created == [], "a plot went through pyplot.figure"
