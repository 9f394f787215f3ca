"""Step-size control of both solvers: the steps land on the breaks and
landmarks, and grow and shrink within the stated bounds."""

from __future__ import annotations

import math

import pytest

from fem.step_control import MAX_LEVEL, StepLadder
from halfspace.step_control import StepControl


def test_fem_ladder_lands_on_the_landmark_after_rejections_and_growth():
    ladder = StepLadder(gap_tol=0.1)
    ladder.begin(1.0, 2.0, 4)
    times, changes = [], iter([0.5, 0.05, 0.05, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])
    while not ladder.done:
        t = ladder.next_time()
        change = next(changes)
        if not ladder.acceptable(change, shifted=0):
            assert ladder.reject()
            continue
        ladder.accept(change)
        times.append(t)
    assert times[-1] == 2.0  # exactly on the landmark
    assert times[0] == pytest.approx(1.125)  # the rejected quarter step halved
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    assert ladder.n_rejected == 1 and ladder.level == 0


def test_fem_ladder_stops_at_the_finest_rung():
    ladder = StepLadder(gap_tol=0.1)
    ladder.begin(0.0, 1.0, 1)
    for _ in range(MAX_LEVEL):
        assert ladder.reject()
    assert ladder.acceptable(10.0, shifted=0)  # the finest step is taken whatever it changes
    assert not ladder.reject()


def test_halfspace_control_lands_on_the_break_and_caps_the_drive_step():
    control = StepControl.start(max_dh0=0.5, fixed_dh0=None, rate=2.0, t_end=10.0)
    assert control.dt == pytest.approx(0.01)  # 0.02 z0 at 2 z0 per unit time
    control.dt = 1.0
    assert control.propose(2.0, 0.0, 10.0) == pytest.approx(0.25)  # h0 moves <= 0.5 z0
    # within 1.2 steps of the break: land on it, no sliver
    assert control.propose(2.0, 9.8, 10.0) == pytest.approx(0.2)


def test_halfspace_control_step_factors():
    control = StepControl(max_dh0=0.5, fixed_dh0=None, dt=1.0)
    assert not control.too_large(4.0, 1.0, 1.0) and control.too_large(4.01, 1.0, 1.0)
    # a step below MIN_DH0 of drive is accepted whatever its error
    tiny = StepControl(max_dh0=0.5, fixed_dh0=None, dt=1e-7)
    assert not tiny.too_large(100.0, 1.0, 1.0)
    # in a hold (no drive motion) the floor is a time: 1e-7 is still above it
    assert tiny.too_large(100.0, 1.0, 0.0)
    tiny.dt = 1e-10
    assert not tiny.too_large(100.0, 1.0, 0.0)
    control.reject(100.0, 1.0)
    assert control.dt == pytest.approx(0.2)  # at most five times smaller
    control.accept(0.0, 1.0, restart=False)
    assert control.dt == pytest.approx(0.4)  # at most twice larger
    control.accept(1.0, 1.0, restart=False)
    assert control.dt == pytest.approx(0.36)  # 0.9 sqrt(tol / err)
    control.accept(0.0, 1.0, restart=True)
    assert control.dt == pytest.approx(0.18)  # halved after a corner or a jump
    assert control.after_failure(rate=1.0) and control.dt == pytest.approx(0.045)
    control.dt = 1e-7
    assert not control.after_failure(rate=1.0)  # below 1e-6 z0: a jump, not a smaller step


def test_halfspace_fixed_steps_do_not_adapt():
    control = StepControl.start(max_dh0=0.5, fixed_dh0=0.1, rate=2.0, t_end=10.0)
    assert control.propose(4.0, 0.0, 10.0) == pytest.approx(0.025)
    control.accept(100.0, 1.0, restart=True)
    assert control.dt == pytest.approx(0.025) and not control.too_large(100.0, 1.0, 4.0)
    assert not control.after_failure(rate=4.0) and math.isclose(control.dt, 0.025)



def test_halfspace_steps_do_not_shrink_below_the_floor():
    """Close to a fold the error estimate grows as the distance to it shrinks;
    steps sized by it alone approached the fold forever (a soft SLS retract
    took thousands of steps within 1e-7 z0 of its jump out). An accepted
    step's error no longer takes the next one below the floor MIN_DH0, where
    a failing Newton jumps instead."""
    from halfspace.step_control import MIN_DH0

    control = StepControl.start(max_dh0=0.5, fixed_dh0=None, rate=2.0, t_end=10.0)
    for _ in range(40):  # error estimates of 100 tolerances: each accept shrinks 0.3x
        control.accept(100.0, 1.0, restart=False, rate=2.0)
    assert control.dt == pytest.approx(MIN_DH0 / 2.0)
    assert control.at_floor(2.0) and not control.too_large(100.0, 1.0, 2.0)
    assert not control.after_failure(rate=2.0)  # at the floor: a jump
    control.accept(0.0, 1.0, restart=False, rate=2.0)
    assert control.dt == pytest.approx(MIN_DH0)  # growth is unchanged
    # a step already below the floor (after a jump) is not raised by a large error
    control.dt = 0.1 * MIN_DH0
    control.accept(100.0, 1.0, restart=False, rate=2.0)
    assert control.dt == pytest.approx(0.1 * MIN_DH0)


def test_halfspace_fold_mode_starts_on_a_collapse_and_ends_at_the_jump():
    """Steps that collapse (error estimate) from long ones to below FOLD_DH0
    are taken next to a fold: they double whatever their error until the
    jump restarts the extrapolation, or until they are back to the longest
    step (no fold); steps that start small after a restart and grow are not."""
    from halfspace.step_control import FOLD_COLLAPSE, FOLD_DH0

    rate = 2.0
    control = StepControl(max_dh0=0.5, fixed_dh0=None, dt=0.1 / rate)
    control.accept(1.0, 1.0, restart=False, rate=rate)  # a step of 0.1 z0 taken
    assert control.longest == pytest.approx(0.1)
    while control.dt * rate > FOLD_DH0:
        assert not control.near_fold(rate)
        control.accept(100.0, 1.0, restart=False, rate=rate)  # the estimate collapses them
    assert control.dt * rate <= FOLD_COLLAPSE * control.longest
    assert not control.near_fold(rate, possible=False)  # a fixed grid, or no contact
    assert control.near_fold(rate)
    before = control.dt
    control.accept(100.0, 1.0, restart=False, rate=rate)
    assert control.dt == pytest.approx(2 * before)  # the error does not size them
    assert control.near_fold(rate) and control.longest == pytest.approx(0.1)
    control.accept(0.0, 1.0, restart=True, rate=rate)  # the jump
    assert not control.near_fold(rate) and control.longest == 0.0
    # after a restart the steps start small and grow: no fold
    control.dt = 1e-6 / rate
    control.accept(0.0, 1.0, restart=False, rate=rate)
    assert not control.near_fold(rate)
    # the doubling ends once the steps are back to the longest (no fold there)
    control.longest, control.folding, control.dt = 0.1, True, 0.06 / rate
    assert control.near_fold(rate)
    control.accept(0.0, 1.0, restart=False, rate=rate)
    assert not control.near_fold(rate)
