"""Differences between two Results of the same case (issue 4, item 1).

Pure functions: no solver is run here. SI units in, SI units out.

Every curve metric is computed branch by branch (approach, retract) on a
common h0 axis: the union of both runs' h0 samples inside the range both
cover, with each run linearly interpolated onto it. Exact for data that
are piecewise linear between the samples, so known differences come back
exactly.

Conventions
-----------
- ``test`` is the approximation being judged (the half-space model),
  ``reference`` the yardstick (the FEM); differences are ``test -
  reference``.
- Force differences are relative to the reference pull-off force (or to
  the largest reference |F| when it has none). The RMS is the h0-average
  ``sqrt(int dF^2 dh0 / int dh0)``, independent of the step density.
- Curve metrics (max, RMS, per branch) and the profile metric are taken
  outside the windows of :mod:`compare.jump_windows` around each jump
  (after a jump out with the jumps aligned), where a small jump shift,
  judged by ``jump_*_shift``, would otherwise dominate.
  ``<key>_max_raw`` keeps the maximum over every sample and its note says
  when it lies in a jump window.
- A comparison that cannot be made (one run jumps, the other does not; no
  retract branch; no profiles at matching instants) has ``value = None``
  and ``status = "undefined"`` with the reason in ``note``; a comparison
  that does not apply to either run (no jump in either) has
  ``status = "n/a"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from compare.jump_windows import JumpWindow, jump_windows
from vecontact.drive import APPROACH, RETRACT
from vecontact.observables import dissipated_energy, pull_off_force
from vecontact.result import Result

__all__ = [
    "BRANCHES",
    "PROFILE_ZONE_GAP",
    "Comparison",
    "Metric",
    "branch_curve",
    "common_axis",
    "compare_results",
]

BRANCHES = (APPROACH, RETRACT)
#: profiles are compared where the reference gap is below this many z0
PROFILE_ZONE_GAP = 20.0
#: two profiles are "at matched times" when their h0 differ by less than
#: this fraction of z0 (and they are on the same branch)
PROFILE_MATCH = 1e-3


@dataclass(frozen=True)
class Metric:
    """One difference between two runs.

    Attributes
    ----------
    name : str
        Key, e.g. ``"pull_off"``, ``"force_max_retract"``.
    value : float or None
        The headline number in ``unit`` (``""`` = a fraction), or None.
    unit : str
        ``""`` (relative), ``"m"`` (lengths) or ``"z0"``.
    absolute : float or None
        The signed or largest absolute difference, SI.
    reference : float or None
        The reference value a relative difference is taken against, SI.
    status : str
        ``"ok"``, ``"undefined"`` (cannot be compared) or ``"n/a"``.
    note : str
        Why a metric is undefined, or what it was measured against.
    """

    name: str
    value: float | None
    unit: str = ""
    absolute: float | None = None
    reference: float | None = None
    status: str = "ok"
    note: str = ""

    @property
    def defined(self) -> bool:
        return self.value is not None

    def to_dict(self) -> dict:
        return {
            "metric": self.name, "value": self.value, "unit": self.unit,
            "absolute": self.absolute, "reference": self.reference,
            "status": self.status, "note": self.note,
        }


@dataclass(frozen=True)
class Comparison:
    """All metrics of one test run against one reference run."""

    test: str
    reference: str
    metrics: dict[str, Metric] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Metric:
        return self.metrics[name]

    def value(self, name: str) -> float | None:
        return self.metrics[name].value

    def rows(self) -> list[dict]:
        """One dict per metric (for a CSV table)."""
        return [m.to_dict() for m in self.metrics.values()]


def _undefined(name: str, note: str, unit: str = "", status: str = "undefined") -> Metric:
    return Metric(name, None, unit, status=status, note=note)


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


def _curve_metrics(test: Result, ref: Result, attr: str, key: str, scale: float | None,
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
            out += [_undefined(n, f"no common h0 range on the {branch} branch", unit) for n in names]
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
            out += [_undefined(n, f"{note}: nothing outside the jump windows", unit) for n in names]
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
        head = [_undefined(n, why, unit) for n in head_names]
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
        head.append(_undefined(f"{key}_max_raw", "the runs share no h0 range", unit))
    return head + out


def _relative(name: str, a: float | None, b: float | None, what: str) -> Metric:
    if a is None or b is None:
        missing = "test" if a is None else "reference"
        return _undefined(name, f"no {what} in the {missing} run")
    if b == 0:
        return _undefined(name, f"the reference {what} is zero")
    return Metric(name, (a - b) / b, "", absolute=a - b, reference=b)


def _jump_metrics(test: Result, ref: Result, labels: tuple[str, str]) -> list[Metric]:
    out = []
    for kind in ("in", "out"):
        name = f"jump_{kind}_shift"
        ja = [j for j in test.jumps if j.kind == kind]
        jb = [j for j in ref.jumps if j.kind == kind]
        if not ja and not jb:
            out.append(_undefined(name, f"no jump {kind} in either run", "m", status="n/a"))
            continue
        if not ja or not jb:
            who, other = (labels[0], labels[1]) if ja else (labels[1], labels[0])
            at = (ja or jb)[0].h0
            out.append(_undefined(name, f"{who} jumps {kind} at h0 = {at * 1e9:.4g} nm, "
                                        f"{other} does not", "m"))
            continue
        shift = ja[0].h0 - jb[0].h0
        note = f"at h0 = {jb[0].h0 * 1e9:.4g} nm (reference)"
        if len(ja) != len(jb):
            note += f"; {len(ja)} vs {len(jb)} jumps {kind}, first ones matched"
        out.append(Metric(name, shift, "m", absolute=shift, reference=jb[0].h0, note=note))
    return out


def _profile_metrics(test: Result, ref: Result, windows: list[JumpWindow]) -> list[Metric]:
    """``profile_max`` (matched profiles outside the jump windows) and ``profile_max_raw``."""
    pb = ref.profiles
    inside = np.zeros(0 if pb is None else len(pb), dtype=bool)
    for w in windows if pb is not None else ():
        inside |= (pb.branch == w.branch) & w.contains(pb.h0)
    off = _profile_metric(test, ref, skip=inside)
    raw = _profile_metric(test, ref, skip=None)
    raw = Metric("profile_max_raw", raw.value, raw.unit, raw.absolute, raw.reference, raw.status,
                 raw.note)
    if inside.any() and off.defined:
        off = Metric(off.name, off.value, off.unit, off.absolute, off.reference, off.status,
                     off.note + f"; {int(inside.sum())} profiles in jump windows left out")
    return [off, raw]


def _profile_metric(test: Result, ref: Result, skip: np.ndarray | None) -> Metric:
    name = "profile_max"
    pa, pb = test.profiles, ref.profiles
    if pa is None or pb is None or not len(pa) or not len(pb):
        return _undefined(name, "profiles missing in " + ("test" if not pa else "reference") + " run",
                          "z0")
    z0 = ref.case.forces.z0
    r_hi = min(pa.r[-1], pb.r[-1])
    keep = pb.r <= r_hi
    worst, n, at = 0.0, 0, None
    for k in range(len(pb)):
        if skip is not None and skip[k]:
            continue
        same = np.flatnonzero((pa.branch == pb.branch[k]) & (np.abs(pa.h0 - pb.h0[k]) < PROFILE_MATCH * z0))
        if not len(same):
            continue
        i = same[0]
        ga = np.interp(pb.r[keep], pa.r, pa.gap[i])
        gb = pb.gap[k][keep]
        zone = gb < PROFILE_ZONE_GAP * z0
        if not zone.any():
            zone = np.ones_like(gb, dtype=bool)
        d = float(np.max(np.abs(ga - gb)[zone]))
        n += 1
        if d >= worst:
            worst, at = d, (pb.branch[k], pb.h0[k])
    if not n:
        return _undefined(name, "no profiles at matching h0 and branch", "z0")
    note = f"{n} matched profiles; largest at h0 = {at[1] * 1e9:.3g} nm ({at[0]})"
    return Metric(name, worst / z0, "z0", absolute=worst, reference=z0, note=note)


def compare_results(
    test: Result, reference: Result, *, test_label: str | None = None,
    reference_label: str | None = None, check_case: bool = True,
) -> Comparison:
    """All metrics of ``test`` against ``reference`` (same physical case).

    Parameters
    ----------
    test, reference : Result
        The approximation (half-space) and the yardstick (FEM).
    test_label, reference_label : str, optional
        Names in notes; default ``solver/method``.
    check_case : bool
        Require equal geometry, forces, material and drive (numerics
        and FEM settings may differ).

    Returns
    -------
    Comparison
        Keys: ``force_max``, ``force_rms`` (and per branch),
        ``pull_off``, ``dissipation``, ``contact_radius_max`` (and per
        branch), ``max_contact_radius``, ``u0_max`` (m, and per branch),
        ``profile_max`` (z0), ``jump_in_shift``, ``jump_out_shift`` (m);
        curve and profile metrics off the jumps, each with a
        ``<key>_max_raw`` over every sample.
    """
    if check_case:
        da, db = test.case.to_dict(), reference.case.to_dict()
        for section in ("geometry", "forces", "material", "drive"):
            if da[section] != db[section]:
                raise ValueError(f"the two Results are of different cases ({section} differs)")
    labels = (test_label or f"{test.solver}/{test.method}",
              reference_label or f"{reference.solver}/{reference.method}")
    p_a, p_b = pull_off_force(test), pull_off_force(reference)
    f_scale = p_b if p_b else float(np.max(np.abs(reference.force))) or 1.0
    windows = jump_windows(test, reference)
    metrics: list[Metric] = []
    metrics += _curve_metrics(test, reference, "force", "force", f_scale, rms=True, windows=windows)
    metrics.append(_relative("pull_off", p_a, p_b, "pull-off force"))
    metrics.append(_relative("dissipation", dissipated_energy(test), dissipated_energy(reference),
                             "closed loop (dissipated energy)"))
    metrics += _curve_metrics(test, reference, "contact_radius", "contact_radius",
                              float(reference.contact_radius.max()) or None, rms=False,
                              windows=windows)
    metrics.append(_relative("max_contact_radius", float(test.contact_radius.max()),
                             float(reference.contact_radius.max()), "contact"))
    metrics += _curve_metrics(test, reference, "u0", "u0", None, rms=False, windows=windows)
    metrics += _profile_metrics(test, reference, windows)
    metrics += _jump_metrics(test, reference, labels)
    return Comparison(labels[0], labels[1], {m.name: m for m in metrics})
