"""Verdict rules: when the half-space model "agrees" with the FEM.

Each rule is a named threshold on one metric of :mod:`compare.metrics`.
Relative metrics are fractions (0.01 = 1 %), lengths are in m, profile
differences in units of z0. The report prints this table of thresholds,
so a verdict can always be traced to its rule.

Curve and profile rules judge the differences off the jumps
(:mod:`compare.jump_windows`): at a jump a tiny shift of its position,
judged by the jump-shift rule, shows up as a large curve difference. The
verdict sentence still gives the raw maximum when it is larger, with
where it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare.metrics import Comparison
from compare.studies.common import Study

__all__ = [
    "CONTACT_RADIUS_TOL",
    "DISCRETIZATION_SHARE",
    "DISSIPATION_TOL",
    "FORCE_MAX_TOL",
    "FORCE_RMS_TOL",
    "JUMP_SHIFT_TOL",
    "PROFILE_TOL",
    "PULL_OFF_TOL",
    "RULES",
    "U0_TOL",
    "Rule",
    "Verdict",
    "case_verdicts",
    "study_verdicts",
]

#: pull-off force, relative
PULL_OFF_TOL = 0.01
#: dissipated energy (loop area), relative
DISSIPATION_TOL = 0.05
#: force curve, RMS over h0, relative to the pull-off force
FORCE_RMS_TOL = 0.02
#: force curve, largest difference, relative to the pull-off force
FORCE_MAX_TOL = 0.10
#: largest contact radius, relative
CONTACT_RADIUS_TOL = 0.02
#: central deformation, largest difference, m
U0_TOL = 0.1e-9
#: surface profiles at matched instants, largest gap difference, z0
PROFILE_TOL = 0.2
#: shift in h0 of a jump into or out of contact, m
JUMP_SHIFT_TOL = 0.1e-9
#: a discretization is "resolved" when its error is below this share of the rule
DISCRETIZATION_SHARE = 0.1


@dataclass(frozen=True)
class Rule:
    """Threshold on one metric; ``unit`` is "" (relative), "m" or "z0"."""

    metric: str
    label: str
    threshold: float
    unit: str = ""

    def format(self, value: float) -> str:
        if self.unit == "":
            return f"{100 * value:.3g} %"
        if self.unit == "m":
            return f"{value * 1e9:.3g} nm"
        return f"{value:.3g} z0"


RULES = (
    Rule("pull_off", "pull-off force", PULL_OFF_TOL),
    # a contact that holds at the end of the drive: its least force is no pull-off
    Rule("end_of_drive_force", "end-of-drive force (the contact holds)", PULL_OFF_TOL),
    Rule("dissipation", "dissipated energy", DISSIPATION_TOL),
    Rule("force_rms", "force curve (RMS off the jumps, of pull-off)", FORCE_RMS_TOL),
    Rule("force_max", "force curve (max off the jumps, of pull-off)", FORCE_MAX_TOL),
    Rule("max_contact_radius", "max contact radius", CONTACT_RADIUS_TOL),
    Rule("u0_max", "central deformation (max off the jumps)", U0_TOL, "m"),
    Rule("profile_max", "surface profiles (max off the jumps)", PROFILE_TOL, "z0"),
    Rule("jump_in_shift", "jump into contact (h0 shift)", JUMP_SHIFT_TOL, "m"),
    Rule("jump_out_shift", "jump out of contact (h0 shift)", JUMP_SHIFT_TOL, "m"),
)
_BY_METRIC = {r.metric: r for r in RULES}


@dataclass(frozen=True)
class Verdict:
    """One plain-language verdict: ``outcome`` is agrees/differs/undefined/n/a."""

    scope: str
    label: str
    value: str
    threshold: str
    outcome: str
    sentence: str

    def as_row(self) -> list[str]:
        return [self.scope, self.label, self.value, self.threshold, self.outcome, self.sentence]


def case_verdicts(cmp: Comparison, scope: str = "case") -> list[Verdict]:
    """One verdict per rule for a single half-space vs FEM comparison."""
    out = []
    for rule in RULES:
        m = cmp[rule.metric]
        limit = rule.format(rule.threshold)
        if m.value is None:
            outcome = "n/a" if m.status == "n/a" else "undefined"
            out.append(Verdict(scope, rule.label, "-", limit, outcome, f"{rule.label}: {m.note}"))
            continue
        ok = abs(m.value) <= rule.threshold
        signed = rule.metric in ("pull_off", "end_of_drive_force", "dissipation",
                                 "max_contact_radius") or "shift" in rule.metric
        if signed:
            how = f"is {rule.format(abs(m.value))} {'above' if m.value > 0 else 'below'} the {cmp.reference}"
        else:
            how = f"differs by {rule.format(abs(m.value))} from the {cmp.reference}"
        sentence = f"half-space {rule.label} {how} ({'within' if ok else 'outside'} the {limit} threshold)"
        raw = cmp.metrics.get(f"{rule.metric}_raw")
        if raw is not None and raw.defined and abs(raw.value) > abs(m.value) * (1 + 1e-9):
            sentence += (f"; the raw maximum over every sample is {rule.format(abs(raw.value))}, "
                         f"{raw.note}")
        out.append(Verdict(scope, rule.label, rule.format(m.value), limit,
                           "agrees" if ok else "differs", sentence))
    return out


#: the size studies: scope, size column, its symbol, unit and scale for the sentences
_SIZES = {"finite_size": ("finite size", "sphere_radius_m", "R_s", "um", 1e6),
          "thickness": ("thickness", "thickness_m", "t", "nm", 1e9)}


def _size_verdict(study: Study, rule: Rule) -> Verdict | None:
    """"within X for R_s >= Y" (or t >= Y): the smallest size from which all larger agree."""
    scope, column, symbol, unit, scale = _SIZES[study.name]
    rs = study.column(column)
    v = study.column(rule.metric)
    ok = np.isfinite(v)
    if not ok.any():
        return None
    rs, v = rs[ok], np.abs(v[ok])
    order = np.argsort(rs)
    rs, v = rs[order], v[order]
    limit = rule.format(rule.threshold)
    good = v <= rule.threshold
    tail = np.flatnonzero(~good)
    worst = f"{rule.format(v.max())} at {symbol} = {rs[np.argmax(v)] * scale:.4g} {unit}"
    if not len(tail):
        return Verdict(scope, rule.label, worst, limit, "agrees",
                       f"half-space {rule.label} within {limit} at every {symbol} studied "
                       f"({rs[0] * scale:.4g}-{rs[-1] * scale:.4g} {unit})")
    if tail[-1] == len(rs) - 1:
        return Verdict(scope, rule.label, worst, limit, "differs",
                       f"half-space {rule.label} not within {limit} even at {symbol} = "
                       f"{rs[-1] * scale:.4g} {unit} ({rule.format(v[-1])})")
    start = rs[tail[-1] + 1]
    return Verdict(scope, rule.label, worst, limit, f"agrees for large {symbol}",
                   f"half-space {rule.label} within {limit} for {symbol} >= {start * scale:.4g} {unit}")


def _worst_verdict(study: Study, rule: Rule, scope: str, keys: tuple[str, ...]) -> Verdict | None:
    v = study.column(rule.metric)
    ok = np.isfinite(v)
    if not ok.any():
        return None
    i = int(np.nanargmax(np.where(ok, np.abs(v), -1)))
    where = ", ".join(f"{k} = {study.rows[i][k]}" for k in keys)
    limit = rule.format(rule.threshold)
    good = bool(np.all(np.abs(v[ok]) <= rule.threshold))
    sentence = (f"half-space {rule.label} {'within' if good else 'not within'} {limit} over all "
                f"{scope} variants; largest {rule.format(abs(v[i]))} at {where}")
    return Verdict(scope, rule.label, rule.format(v[i]), limit, "agrees" if good else "differs",
                   sentence)


def _convergence_verdicts(study: Study) -> list[Verdict]:
    out = []
    tol = {"pull_off_force_N": PULL_OFF_TOL, "dissipated_energy_J": DISSIPATION_TOL,
           "max_contact_radius_m": CONTACT_RADIUS_TOL}
    for name, per_q in study.fits.items():
        if name == "model error":
            continue
        for q, fit in per_q.items():
            err = fit.get("error_default")
            if err is None or not np.isfinite(err):
                continue
            limit = DISCRETIZATION_SHARE * tol[q]
            order = fit.get("order")
            tag = f", observed order {order:.2f}" if order is not None else ""
            outcome = "resolved" if err <= limit else "not resolved"
            how = fit.get("estimate", "against the finest level")
            out.append(Verdict("convergence", f"{name}: {q}", f"{100 * err:.3g} %",
                               f"{100 * limit:.3g} %", outcome,
                               f"{name}: {q} at the default setting {100 * err:.2g} % "
                               f"({how}){tag}: {outcome}"))
    return out


def study_verdicts(study: Study) -> list[Verdict]:
    """Verdicts of one study (empty when it was skipped or has no rows)."""
    if study.skipped or not study.rows:
        return []
    if study.name == "convergence":
        return _convergence_verdicts(study)
    rules = [_BY_METRIC[k] for k in ("pull_off", "end_of_drive_force", "dissipation", "force_rms",
                                     "max_contact_radius")]
    out = []
    for rule in rules:
        if study.name in _SIZES:
            v = _size_verdict(study, rule)
        elif study.name == "poisson_holder":
            v = _worst_verdict(study, rule, "Poisson/holder", ("holder", "poisson"))
        else:
            v = _worst_verdict(study, rule, "relaxation", ("relaxation", "poisson"))
        if v is not None:
            out.append(v)
    return out
