"""FEM-setting studies at a fixed case: Poisson ratio and holder, relaxation.

The half-space model has no Poisson ratio, holder or relaxation mode: its
prediction is the same for every row (one run), so every difference in
these tables is a model error that the half-space cannot see.

- :func:`poisson_holder`: nu x holder (equatorial plate or glued cap).
- :func:`relaxation`: proportional (constant nu, which the correspondence
  principle maps exactly onto the half-space kernel) against shear-only
  relaxation (the bulk modulus does not relax), at a few nu; each shear
  row also gives the FEM's own shift from proportional relaxation.
"""

from __future__ import annotations

import time
from itertools import product

from compare.metrics import compare_results
from compare.runner import RunCache, SolverUnavailable
from compare.studies.common import METRIC_COLUMNS, METRIC_UNITS, Study, comparison_row, run_pair
from fem.settings import FemSettings
from vecontact.case import Case, default_case
from vecontact.errors import CaseError, SolverError

__all__ = [
    "DEFAULT_HOLDERS",
    "DEFAULT_POISSON",
    "DEFAULT_RELAXATION_POISSON",
    "REDUCED_POISSON",
    "poisson_holder",
    "relaxation",
]

DEFAULT_POISSON = (0.0, 0.15, 0.3, 0.4, 0.49)
REDUCED_POISSON = (0.0, 0.49)
#: holders worth studying; those the FEM does not offer are skipped with a note
DEFAULT_HOLDERS = ("equator", "cap")
DEFAULT_RELAXATION_POISSON = (0.3, 0.45)


def _new_study(name: str, title: str, keys: list[str], x: str | None, extra: list[str] = ()) -> Study:
    return Study(
        name=name, title=title, columns=[*keys, *METRIC_COLUMNS, *extra, "undefined"],
        units={**{k: "1" if k == "poisson" else "" for k in keys}, **METRIC_UNITS,
               **{k: "1" for k in extra}},
        x=x,
    )


def poisson_holder(
    case: Case | None = None, *, poissons=DEFAULT_POISSON, holders=DEFAULT_HOLDERS,
    cache: RunCache | None = None,
) -> Study:
    """Half-space error for each (holder, Poisson ratio) of the FEM body.

    Parameters
    ----------
    case : Case, optional
        The case (default: embedded); its ``[fem]`` poisson and holder
        are replaced row by row.
    poissons : sequence of float
        Poisson ratios in [0, 0.5).
    holders : sequence of str
        ``fem.holder`` values.
    cache : RunCache, optional
        Solvers and memoized runs.
    """
    case = case or default_case()
    cache = cache or RunCache()
    started = time.perf_counter()
    study = _new_study("poisson_holder", "Poisson ratio and holder of the FEM sphere",
                       ["holder", "poisson"], "poisson")
    if not cache.has("fem"):
        study.skipped = cache.missing_reason("fem")
        return study
    offered = []
    for holder in holders:
        try:
            FemSettings(holder=holder)
        except CaseError as exc:
            study.notes.append(f"holder {holder!r} not offered by the FEM ({exc})")
        else:
            offered.append(holder)
    for holder, nu in product(offered, poissons):
        variant = case.with_overrides({"fem.holder": holder, "fem.poisson": nu})
        try:
            pair = run_pair(cache, variant, f"holder {holder}, nu = {nu:g}", study)
        except SolverUnavailable as exc:
            study.skipped = str(exc)
            return study
        if pair is not None:
            study.rows.append({"holder": holder, "poisson": nu, **comparison_row(pair[2])})
    study.wall_time = time.perf_counter() - started
    return study


def relaxation(
    case: Case | None = None, *, poissons=DEFAULT_RELAXATION_POISSON, cache: RunCache | None = None,
) -> Study:
    """Proportional against shear-only relaxation of the FEM sphere.

    Extra columns of the shear rows: ``fem_shift_pull_off``,
    ``fem_shift_dissipation``, ``fem_shift_force_rms`` = FEM shear
    relative to FEM proportional at the same nu (what the half-space
    model cannot represent).
    """
    case = case or default_case()
    cache = cache or RunCache()
    started = time.perf_counter()
    shifts = ["fem_shift_pull_off", "fem_shift_dissipation", "fem_shift_force_rms"]
    study = _new_study("relaxation", "Proportional vs shear-only relaxation (FEM) against the half-space",
                       ["relaxation", "poisson"], "poisson", shifts)
    if not cache.has("fem"):
        study.skipped = cache.missing_reason("fem")
        return study
    if case.material.is_elastic:
        study.notes.append("the material is elastic: both relaxation modes are the same body")
    for nu in poissons:
        base = case.with_overrides({"fem.poisson": nu, "fem.relaxation": "proportional"})
        fems = {}
        for mode in ("proportional", "shear"):
            variant = base.with_overrides({"fem.relaxation": mode})
            try:
                pair = run_pair(cache, variant, f"{mode}, nu = {nu:g}", study)
            except SolverUnavailable as exc:
                study.skipped = str(exc)
                return study
            if pair is None:
                continue
            fems[mode] = pair[1]
            row = {"relaxation": mode, "poisson": nu, **comparison_row(pair[2])}
            if mode == "shear" and "proportional" in fems:
                try:
                    own = compare_results(pair[1], fems["proportional"])
                except (ValueError, SolverError) as exc:  # pragma: no cover - same case by construction
                    study.failures.append(f"shear vs proportional, nu = {nu:g}: {exc}")
                else:
                    row.update({f"fem_shift_{k}": own.value(k)
                                for k in ("pull_off", "dissipation", "force_rms")})
            study.rows.append(row)
    study.wall_time = time.perf_counter() - started
    return study
