"""Half-space limit: the FEM pull-off approaches the half-space solver's as R_s grows.

Case 3 material and forces (proportional relaxation, 1 um/s), a shorter
loop 6 nm -> -2 nm -> 6 nm. Observed here: FEM - half-space pull-off
-0.35 % at R_s = 0.5 um, -0.32 % at 2 um (and -0.12 % at 10 um on the full
case 3 loop, README).
"""

from __future__ import annotations

import pytest

from vecontact.case import default_case
from vecontact.observables import summary

halfspace = pytest.importorskip("halfspace")


@pytest.mark.slow
def test_pull_off_approaches_halfspace():
    import fem

    diffs = []
    for radius in (0.5e-6, 2e-6):
        case = default_case().with_overrides(
            {"geometry.radius": radius, "drive.turn": -2e-9, "drive.start": 6e-9})
        a = summary(fem.solve(case))["pull_off_force_N"]
        b = summary(halfspace.solve(case))["pull_off_force_N"]
        diffs.append(abs(a / b - 1))
    assert diffs[0] < 1e-2 and diffs[1] < 1e-2
    assert diffs[1] < diffs[0]
