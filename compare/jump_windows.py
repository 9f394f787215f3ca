"""Where two runs' curves cannot be compared point by point: at the jumps.

At a jump out of contact the force (and the central deformation) falls
almost vertically in h0, so two runs whose jumps are a few hundredths of
a nm apart differ there by a large share of the pull-off force although
their curves agree everywhere else: the difference measures the jump
shift (a metric of its own, ``jump_*_shift``), not the curves. The curve
metrics of :mod:`compare.metrics` are therefore taken outside a window
around each jump, and the raw maximum is kept beside them, labelled.

Window: on the branch a jump happens on, the h0 range from the first
start to the last end of the transition of either run (``Jump.h0`` ..
``Jump.h0_end``), widened by :data:`JUMP_WINDOW` z0 on each side. The
widening covers the square-root approach to the fold, where the shift
still dominates the difference.

After a jump out that both runs make, the free sphere recovers
viscoelastically from the contact it just left, so its state depends on
the time since the jump: two runs that jump a little apart keep differing
by (recovery rate) x (time shift) over several relaxation times, however
wide the window. Past the window, the test curve is therefore compared
with its jump aligned on the reference's (test h0 shifted by the jump
shift). Not after a jump in: in contact the state follows the drive, and
a shift there would create a difference of (contact stiffness) x (shift).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vecontact.drive import RETRACT
from vecontact.result import Jump, Result

__all__ = ["JUMP_WINDOW", "JumpWindow", "jump_windows"]

#: half-width added on each side of a jump's transition, in z0
JUMP_WINDOW = 1.0


@dataclass(frozen=True)
class JumpWindow:
    """An h0 range of one branch excluded from the curve metrics (m).

    ``align``: test h0 shift (test jump h0 - reference jump h0) applied
    past the window (in the direction of the drive), or None.
    """

    branch: str
    kind: str
    lo: float
    hi: float
    align: float | None = None

    def contains(self, x: np.ndarray) -> np.ndarray:
        return (x >= self.lo) & (x <= self.hi)

    def past(self, x: np.ndarray) -> np.ndarray:
        """Samples after the window in the direction the branch is driven."""
        return x > self.hi if self.branch == RETRACT else x < self.lo

    def describe(self) -> str:
        aligned = "; jumps aligned past it" if self.align is not None else ""
        return (f"jump-{self.kind} window ({self.branch}, h0 {self.lo * 1e9:.3g} .. "
                f"{self.hi * 1e9:.3g} nm{aligned})")


def _branch_of(result: Result, jump: Jump) -> str:
    i = int(np.clip(np.searchsorted(result.t, jump.t), 0, len(result.t) - 1))
    return str(result.branch[i])


def jump_windows(test: Result, reference: Result, *, width: float = JUMP_WINDOW) -> list[JumpWindow]:
    """The windows around the jumps of either run, one per branch and kind.

    Parameters
    ----------
    test, reference : Result
        The two runs (same case).
    width : float
        Widening on each side, in z0 of the reference case.
    """
    margin = width * reference.case.forces.z0
    out = []
    for kind in ("in", "out"):
        spans: dict[str, list[float]] = {}
        for result in (test, reference):
            for j in result.jumps:
                if j.kind == kind:
                    spans.setdefault(_branch_of(result, j), []).extend((j.h0, j.h0_end))
        first_a = next((j for j in test.jumps if j.kind == kind), None)
        first_b = next((j for j in reference.jumps if j.kind == kind), None)
        for branch, ends in spans.items():
            align = None
            if kind == "out" and first_a is not None and first_b is not None \
                    and _branch_of(test, first_a) == _branch_of(reference, first_b) == branch:
                align = first_a.h0 - first_b.h0
            out.append(JumpWindow(branch, kind, min(ends) - margin, max(ends) + margin, align))
    return out
