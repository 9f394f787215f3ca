"""An honest remaining-time estimate for the progress bar (issue 9).

A solver reports the completed fraction of its drive (the contract of
:mod:`vecontact.solvers`, rule 5), and may add whether the surfaces are
in contact (:func:`report`). The cost of a unit of drive is not constant
along a run: out of contact the steps are cheap and long, the jump into
contact takes many tiny steps, in contact the steps grow again. A rate of
drive fraction per second therefore lies, by factors of 3 to 25 measured
(bench/bench_eta.py). :class:`EtaEstimator` instead

- counts work in *calls* (one accepted step of the half-space or FEM
  stepper, one run of ``compare``): the remaining number of calls is
  predicted from the current step (a median of the drive fraction per call)
  and from the trend of the step since the current phase began (the call
  count grows like a power ``q <= 1`` of the drive covered, fitted on the
  two halves of the phase), never below what the largest step seen so far
  would need;
- times a call by the median of the recent calls (a jump or a refactorization
  is one slow call that must not set the pace) and, for the upper end, by the
  mean over the phase (which does count such calls);
- restarts its learning when the contact state changes, and before the
  first contact gives only a lower bound: the contact phase is costlier and
  its cost is not known until it is seen;
- says what it does not know: the two predictions make a range; a range
  wider than ``max_spread`` is shown as ``?``, a narrow one as one number.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Eta", "EtaEstimator", "format_seconds", "report"]

#: calls of a phase needed before it predicts anything
MIN_CALLS = 4
#: recent calls whose medians give the current step and time per call
WINDOW = 16
#: a range at most this wide (high / low) is shown as one number
TIGHT = 1.5
#: a range wider than this (high / low) is shown as unknown
MAX_SPREAD = 4.0
#: bounds of the fitted exponent q of calls ~ (drive covered)^q: q = 1 is a
#: constant step; q < 0.2 would be a step growing faster than any seen in
#: the measured runs (in contact q is about 0.5), so it is not extrapolated
Q_RANGE = (0.2, 1.0)


def report(progress: Callable[..., None] | None, fraction: float, **detail) -> None:
    """Call ``progress(fraction)``, adding ``detail`` if the callback takes it.

    A callback takes keyword details when it has a true attribute
    ``takes_detail`` (the bar of :func:`vecontact.cli.progress_for` does);
    any other callback gets the fraction only, as rule 5 of
    :mod:`vecontact.solvers` has always said. Details known today:
    ``contact`` (bool, the surfaces are in contact).
    """
    if progress is None:
        return
    if detail and getattr(progress, "takes_detail", False):
        progress(fraction, **detail)
    else:
        progress(fraction)


def format_seconds(seconds: float) -> str:
    """``"42s"``, ``"3:07"`` or ``"1:02:03"`` (rounded up to a whole second)."""
    s = int(math.ceil(max(seconds, 0.0)))
    if s < 60:
        return f"{s}s"
    m, s = divmod(s, 60)
    if m < 60:
        return f"{m}:{s:02d}"
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


@dataclass(frozen=True)
class Eta:
    """A remaining-time estimate, s.

    ``low`` and ``high`` bracket the remaining wall time (both None when
    nothing can be said yet); with ``bound`` only ``low`` is meant: the
    remaining time is at least ``low``.
    """

    low: float | None
    high: float | None
    bound: bool = False

    @property
    def known(self) -> bool:
        """Whether the range is narrow enough to be shown (see :meth:`text`)."""
        if self.low is None:
            return False
        if self.bound:
            return True
        return self.high is not None and self.high <= MAX_SPREAD * max(self.low, 1e-9)

    @property
    def value(self) -> float | None:
        """One number for a narrow range (the geometric mean), else None."""
        if not self.known or self.bound:
            return None
        if self.high > TIGHT * max(self.low, 1e-9):
            return None
        return math.sqrt(self.low * self.high)

    def text(self) -> str:
        """``"12s"``, ``"5s-12s"``, ``">=3s"`` or ``"?"``."""
        if not self.known:
            return "?"
        if self.bound:
            return ">=" + format_seconds(self.low)
        value = self.value
        if value is not None:
            return format_seconds(value)
        lo, hi = format_seconds(self.low), format_seconds(self.high)
        return lo if lo == hi else f"{lo}-{hi}"


UNKNOWN = Eta(None, None)


class EtaEstimator:
    """Remaining wall time of a run from its progress reports.

    Feed it with :meth:`update` at every report, ask :meth:`estimate`
    when the display refreshes. The history is kept as flat lists (one
    float per report, a few thousand in a long run); an update is an append,
    an estimate is O(``WINDOW`` log ``WINDOW``) plus one bisection.

    Parameters
    ----------
    clock
        Wall clock (s); tests pass their own.
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter):
        self.clock = clock
        self.t: list[float] = []  # wall time of each report, s
        self.f: list[float] = []  # drive fraction of each report
        self.start = 0  # first report of the current phase
        self.contact: bool | None = None  # phase of the last report (None: not told)
        self.seen_contact = False
        self.max_step = 0.0  # largest fraction per call seen

    def update(self, fraction: float, *, contact: bool | None = None,
               now: float | None = None) -> None:
        """Record a report: drive fraction (clipped to [0, 1], kept
        non-decreasing) and, if the solver tells, whether in contact."""
        now = self.clock() if now is None else now
        fraction = min(max(float(fraction), self.f[-1] if self.f else 0.0), 1.0)
        if self.f:
            self.max_step = max(self.max_step, fraction - self.f[-1])
        if contact is not None:
            contact = bool(contact)
            if self.contact is not None and contact != self.contact:
                self.start = len(self.t)  # a new phase: its cost is learnt afresh
            self.contact = contact
            self.seen_contact |= contact
        self.t.append(now)
        self.f.append(fraction)

    def estimate(self) -> Eta:
        """The remaining wall time (s) after the last report."""
        if not self.f:
            return UNKNOWN
        f1 = self.f[-1]
        if f1 >= 1.0:
            return Eta(0.0, 0.0)
        s, i = self.start, len(self.f) - 1
        n = i - s
        if n < MIN_CALLS:
            return UNKNOWN
        lo_k = max(s, i - WINDOW)
        dt = sorted(self.t[k + 1] - self.t[k] for k in range(lo_k, i))
        df = sorted(self.f[k + 1] - self.f[k] for k in range(lo_k, i))
        cost, step = dt[len(dt) // 2], df[len(df) // 2]
        if step <= 0.0:  # the recent calls did not advance the drive
            return UNKNOWN
        cost_mean = (self.t[i] - self.t[s]) / n
        flat = (1.0 - f1) / step
        covered = f1 - self.f[s]
        half = s + n // 2
        covered_half = self.f[half] - self.f[s]
        q = 1.0
        if 0.0 < covered_half < covered:
            q = math.log(n / (half - s)) / math.log(covered / covered_half)
            q = min(max(q, Q_RANGE[0]), Q_RANGE[1])
        trend = n * (((1.0 - self.f[s]) / covered) ** q - 1.0) if covered > 0 else flat
        trend = max(trend, (1.0 - f1) / self.max_step)
        low = min(flat, trend) * cost
        high = max(flat, trend) * max(cost, cost_mean)
        if self.contact is False and not self.seen_contact:
            return Eta(low, None, bound=True)
        return Eta(low, high)
