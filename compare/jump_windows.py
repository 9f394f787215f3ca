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

Small spheres often let go (or make contact) without a jump: the contact
radius falls to zero continuously, but so steeply in h0 (the central gap
opening 2-4x faster than the drive) that the same shift argument holds. A
run's *transitions* (:func:`transitions`) are therefore its jumps plus, on a
branch without a jump of that kind, each steep continuous loss (retract) or
formation (approach) of contact: the step where the contact radius reaches
or leaves zero, if the central gap moves faster than :data:`SNAP_SLOPE`
times the drive within the window margin of it. Windows, the alignment past
a separation and the shift metrics use transitions, not only jumps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vecontact.drive import APPROACH, RETRACT
from vecontact.observables import CONTACT_GAP_FACTOR
from vecontact.result import Jump, Result

__all__ = ["JUMP_WINDOW", "SNAP_SLOPE", "JumpWindow", "Transition", "jump_windows", "transitions"]

#: half-width added on each side of a jump's transition, in z0
JUMP_WINDOW = 1.0
#: a continuous loss or formation of contact is a transition when the central
#: gap moves faster than this many times the drive near it. A free sphere's
#: gap follows the drive (slope 1) and a contact holds it (slope 0); a sphere
#: recovering from a contact it left moves slightly faster than the drive
#: (the 5 um case 3 run: up to 2.0, 1 nm past the separation, against 3.1 at it)
SNAP_SLOPE = 2.5


@dataclass(frozen=True)
class Transition:
    """A jump, or a steep continuous loss/formation of contact (m, s).

    ``h0`` .. ``h0_end``: where it starts and ends on its branch (for a
    continuous one, the last step in contact and the first out of it, or
    the reverse on approach). ``at``: its position for the shift metric,
    the start of a jump or, for a continuous one, the h0 where the central
    gap crosses the contact level 1.1 z0 (linear between the two steps).
    """

    kind: str  # "in" | "out"
    branch: str
    t: float
    h0: float
    h0_end: float
    continuous: bool
    at: float

    @property
    def name(self) -> str:
        what = {"out": "separation", "in": "contact"} if self.continuous else {
            "out": "jump-out", "in": "jump-in"}
        return what[self.kind]


def transitions(result: Result, *, width: float = JUMP_WINDOW) -> list[Transition]:
    """The jumps of ``result`` plus its steep continuous separations and contacts.

    A continuous one is reported on a branch where the run has no jump of
    that kind (retract: contact lost, approach: contact made), when the
    central gap moves faster than :data:`SNAP_SLOPE` times the drive
    within ``width`` z0 of it.
    """
    out = [Transition(j.kind, _branch_of(result, j), j.t, j.h0, j.h0_end, False, j.h0)
           for j in result.jumps]
    have = {(tr.kind, tr.branch) for tr in out}
    margin = width * result.case.forces.z0
    touching = result.contact_radius > 0
    for kind, branch in (("out", RETRACT), ("in", APPROACH)):
        if (kind, branch) in have:
            continue
        idx = np.flatnonzero(result.on_branch(branch))
        if len(idx) < 2:
            continue
        lost = touching[idx[:-1]] & ~touching[idx[1:]]
        made = ~touching[idx[:-1]] & touching[idx[1:]]
        dh0 = np.diff(result.h0[idx])
        slope = np.divide(np.diff(result.h_center[idx]), dh0, out=np.zeros(len(dh0)),
                          where=dh0 != 0)
        for k in np.flatnonzero(lost if kind == "out" else made):
            i, j = idx[k], idx[k + 1]
            near = np.abs(result.h0[idx[:-1]] - 0.5 * (result.h0[i] + result.h0[j])) <= margin
            if np.any(slope[near] > SNAP_SLOPE):
                hc_i, hc_j = result.h_center[i], result.h_center[j]
                level = CONTACT_GAP_FACTOR * result.case.forces.z0
                frac = np.clip((level - hc_i) / (hc_j - hc_i), 0.0, 1.0) if hc_j != hc_i else 0.5
                at = float(result.h0[i] + frac * (result.h0[j] - result.h0[i]))
                out.append(Transition(kind, branch, float(result.t[i]), float(result.h0[i]),
                                      float(result.h0[j]), True, at))
    return sorted(out, key=lambda tr: tr.t)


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
    name: str = ""  # "jump-out", "separation", ... (default: jump-<kind>)

    def contains(self, x: np.ndarray) -> np.ndarray:
        return (x >= self.lo) & (x <= self.hi)

    def past(self, x: np.ndarray) -> np.ndarray:
        """Samples after the window in the direction the branch is driven."""
        return x > self.hi if self.branch == RETRACT else x < self.lo

    def describe(self) -> str:
        aligned = "; aligned past it" if self.align is not None else ""
        return (f"{self.name or 'jump-' + self.kind} window ({self.branch}, h0 "
                f"{self.lo * 1e9:.3g} .. {self.hi * 1e9:.3g} nm{aligned})")


def _branch_of(result: Result, jump: Jump) -> str:
    i = int(np.clip(np.searchsorted(result.t, jump.t), 0, len(result.t) - 1))
    return str(result.branch[i])


def jump_windows(test: Result, reference: Result, *, width: float = JUMP_WINDOW) -> list[JumpWindow]:
    """The windows around the transitions of either run, one per branch and kind.

    Parameters
    ----------
    test, reference : Result
        The two runs (same case).
    width : float
        Widening on each side, in z0 of the reference case.
    """
    margin = width * reference.case.forces.z0
    tr_test, tr_ref = transitions(test, width=width), transitions(reference, width=width)
    out = []
    for kind in ("in", "out"):
        spans: dict[str, list[float]] = {}
        names: dict[str, set[str]] = {}
        for trs in (tr_test, tr_ref):
            for tr in trs:
                if tr.kind == kind:
                    spans.setdefault(tr.branch, []).extend((tr.h0, tr.h0_end))
                    names.setdefault(tr.branch, set()).add(tr.name)
        first_a = next((tr for tr in tr_test if tr.kind == kind), None)
        first_b = next((tr for tr in tr_ref if tr.kind == kind), None)
        for branch, ends in spans.items():
            align = None
            if kind == "out" and first_a is not None and first_b is not None \
                    and first_a.branch == first_b.branch == branch:
                align = first_a.h0 - first_b.h0
            out.append(JumpWindow(branch, kind, min(ends) - margin, max(ends) + margin, align,
                                  "/".join(sorted(names[branch]))))
    return out
