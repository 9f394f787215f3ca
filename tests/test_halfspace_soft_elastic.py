"""An elastic body on a timed drive through its jump in at a large Tabor parameter.

Case 3 geometry (R = 10 um, A = 1e-19 J, z0 = 0.5 nm) with an elastic
E = 1e6 Pa: Tabor mu ~ 273, the regime of soft cells and gels. Time plays
no role for an elastic body, so the timed path must follow the static
equilibrium curve (traced in the contact radius with the edge pinned):
the same jump in and the same contact branch. Newton at fixed h0 cannot
serve this contact (its edge is a near-null mode whose discrete
eigenvalue has the wrong sign); the stepper solves its steps by pinned
solves instead.
"""

import numpy as np

import halfspace
from vecontact.case import Case

HIGH, LOW = 16e-9, 12e-9  # m: across the static jump in at 14.61 nm
SPEED = 1e-6  # m/s


def soft_case(drive: dict) -> Case:
    return Case.from_dict({"geometry": {"radius": 10e-6},
                           "forces": {"hamaker": 1e-19, "z0": 0.5e-9},
                           "material": {"E": 1e6}, "drive": drive})


def test_timed_elastic_drive_follows_the_static_curve_through_the_jump_in():
    """Measured: the timed path's last state out of contact at 14.60991 nm
    against the static fold at 14.61032 nm (8e-4 z0; the timed jump is
    located to a step at the floor); in contact the force within 6.9e-4
    and the contact radius within 2.5e-4 of the static curve. The two use
    different edge grids (the static curve resolves the crack-tip field
    more finely), so the bounds are 3x the measured differences: 5e-3 z0
    for the jump, 2e-3 and 1e-3 on the branch.
    """
    timed = halfspace.solve(soft_case({"kind": "path",
                                       "points": [[0.0, HIGH], [(HIGH - LOW) / SPEED, LOW]]}))
    static = halfspace.solve(soft_case({"kind": "static", "start": HIGH, "turn": LOW}))
    assert [j.kind for j in static.jumps] == ["in"]
    inside = timed.contact_radius > 0
    assert inside[-1] and not inside[0]
    assert np.all(np.diff(inside.astype(int)) >= 0)  # one jump in, no jump out
    z0 = 0.5e-9
    assert abs(timed.h0[~inside][-1] - static.jumps[0].h0) < 5e-3 * z0
    on = (static.branch == "approach") & (static.contact_radius > 0)
    order = np.argsort(static.h0[on])
    h0 = timed.h0[inside]
    force = np.interp(h0, static.h0[on][order], static.force[on][order])
    radius = np.interp(h0, static.h0[on][order], static.contact_radius[on][order])
    assert np.abs(timed.force[inside] / force - 1).max() < 2e-3
    assert np.abs(timed.contact_radius[inside] / radius - 1).max() < 1e-3
    assert np.all(np.isfinite(timed.force))
