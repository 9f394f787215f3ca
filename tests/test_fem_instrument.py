"""FEM with a cantilever and under load control, against the half-space.

R_s = 2 um, A = 1e-20 J, E = 1 GPa (Tabor mu ~ 0.5). Without a spring the
two solvers differ here by 0.07 % in the static pull-off (FEM 9.2433 nN
at its trajectory minimum, half-space 9.2498 nN): the finite sphere and
its holder. The same difference, within 0.2 %, must come out under load
control and on a soft cantilever; the FEM lands its jumps by its own
method (marching h0 with its globalized fixed-h0 solves).
"""

from __future__ import annotations

import functools

import pytest

from vecontact.case import load_case
from vecontact.observables import pull_off_force
from vecontact.run import run_case

BASE = {"geometry": {"radius": 2e-6}, "material": {"E": 1e9},
        "forces": {"hamaker": 1e-20, "z0": 0.5e-9}}
#: FEM - half-space pull-off at this size without a spring is -0.07 %
MODEL_DIFFERENCE = 2e-3


def _plain(value):
    """Hashable cache keys (tuples) back to the case file's tables and lists."""
    if isinstance(value, tuple) and value and all(isinstance(v, tuple) and len(v) == 2
                                                  and isinstance(v[0], str) for v in value):
        return {k: _plain(v) for k, v in value}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


@functools.cache
def both(**over):
    case = load_case(None, {**BASE, **{key: _plain(v) for key, v in over.items()}})
    return run_case(case, "halfspace"), run_case(case, "fem")


def test_fem_load_control_pull_off_matches_halfspace():
    hs, fe = both(drive=(("kind", "load"), ("points", ((0, 2e-8), (1, -1e-7)))))
    assert fe.diagnostics["broke_off"] and [j.kind for j in fe.jumps] == ["out"]
    assert pull_off_force(fe) == pytest.approx(pull_off_force(hs), rel=MODEL_DIFFERENCE)
    assert fe.force[0] == pytest.approx(2e-8, rel=1e-6)  # the first load, held exactly
    assert fe.contact_radius[-1] == pytest.approx(hs.contact_radius[-1], rel=0.02)


def test_fem_soft_cantilever_jumps_and_pull_off_match_halfspace():
    k = 0.1
    hs, fe = both(drive=(("kind", "path"), ("points", ((0, 8e-9), (1, -3e-9), (2, 1.0e-7)))),
                  cantilever=(("spring_constant", k),))
    assert [j.kind for j in fe.jumps] == [j.kind for j in hs.jumps] == ["in", "out"]
    h_star = (1e-20 * 2e-6 / (3 * k)) ** (1 / 3)
    assert fe.jumps[0].h0 == pytest.approx(h_star, rel=2e-3)  # E = 1 GPa bulges a little
    assert fe.jumps[0].base == pytest.approx(hs.jumps[0].base, rel=2e-3)
    assert pull_off_force(fe) == pytest.approx(pull_off_force(hs), rel=MODEL_DIFFERENCE)
    assert fe.jumps[1].base == pytest.approx(hs.jumps[1].base, rel=MODEL_DIFFERENCE)
    # base = h0 - F/k along the whole FEM trajectory
    assert fe.base == pytest.approx(fe.h0 - fe.force / k)


def test_fem_static_drive_with_a_cantilever_jumps_in_where_the_halfspace_does():
    hs, fe = both(drive=(("kind", "static"), ("start", 12e-9), ("turn", -3e-9)),
                  cantilever=(("spring_constant", 0.1),))
    assert [j.kind for j in fe.jumps] == [j.kind for j in hs.jumps] == ["in"]
    # measured: base 6.0798 (FEM) vs 6.0840 nm (half-space): -0.07 %, the model difference
    assert fe.jumps[0].base == pytest.approx(hs.jumps[0].base, rel=MODEL_DIFFERENCE)
    assert fe.force.max() == pytest.approx(hs.force.max(), rel=0.02)


@pytest.mark.parametrize("solver", ["halfspace", "fem"])
def test_a_base_that_starts_below_the_lever_jump_in_is_one_clear_failure(solver):
    """Case 3 on a 1 N/m lever from Z = 10 nm: the probe has snapped in before (the rigid
    sphere jumps in at Z = 1.5 (A R / 3k)^(1/3) = 10.40 nm), so no free state starts the run:
    a SolverError naming drive.start and the estimate, never an internal exception."""
    from forces import lever_jump_in_base
    from vecontact.case import default_case
    from vecontact.errors import SolverError

    case = default_case().with_overrides({"cantilever.spring_constant": 1.0})
    estimate = lever_jump_in_base(case.radius, case.forces.hamaker, 1.0)
    assert case.drive.start < estimate
    with pytest.raises(SolverError) as err:
        run_case(case, solver)
    message = str(err.value)
    assert f"{solver}: no stable start" in message and "drive.start" in message
    assert f"Z = {estimate * 1e9:.3g} nm" in message


def test_the_lever_jump_in_estimate_is_where_the_half_space_jumps_in():
    """From Z = 12.5 nm the half space (E = 1 GPa relaxed: a slight bulge) jumps in at the
    estimate within 0.5 % (measured 10.4065 nm against 10.4004 nm)."""
    from forces import lever_jump_in_base
    from vecontact.case import default_case

    case = default_case().with_overrides({"cantilever.spring_constant": 1.0,
                                          "drive.start": 12.5e-9, "drive.turn": -2e-9})
    (jump,) = [j for j in run_case(case, "halfspace").jumps if j.kind == "in"]
    assert jump.base == pytest.approx(lever_jump_in_base(case.radius, case.forces.hamaker, 1.0),
                                      rel=5e-3)
