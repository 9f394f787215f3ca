"""Curve metrics at the jumps: a shifted jump is judged by its shift, not by the curves.

Two synthetic runs with the same curves relative to their own jump, one
jumping out of contact 0.03 nm later: the force then differs by about
the whole pull-off force between the two jump positions (the raw
maximum). Before the jump the force approaches the fold as a square root
(as at a real jump out), so the shift still shows near it: the window's
margin is what leaves it out. The post-jump recovery is a function of the
distance past each run's own jump, so it agrees only with the jumps
aligned.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from foundation_helpers import NM, synthetic_result

from compare.jump_windows import JUMP_WINDOW, SNAP_SLOPE, jump_windows, transitions
from compare.metrics import compare_results
from compare.verdicts import FORCE_MAX_TOL, U0_TOL, case_verdicts
from vecontact.observables import pull_off_force
from vecontact.result import Jump

Z0 = 0.5 * NM
JUMP_OUT = 4 * NM
#: the test run jumps this much later: three samples of the 0.01 nm grid, so
#: the aligned comparison is exact
SHIFT = 0.03 * NM
TENSION = 1e-7  # N, the pull-off force scale
RECOVERY = 1 * NM  # h0 scale of the free recovery after the jump


def _fold(before: np.ndarray) -> np.ndarray:
    """Force at ``before`` (m) ahead of the jump: a square root into the fold."""
    return -TENSION * (1 - 0.5 * np.sqrt(np.clip(before, 0.0, None) / (10 * NM)))


def _run(jump_out: float, approach_offset: float = 0.0):
    base = synthetic_result(profiles=False)
    retract = base.on_branch("retract")
    h0 = base.h0
    stuck = retract & (h0 <= jump_out)
    past = np.clip(h0 - jump_out, 0.0, None)
    force = np.where(retract, np.where(stuck, _fold(jump_out - h0),
                                       -0.01 * TENSION * np.exp(-past / RECOVERY)),
                     base.force + approach_offset)
    u0 = np.where(retract, 2 * NM * np.where(stuck, 1.0, np.exp(-past / RECOVERY)), base.u0)
    i = int(np.flatnonzero(stuck)[-1])
    jump = Jump(kind="out", t=float(base.t[i]), h0=float(h0[i]), h0_end=float(h0[i + 1]),
                force_before=float(force[i]), force_after=float(force[i + 1]),
                h_center_before=Z0, h_center_after=3 * Z0)
    return dataclasses.replace(base, force=force, u0=u0, jumps=(jump,))


@pytest.fixture(scope="module")
def shifted():
    ref = _run(JUMP_OUT)
    test = _run(JUMP_OUT + SHIFT, approach_offset=2e-9)
    return test, ref, compare_results(test, ref, test_label="half-space", reference_label="FEM")


def test_the_raw_maximum_is_the_jump_shift_and_is_labelled_as_such(shifted):
    test, ref, cmp = shifted
    raw = cmp["force_max_raw"]
    # between the two jump positions one run is stuck, the other free
    assert raw.value > 0.9 and raw.value > 5 * FORCE_MAX_TOL
    assert "in the jump-out window (retract" in raw.note
    assert cmp["jump_out_shift"].value == pytest.approx(SHIFT, rel=1e-6)
    assert cmp["u0_max_raw"].value > U0_TOL / 4


def test_off_the_jumps_only_the_real_difference_remains(shifted):
    test, ref, cmp = shifted
    p = pull_off_force(ref)
    # the approach offset is the largest difference outside the window
    assert cmp.value("force_max") == pytest.approx(2e-9 / p, rel=1e-9)
    # on retract only the fold's tail outside the margin remains: 0.34 % of the
    # pull-off (1.6 % one sample before the jump, without the margin)
    retract = ref.on_branch("retract")
    outside = retract & (ref.h0 < ref.jumps[0].h0 - JUMP_WINDOW * Z0)
    h0 = ref.h0[outside]
    tail = np.max(np.abs(_fold(JUMP_OUT + SHIFT - h0) - _fold(JUMP_OUT - h0))) / p
    assert cmp.value("force_max_retract") == pytest.approx(tail, rel=1e-6)
    assert tail < 0.005
    assert cmp.value("force_rms_retract") < tail
    # the recovery after the jump agrees with the jumps aligned (0.036 nm without)
    assert cmp.value("u0_max_retract") == pytest.approx(0.0, abs=1e-18)
    assert cmp.value("u0_max") == pytest.approx(0.0, abs=1e-18)


def test_the_verdicts_judge_the_curves_off_the_jumps_and_quote_the_raw_maximum(shifted):
    _, _, cmp = shifted
    verdicts = {v.label: v for v in case_verdicts(cmp)}
    force = verdicts["force curve (max off the jumps, of pull-off)"]
    assert force.outcome == "agrees"
    assert "raw maximum over every sample is" in force.sentence
    assert "jump-out window" in force.sentence
    assert verdicts["jump out of contact (h0 shift)"].outcome == "agrees"


def _jump(result, kind: str, h0: float, branch: str) -> Jump:
    i = int(np.flatnonzero(result.on_branch(branch))[0]) + 1
    return Jump(kind=kind, t=float(result.t[i]), h0=h0, h0_end=h0 + 0.05 * NM, force_before=0.0,
                force_after=0.0, h_center_before=3 * Z0, h_center_after=Z0)


def test_windows_span_both_runs_jumps_and_only_a_jump_out_is_aligned():
    base = synthetic_result(profiles=False)
    ref = dataclasses.replace(base, jumps=(_jump(base, "in", 2.1 * NM, "approach"),
                                           _jump(base, "out", 4.0 * NM, "retract")))
    test = dataclasses.replace(base, jumps=(_jump(base, "in", 2.0 * NM, "approach"),
                                            _jump(base, "out", 4.03 * NM, "retract")))
    windows = {w.kind: w for w in jump_windows(test, ref)}
    margin = JUMP_WINDOW * Z0
    assert windows["in"].branch == "approach" and windows["out"].branch == "retract"
    assert (windows["in"].lo, windows["in"].hi) == pytest.approx((2.0 * NM - margin,
                                                                  2.15 * NM + margin))
    assert (windows["out"].lo, windows["out"].hi) == pytest.approx((4.0 * NM - margin,
                                                                    4.08 * NM + margin))
    # in contact the state follows the drive: no alignment after a jump in
    assert windows["in"].align is None
    assert windows["out"].align == pytest.approx(0.03 * NM)
    # a jump that only one run makes still gets its window, without alignment
    lone = jump_windows(dataclasses.replace(test, jumps=test.jumps[:1]), ref)
    assert {w.kind: w.align for w in lone} == {"in": None, "out": None}


#: the gap opens this many times faster than the drive while the contact lets go
STEEP = 3.0


def _separating(at: float, slope: float):
    """A run that loses contact on retract without a jump, at h0 = ``at`` (m).

    Everything on the retract branch is a function of the distance past the
    point ``s = h0 - at``: in contact the central gap is 0.9 z0, then it opens
    ``slope`` times faster than the drive over 0.3 nm, then follows the drive.
    The force falls with it, near-vertically, from the pull-off to almost zero.
    """
    base = synthetic_result(profiles=False)
    retract = base.on_branch("retract")
    s = base.h0 - at
    ramp = np.clip(s, 0.0, 0.3 * NM)
    gap = 0.9 * Z0 + slope * ramp + np.clip(s - 0.3 * NM, 0.0, None)
    force = -TENSION * (1 - 0.9 * ramp / (0.3 * NM)) * np.where(s < 0, 1 + 0.1 * s / NM, 1.0)
    h_center = np.where(retract, gap, base.h0 + 2 * NM)
    contact = np.where(h_center < 1.1 * Z0, 1e-8, 0.0)
    return dataclasses.replace(base, h_center=h_center, u0=base.h0 - h_center,
                               force=np.where(retract, force, base.force),
                               contact_radius=contact, jumps=())


def test_a_steep_continuous_separation_is_windowed_and_judged_by_its_shift():
    ref = _separating(JUMP_OUT, STEEP)
    test = _separating(JUMP_OUT + SHIFT, STEEP)
    cmp = compare_results(test, ref, test_label="half-space", reference_label="FEM")
    # the steep force (0.9 of the pull-off over 0.3 nm) turns the 0.03 nm shift
    # into 9 % of the pull-off, near the 10 % tolerance...
    raw = cmp["force_max_raw"]
    assert raw.value == pytest.approx(0.09, rel=1e-6) and raw.value > 0.5 * FORCE_MAX_TOL
    assert "in the separation window (retract" in raw.note
    # ...but off the window, with the separations aligned past it, only the
    # in-contact slope (0.1 of the pull-off per nm) times the shift is left
    assert cmp.value("force_max") == pytest.approx(0.1 * SHIFT / NM, rel=1e-6)
    # the shift is where the gap crosses the contact level 1.1 z0: the same
    # point of both runs' curves, so exactly SHIFT
    shift = cmp["jump_out_shift"]
    assert shift.value == pytest.approx(SHIFT, rel=1e-6) and "separation" in shift.note


def test_a_gentle_separation_is_not_a_transition():
    """Slower than SNAP_SLOPE x the drive, a shift shows as a curve difference, as it should."""
    ref = _separating(JUMP_OUT, 0.5 * SNAP_SLOPE)
    test = _separating(JUMP_OUT + SHIFT, 0.5 * SNAP_SLOPE)
    assert transitions(ref) == [] and jump_windows(test, ref) == []
    cmp = compare_results(test, ref)
    assert cmp["jump_out_shift"].status == "n/a"
    # the shift times the force slope: 0.03 nm x 0.9 of the pull-off per 0.3 nm
    assert cmp.value("force_max") == cmp.value("force_max_raw") == pytest.approx(0.09, rel=1e-6)
