"""The fit's forward model: a curve cut to a window below the jump in, and the deadline.

Such a window starts where the body has jumped in already: no relaxed
state exists there to start from, and the solver says so
(``NoRelaxedStart``). The experiment came from higher up, so the forward
model extends the approach upward at the curve's own speed and evaluates
the force at the samples only; an elastic body's state in the window then
depends on the path alone, so the forces must be those of the whole
curve's run at the same samples.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import halfspace
from fit.data import crop
from fit.engine import FitSettings, fit_curves
from fit.forward import FitStopped, ForwardRunner, drive_for, model_force, with_lead_in
from fit.synthetic import synthetic_curve
from vecontact.case import default_case
from vecontact.errors import CaseError, NoRelaxedStart

SMALL = {"geometry.radius": 1e-6, "drive.start": 5e-9, "drive.turn": -3e-9, "material.E": 1e9}


def test_a_window_below_the_jump_in_is_run_from_higher_up():
    case = default_case().with_overrides(SMALL)
    whole = synthetic_curve(case, 1e-6, n_points=400, noise=0.0)
    jump_in = next(j.h0 for j in halfspace.solve(case).jumps if j.kind == "in")
    window = crop(whole, 0.6 * jump_in - whole.h0.min())  # from h0 = 0.6 x the jump in
    assert window.h0[0] == pytest.approx(0.6 * jump_in, rel=0.05)
    drive = drive_for(window)
    with pytest.raises(NoRelaxedStart):  # the plain run cannot start there
        points = [[float(t), float(h)] for t, h in zip(drive.t, drive.h0, strict=True)]
        halfspace.solve(case.with_overrides({"drive": {"kind": "path", "points": points}}))
    in_window = model_force(case, drive, 0.0, window.t)
    reference = model_force(case, drive_for(whole), 0.0, window.t)
    # the same contact state: what differs is the coarse fit numerics' step error on two
    # different knot paths (measured 2.7e-4 of the force range; bound 2e-3, still a twentieth
    # of the adhesive force at the window's start, -40 nN against a 150 nN range)
    scale = np.ptp(reference)
    assert np.max(np.abs(in_window - reference)) < 2e-3 * scale


def test_the_lead_in_keeps_the_speed_and_the_samples_times():
    case = default_case().with_overrides(SMALL)
    drive = drive_for(synthetic_curve(case, 1e-6, n_points=200, noise=0.0))
    longer, lead = with_lead_in(drive, 5e-9)
    speed = (drive.h0[1] - drive.h0[0]) / (drive.t[1] - drive.t[0])
    assert lead == pytest.approx(5e-9 / abs(speed))
    assert longer.h0[0] == pytest.approx(drive.h0[0] + 5e-9)
    np.testing.assert_allclose(longer.t[1:] - lead, drive.t, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(longer.h0[1:], drive.h0)


def _slow_task(args):
    time.sleep(60)  # a forward run far longer than the fit's time left


def _children_started_since(before):
    import psutil

    return [p for p in psutil.Process().children(recursive=True) if p.pid not in before
            and p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.parametrize("batch", ["run", "frozen_grids"])
def test_a_batch_past_the_deadline_is_not_waited_for(monkeypatch, batch):
    """The fit's --max-time: a batch still running at the deadline (the model runs, and the
    calibration runs that freeze the grids) is stopped, its worker processes terminated,
    instead of ending the fit one batch late."""
    import psutil

    import fit.forward

    monkeypatch.setattr(fit.forward, "_task", _slow_task)
    monkeypatch.setattr(fit.forward, "_calibration_task", _slow_task)
    before = {p.pid for p in psutil.Process().children(recursive=True)}  # other tests' helpers
    started = time.perf_counter()
    runner = ForwardRunner(2, deadline=started + 0.5)
    with pytest.raises(FitStopped) as stop:
        if batch == "run":
            runner.run([(None, None, 0.0, None)] * 2)
        else:
            runner.frozen_grids([(None, None, 0.0)] * 2, grid_coarsening=2.0)
    assert stop.value.reason == "time limit"
    assert time.perf_counter() - started < 20  # not the 60 s of the runs
    alive = _children_started_since(before)
    assert not alive, alive


def test_the_fit_deadline_covers_the_calibration_runs(monkeypatch):
    """The calibration runs (the first runs of a fit, which freeze each curve's grid) count
    against --max-time like every other run: a fit whose calibration outlasts it ends at the
    deadline with the --max-time error, not a calibration later."""
    import psutil

    import fit.forward

    monkeypatch.setattr(fit.forward, "_calibration_task", _slow_task)
    case = default_case().with_overrides(SMALL)
    curve = synthetic_curve(case, 1e-6, n_points=50, noise=0.0, seed=0)
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    started = time.perf_counter()
    with pytest.raises(CaseError, match="--max-time"):
        fit_curves(case, [curve], {"material.E": None},
                   FitSettings(n_starts=1, workers=2, max_time=0.5))
    assert time.perf_counter() - started < 20
    assert not _children_started_since(before)


def test_the_frozen_grid_keeps_the_edge_grid_the_solver_chose(monkeypatch):
    """At a large Tabor parameter the solver's automatic grid follows the contact edge;
    a frozen ``dr`` would switch that off (a graded grid that cannot carry the jumps),
    so the frozen grid is the choice of the edge grid itself."""
    import types

    import fit.forward
    from fit.forward import Drive, frozen_grid
    from halfspace.grids import uses_edge_grid

    case = default_case().with_overrides({"material.E_inf": 1e7, "material.E_0": 1e8})
    assert uses_edge_grid(case) and not uses_edge_grid(case.with_overrides({"numerics.dr": 1e-10}))
    drive = Drive(np.array([0.0, 12e-3, 24e-3]), np.array([10e-9, -2e-9, 10e-9]))
    edge = {"grid": "edge", "dr_min_m": 2e-11, "r_max_m": 3e-6, "pressure_order": 1}
    monkeypatch.setattr(fit.forward, "_solve_path",
                        lambda *a, **k: (types.SimpleNamespace(settings=edge), 0.0))
    assert frozen_grid(case, drive, 0.0) == {"numerics.grid": "edge"}
    graded = {"dr_min_m": 2e-11, "r_max_m": 3e-6, "pressure_order": 2}
    monkeypatch.setattr(fit.forward, "_solve_path",
                        lambda *a, **k: (types.SimpleNamespace(settings=graded), 0.0))
    assert frozen_grid(case, drive, 0.0) == {"numerics.dr": 4e-11, "numerics.r_max": 3e-6,
                                             "numerics.pressure_order": 2}
