"""An elastic body on a timed drive through its jumps at a large Tabor parameter.

Case 3 geometry (R = 10 um, A = 1e-19 J, z0 = 0.5 nm) with an elastic
E = 1e7 Pa: Tabor mu ~ 59, where the contact grows to ~1 um against an
edge zone of ~4 pm. Time plays no role for an elastic body, so a timed
loop must follow the static equilibrium curve (traced in the contact
radius with the edge pinned): the same jump in, the same contact branch,
the same pull-off and jump out. Newton at fixed h0 cannot serve this
contact (its edge is a near-null mode whose discrete eigenvalue has the
wrong sign); the stepper solves those steps by pinned solves and lands
the jump out on the state out of contact.
"""

import functools

import numpy as np

import halfspace
from vecontact.case import Case
from vecontact.observables import pull_off_force

Z0 = 0.5e-9
START, TURN = 9e-9, 5e-9  # m: the static jump in is at 7.567 nm, the jump out at 47.77 nm


def soft_case(drive: dict) -> Case:
    return Case.from_dict({"geometry": {"radius": 10e-6},
                           "forces": {"hamaker": 1e-19, "z0": Z0},
                           "material": {"E": 1e7}, "drive": drive})


@functools.cache
def loops():
    retract = {"start": START, "turn": TURN, "retract": "until_separated"}
    timed = halfspace.solve(soft_case({"kind": "triangle", "speed": 1e-6, **retract}))
    static = halfspace.solve(soft_case({"kind": "static", **retract}))
    return timed, static


def test_timed_loop_jumps_where_the_static_curve_does():
    """Measured: the last timed state out of contact at 7.56659 nm against
    the static fold at 7.56685 nm (5e-4 z0; the timed jump is located to a
    step at the floor); jump out at 47.7800 against 47.7676 nm (0.025 z0:
    the timed fold is found by steps whose error estimate is off next to
    the fold); pull-off 375.35 against 375.13 nN (5.8e-4). The two use
    different edge grids (the static curve resolves the crack-tip field
    more finely), which is the difference in force. Bounds: 3-4x those.
    """
    timed, static = loops()
    assert [j.kind for j in static.jumps] == ["in", "out"]
    assert [j.kind for j in timed.jumps] == ["in", "out"]
    inside = timed.contact_radius > 0
    first_in = int(np.argmax(inside))
    assert abs(timed.h0[first_in - 1] - static.jumps[0].h0) < 2e-3 * Z0
    assert abs(timed.jumps[1].h0 - static.jumps[1].h0) < 0.1 * Z0
    assert abs(pull_off_force(timed) / pull_off_force(static) - 1) < 2e-3
    assert not inside[-1]  # separated at the end


def test_timed_contact_branch_is_the_static_one():
    """In contact, on the approach and the retract, at the same contact
    radius (the static curve is a smooth graph over it, also next to the
    fold, where interpolating in h0 is not): the timed force within 7.0e-4
    of the static one and h0 within 0.075 z0 (measured). Bounds 2e-3 and
    0.2 z0 (the edge grids differ: a systematic, not a scatter)."""
    timed, static = loops()
    for branch in ("approach", "retract"):
        mine = (timed.branch == branch) & (timed.contact_radius > 0)
        on = (static.branch == branch) & (static.contact_radius > 0)
        radius = static.contact_radius[on]
        order = np.argsort(radius)
        a = timed.contact_radius[mine]
        inner = (a > radius.min()) & (a < radius.max())
        assert inner.sum() > 10
        force = np.interp(a, radius[order], static.force[on][order])
        h0 = np.interp(a, radius[order], static.h0[on][order])
        assert np.abs(timed.force[mine][inner] / force[inner] - 1).max() < 2e-3
        assert np.abs(timed.h0[mine][inner] - h0[inner]).max() < 0.2 * Z0
