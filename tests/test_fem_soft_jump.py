"""A soft elastic sphere jumps into contact and pulls off at the JKR force.

At E = 1e8 Pa (R_s = 10 um, A = 1e-19 J, z0 = 0.5 nm) the Tabor number is
12.7: the jump in spreads the contact from 0 to some 400 nm within one
step, which the FEM crosses on the jump rungs of its step ladder with a
long trust-region path (fem.step_control.JUMP_ITERATIONS). On the retract
the smallest force is the JKR pull-off 1.5 pi R w, w = A / (16 pi z0^2):
a property of the energy balance at the contact edge, not of the modulus.
"""

from __future__ import annotations

from fem.solver import solve
from forces import jkr_pull_off
from vecontact.case import load_case

#: pull-off / JKR of the half-space static solution at Tabor number 12.7
#: (the half-space static table, docs/halfspace.md)
HALFSPACE_RATIO = 1.0043


def test_soft_elastic_sphere_jumps_in_and_pulls_off_at_jkr():
    # a short static drive through the jump in (h0 = 3.94 nm) and back past the
    # force minimum of the retract (JKR: delta = -4.9 nm; the FEM's at h0 = 5.26 nm);
    # a twice coarser drive step and a gap tolerance of 0.1 keep the test fast (the pull-off
    # at gap_tol 0.05 and 0.1: 1.0258 of JKR at both; 47 s and 40 s of CPU)
    case = load_case(None, {
        "material.E": 1e8, "drive.kind": "static", "drive.start": 6.0e-9,
        "drive.turn": 3.85e-9, "fem.max_drive_step": 0.25e-9, "fem.gap_tol": 0.1})
    res = solve(case)
    ins = [j for j in res.jumps if j.kind == "in"]
    assert len(ins) == 1
    # the JKR-like jump: from no contact to hundreds of nm in one step (JKR at
    # delta = 0: a^3 = 2 pi w R^2 / E*, E* = E / 2: a = 464 nm)
    assert res.contact_radius.max() > 300e-9
    z0 = case.forces.z0
    assert ins[0].h_center_before > 4 * z0 and ins[0].h_center_after < 1.5 * z0
    jkr = jkr_pull_off(case.radius, case.work_of_adhesion)
    pull_off = -float(res.force.min())
    # 3.5 %: the half-space static solution at this Tabor number is HALFSPACE_RATIO;
    # the FEM's 2 nm pole elements are 13x the adhesive zone (0.15 nm at E = 1e8)
    # and overestimate the pull-off (measured 1.0258 of JKR, 2.1 % above the half
    # space, at drive steps of 0.25 nm); the finite sphere adds less
    # (the stiff case agrees with the half space within its step error)
    assert abs(pull_off / jkr - HALFSPACE_RATIO) < 0.035
