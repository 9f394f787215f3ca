"""Curve differences of two runs on one branch (helpers of :mod:`compare.metrics`).

Each branch is resampled onto the union of both runs' h0 samples inside
the range both cover (linear interpolation: exact for piecewise linear
data), and the differences are taken outside the jump windows of
:mod:`compare.jump_windows` (with the jumps aligned past a jump out).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare.jump_windows import JumpWindow
from compare.metric_types import Metric, undefined
from vecontact.drive import APPROACH, RETRACT
from vecontact.result import Result

__all__ = ["BRANCHES", "branch_curve", "common_axis", "curve_metrics"]

BRANCHES = (APPROACH, RETRACT)


def branch_curve(result: Result, branch: str, attr: str) -> tuple[np.ndarray, np.ndarray]:
    """``(h0, values)`` of one branch, sorted by h0 (stable for ties), m."""
    mask = result.on_branch(branch)
    h0 = result.h0[mask]
    y = np.asarray(getattr(result, attr), dtype=float)[mask]
    order = np.argsort(h0, kind="stable")
    return h0[order], y[order]


def common_axis(x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Union of two sample sets inside their overlap (empty if none)."""
    if len(x_a) == 0 or len(x_b) == 0:
        return np.empty(0)
    lo, hi = max(x_a.min(), x_b.min()), min(x_a.max(), x_b.max())
    if not hi > lo:
        return np.empty(0)
    x = np.union1d(x_a, x_b)
    return x[(x >= lo) & (x <= hi)]


@dataclass(frozen=True)
class _Difference:
    """One branch on the common axis: raw and off-jump differences."""

    x: np.ndarray
    raw: np.ndarray  # test - ref at every sample
    off: np.ndarray  # test - ref with the jumps aligned past a jump-out window
    keep: np.ndarray  # outside every jump window (and the aligned test covers x)
    windows: list[JumpWindow]

    def window_at(self, i: int) -> JumpWindow | None:
        return next((w for w in self.windows if w.contains(self.x[i : i + 1])[0]), None)


def _branch_difference(test: Result, ref: Result, branch: str, attr: str,
                       windows: list[JumpWindow] = ()) -> _Difference | None:
    """Differences on the common axis of one branch, or None."""
    xa, ya = branch_curve(test, branch, attr)
    xb, yb = branch_curve(ref, branch, attr)
    x = common_axis(xa, xb)
    if len(x) < 2:
        return None
    vb = np.interp(x, xb, yb)
    raw = np.interp(x, xa, ya) - vb
    off, keep = raw.copy(), np.ones(len(x), dtype=bool)
    mine = [w for w in windows if w.branch == branch]
    for w in mine:
        keep &= ~w.contains(x)
        if w.align is not None:
            past = w.past(x)
            shifted = x[past] + w.align
            off[past] = np.interp(shifted, xa, ya) - vb[past]
            keep[np.flatnonzero(past)[(shifted < xa[0]) | (shifted > xa[-1])]] = False
    return _Difference(x, raw, off, keep, mine)


def _rms(x: np.ndarray, d: np.ndarray, keep: np.ndarray | None = None) -> tuple[float, float]:
    """``(RMS, h0 span)`` over the intervals with both ends kept."""
    both = np.ones(len(x) - 1, dtype=bool) if keep is None else keep[:-1] & keep[1:]
    dx = np.diff(x) * both
    span = float(dx.sum())
    if span <= 0:
        return float("nan"), 0.0
    return float(np.sqrt(np.sum(0.5 * (d[:-1] ** 2 + d[1:] ** 2) * dx) / span)), span


def curve_metrics(test: Result, ref: Result, attr: str, key: str, scale: float | None,
                   rms: bool, windows: list[JumpWindow]) -> list[Metric]:
    """Per-branch and overall max (and RMS) of |test - ref| for one field.

    Relative to ``scale`` (unit ``""``) or, when it is None, absolute in m.
    Outside the jump ``windows``; ``<key>_max_raw`` over every sample.
    """
    unit = "" if scale else "m"
    norm = scale or 1.0
    out, worst, where, sq, span = [], None, "", 0.0, 0.0
    raw, raw_where, excluded = None, "", []
    for branch in BRANCHES:
        names = [f"{key}_max_{branch}"] + ([f"{key}_rms_{branch}"] if rms else [])
        diff = _branch_difference(test, ref, branch, attr, windows)
        if diff is None:
            out += [undefined(n, f"no common h0 range on the {branch} branch", unit) for n in names]
            continue
        x = diff.x
        note = f"h0 {x[0] * 1e9:.3g} .. {x[-1] * 1e9:.3g} nm"
        if diff.windows:
            shown = [w.describe() for w in diff.windows]
            excluded += shown
            note += "; outside the " + ", ".join(shown)
        k = int(np.argmax(np.abs(diff.raw)))
        if raw is None or abs(diff.raw[k]) > raw:
            w = diff.window_at(k)
            raw = float(abs(diff.raw[k]))
            raw_where = f"largest at h0 = {x[k] * 1e9:.3g} nm, " + (
                f"in the {w.describe()}" if w is not None else f"off the jumps ({branch})")
        if not diff.keep.any():
            out += [undefined(n, f"{note}: nothing outside the jump windows", unit) for n in names]
            continue
        d = np.where(diff.keep, diff.off, 0.0)
        k = int(np.argmax(np.abs(d)))
        big = float(abs(d[k]))
        out.append(Metric(names[0], big / norm, unit, absolute=big, reference=scale,
                          note=f"{note}; largest at h0 = {x[k] * 1e9:.3g} nm"))
        if worst is None or big > worst:
            worst, where = big, f"largest at h0 = {x[k] * 1e9:.3g} nm ({branch})"
        if rms:
            r, s = _rms(x, diff.off, diff.keep)
            out.append(Metric(names[1], r / norm, unit, absolute=r, reference=scale, note=note))
            sq += r * r * s
            span += s
    head_names = [f"{key}_max"] + ([f"{key}_rms"] if rms else [])
    if worst is None:
        why = "the runs share no h0 range" if raw is None else "nothing outside the jump windows"
        head = [undefined(n, why, unit) for n in head_names]
    else:
        off = "; outside the " + ", ".join(excluded) if excluded else ""
        head = [Metric(head_names[0], worst / norm, unit, absolute=worst, reference=scale,
                       note=where + off)]
        if rms:
            r = float(np.sqrt(sq / span))
            head.append(Metric(head_names[1], r / norm, unit, absolute=r, reference=scale,
                               note="h0-average over both branches" + off))
    if raw is not None:
        head.append(Metric(f"{key}_max_raw", raw / norm, unit, absolute=raw, reference=scale,
                           note=raw_where))
    else:
        head.append(undefined(f"{key}_max_raw", "the runs share no h0 range", unit))
    return head + out
