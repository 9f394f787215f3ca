"""Step-size control of the viscoelastic stepping, and its per-run counters.

Model units (:mod:`halfspace.model`): time in the shortest creep time,
h0 in z0. The local error ``err`` of a step is the distance between the
Newton solution and the linear extrapolation of the two previous steps
(:mod:`halfspace.viscoelastic`); ``tol`` is its target. A step with
``err > 4 tol`` is redone smaller; an accepted one sets the next step by
the usual ``0.9 sqrt(tol / err)`` rule of a first-order error estimate
(the estimate is ``O(dt^2)``), within [0.3, 2] (and 0.5 after a restart
of the extrapolation: a corner or a jump). Steps that collapse toward a
fold leave the estimate and double until one crosses it
(:meth:`StepControl.near_fold`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["StepControl", "StepStats"]

#: a step is rejected when its error exceeds this many tolerances
REJECT_FACTOR = 4.0
#: first drive step (z0) when no fixed step is set
FIRST_DH0 = 0.02
#: after a failed Newton solve the step shrinks by this factor while it
#: moves h0 by more than MIN_DH0 (z0)
FAILURE_SHRINK = 0.25
#: smallest drive step (z0) the controller shrinks to: below it a failing
#: Newton jumps by continuation, and a large error estimate is accepted
MIN_DH0 = 1e-6
#: smallest step (model time: the shortest creep time) in a hold
MIN_DT = 1e-9
#: a drive step (z0) is next to a fold when it is at most FOLD_DH0 and has
#: collapsed to at most FOLD_COLLAPSE of the longest accepted step since the
#: last restart of the extrapolation (a step that starts small after a jump
#: or a corner and grows is not)
FOLD_DH0 = 1e3 * MIN_DH0
FOLD_COLLAPSE = 1e-2


@dataclass
class StepStats:
    """Counters of one stepping run (returned with its records)."""

    n_rejected: int = 0  #: steps redone (failed, too large an error, edge off the band)
    n_newton: int = 0  #: Newton iterations of the accepted steps
    n_continuation_jumps: int = 0  #: folds crossed by continuation
    n_continued_steps: int = 0  #: steps near a fold solved by continuation (no jump)
    n_pinned_steps: int = 0  #: steps in contact solved by pinned-edge solves (edge grid)
    n_failed_newton: int = 0  #: step solves that failed
    n_grid_moves: int = 0  #: states moved to another grid (edge grid)
    n_edge_misses: int = 0  #: steps redone because the edge left the band centre
    n_factorizations: int = 0  #: LU factorizations of the step Jacobian

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class StepControl:
    """The drive step ``dt`` (model time) along a piecewise-linear drive.

    Parameters
    ----------
    max_dh0
        Largest change of h0 per step (z0).
    fixed_dh0
        Fixed change of h0 per step (z0), or None for adaptive steps.
    dt
        The current step (model time).
    """

    max_dh0: float
    fixed_dh0: float | None
    dt: float
    #: longest accepted drive step (z0) since the last restart
    longest: float = 0.0
    #: the steps have collapsed toward a fold (:meth:`near_fold`)
    folding: bool = False

    @classmethod
    def start(cls, max_dh0: float, fixed_dh0: float | None, rate: float,
              t_end: float) -> StepControl:
        """The first step at the drive rate ``|dh0/dt|`` (z0 per model time)."""
        dt = (fixed_dh0 or FIRST_DH0) / rate if rate > 0 else t_end * 1e-4
        return cls(max_dh0, fixed_dh0, dt)

    @property
    def adaptive(self) -> bool:
        return self.fixed_dh0 is None

    def propose(self, rate: float, t: float, t_break: float) -> float:
        """The next step from ``t`` at the drive rate ``|dh0/dt|``.

        Capped to move h0 by at most ``max_dh0``; it lands on the next
        break ``t_break`` rather than leave a sliver before it.
        """
        cap = self.fixed_dh0 or self.max_dh0
        if self.fixed_dh0 is not None and rate > 0:
            self.dt = self.fixed_dh0 / rate
        elif rate > 0:
            self.dt = min(self.dt, cap / rate)
        if t_break - t < 1.2 * self.dt:
            self.dt = t_break - t  # land on the break, no sliver before it
        return self.dt

    def after_failure(self, rate: float) -> bool:
        """A failed step solve: shrink the step; False when too small to
        shrink (or fixed), so that the fold is crossed by a jump instead."""
        if self.dt * rate > MIN_DH0 and self.adaptive:
            self.dt *= FAILURE_SHRINK
            return True
        return False

    def at_floor(self, rate: float) -> bool:
        """Whether the step can shrink no further: it moves h0 by at most
        MIN_DH0 at the drive rate ``rate``, or, in a hold (rate 0), it is at
        most MIN_DT long. Without a floor a step whose error estimate does not
        vanish with dt (at a change of reference grid, say) shrank to dt = 0."""
        return self.dt * rate <= MIN_DH0 if rate > 0 else self.dt <= MIN_DT

    def near_fold(self, rate: float, possible: bool = True) -> bool:
        """Whether the next step at the drive ``rate`` is taken next to a fold
        (never where not ``possible``: the caller's condition).

        From the step that has collapsed to at most FOLD_DH0 and
        FOLD_COLLAPSE of the longest since the last restart, until the next
        restart (the jump) or until the steps, doubling (:meth:`accept`),
        are back to that longest (the collapse was no fold; leaving at
        FOLD_DH0 instead cost a failed Newton solve per 2e-3 z0 at mu 59,
        each collapse ending in the same fold mode). Next to a fold
        the error estimate does not size the steps: it grows as the distance
        to the fold shrinks, it is dominated there by the solution's error
        along the near-null mode of the fixed-h0 Jacobian (0.01-0.06 z0
        for steps of 1e-6 z0 at mu 59, against a target of 0.008 z0), and
        the steps it allows approach the fold without ever crossing it.
        """
        dh0 = self.dt * rate
        if not (possible and self.adaptive and rate > 0):
            self.folding = False
        elif self.folding:
            self.folding = dh0 < self.longest
        else:
            self.folding = dh0 <= FOLD_DH0 and dh0 <= FOLD_COLLAPSE * self.longest
        return self.folding

    def no_fold(self, rate: float) -> None:
        """Leave the fold mode of :meth:`near_fold` where continuation could
        not take the step: the collapse is measured again from this step."""
        self.folding, self.longest = False, self.dt * rate

    def too_large(self, err: float, tol: float, rate: float) -> bool:
        """Whether an adaptive step with error ``err`` must be redone (not at
        the floor, :meth:`at_floor`, where it is taken as it is)."""
        return self.adaptive and err > REJECT_FACTOR * tol and not self.at_floor(rate)

    def reject(self, err: float, tol: float) -> None:
        """Shrink the step after an error ``err`` above the tolerance."""
        self.dt *= max(0.2, 0.9 * math.sqrt(tol / err))

    def accept(self, err: float, tol: float, restart: bool, rate: float = 0.0) -> None:
        """Size the next step after an accepted one (``restart``: at a
        corner or after a jump, where the extrapolation starts over).

        The error estimate does not take a step of the drive ``rate`` below
        the floor (:meth:`at_floor`): close to a fold it grows as the
        distance to the fold shrinks, and steps sized by it alone approached
        the fold without ever crossing it (a soft SLS retract took thousands
        of steps within 1e-7 z0 of its jump out). At the floor the step
        crosses the fold and the failing Newton there jumps."""
        if not self.adaptive:
            return
        if restart:
            self.longest, self.folding = 0.0, False
        elif not self.folding:
            self.longest = max(self.longest, self.dt * rate)
        grow = (2.0 if self.folding or err == 0.0
                else min(2.0, max(0.3, 0.9 * math.sqrt(tol / err))))
        if restart:
            self.dt *= 0.5
        elif grow < 1.0 and rate > 0:
            self.dt = max(self.dt * grow, min(self.dt, MIN_DH0 / rate))
        else:
            self.dt *= grow
