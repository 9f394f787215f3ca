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
from fit.forward import FitStopped, ForwardRunner, drive_for, model_force, with_lead_in
from fit.synthetic import synthetic_curve
from vecontact.case import default_case
from vecontact.errors import NoRelaxedStart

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


def test_a_batch_past_the_deadline_is_not_waited_for(monkeypatch):
    """The fit's --max-time: a batch still running at the deadline is stopped, its worker
    processes terminated, instead of ending the fit one batch late."""
    import psutil

    import fit.forward

    monkeypatch.setattr(fit.forward, "_task", _slow_task)
    started = time.perf_counter()
    runner = ForwardRunner(2, deadline=started + 0.5)
    with pytest.raises(FitStopped) as stop:
        runner.run([(None, None, 0.0, None)] * 2)
    assert stop.value.reason == "time limit"
    assert time.perf_counter() - started < 20  # not the 60 s of the runs
    alive = [p for p in psutil.Process().children(recursive=True) if p.is_running()
             and p.status() != psutil.STATUS_ZOMBIE]
    assert not alive, alive
