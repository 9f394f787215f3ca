"""Finite-size study: the half-space error against contact radius / R_s.

The sphere radius R_s of the FEM body is varied over about two decades
at fixed material, forces and drive. The half-space model sees the same
case with the effective radius R = R_s (rigid flat counterface) or
R = R_s / 2 (identical sphere, mirror symmetry), docs/model.md §9. The
errors are tabulated against ``a / R_s`` (a = the largest contact radius
of the FEM run) and fitted with a power law ``|error| = C (a/R_s)^k``.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from compare.runner import RunCache, SolverUnavailable
from compare.studies.common import (
    METRIC_COLUMNS,
    METRIC_UNITS,
    Study,
    comparison_row,
    fit_power_law,
    run_pair,
)
from vecontact.case import Case, default_case

__all__ = ["DEFAULT_SPHERE_RADII", "FITTED_METRICS", "REDUCED_SPHERE_RADII", "finite_size",
           "sphere_case"]

log = logging.getLogger(__name__)

#: m: two decades around the published R = 10 um
DEFAULT_SPHERE_RADII = (1e-6, 2e-6, 5e-6, 10e-6, 20e-6, 50e-6, 100e-6)
REDUCED_SPHERE_RADII = (2e-6, 10e-6, 50e-6)
#: metrics whose trend against a/R_s is fitted
FITTED_METRICS = ("pull_off", "dissipation", "force_rms", "max_contact_radius")


def sphere_case(case: Case, sphere_radius: float) -> Case:
    """``case`` for a sphere of radius ``sphere_radius`` (m).

    Sets the effective radius implied by ``fem.counterface`` (R = R_s on
    a flat, R_s / 2 against an identical sphere); nothing else changes.
    """
    factor = 1.0 if case.fem.counterface == "flat" else 0.5
    overrides = {"geometry.radius": factor * sphere_radius}
    if case.fem.sphere_radius is not None:
        overrides["fem.sphere_radius"] = sphere_radius
    return case.with_overrides(overrides)


def finite_size(
    case: Case | None = None, *, sphere_radii=DEFAULT_SPHERE_RADII, cache: RunCache | None = None,
) -> Study:
    """Run the finite-size study.

    Parameters
    ----------
    case : Case, optional
        Material, forces, drive and FEM settings (default: the embedded
        case). Its radius is replaced by each sphere's.
    sphere_radii : sequence of float
        Sphere radii R_s, m.
    cache : RunCache, optional
        Solvers and memoized runs (default: the real solvers).

    Returns
    -------
    Study
        Rows per R_s with ``contact_radius_m``, ``a_over_Rs`` and the
        metric columns; ``fits[metric] = {exponent, prefactor}``.
    """
    case = case or default_case()
    cache = cache or RunCache()
    started = time.perf_counter()
    study = Study(
        name="finite_size", title="Finite size: half-space error against contact radius / R_s",
        columns=["sphere_radius_m", "radius_m", "contact_radius_m", "a_over_Rs",
                 *METRIC_COLUMNS, "undefined"],
        units={"sphere_radius_m": "m", "radius_m": "m", "contact_radius_m": "m", "a_over_Rs": "1",
               **METRIC_UNITS},
        x="a_over_Rs",
    )
    if not cache.has("fem"):
        study.skipped = cache.missing_reason("fem")
        return study
    for radius in sorted(sphere_radii):
        variant = sphere_case(case, radius)
        label = f"R_s = {radius * 1e6:g} um"
        try:
            pair = run_pair(cache, variant, label, study)
        except SolverUnavailable as exc:
            study.skipped = str(exc)
            return study
        if pair is None:
            continue
        _, fe, cmp = pair
        a = float(fe.contact_radius.max())
        study.rows.append({"sphere_radius_m": radius, "radius_m": variant.radius,
                           "contact_radius_m": a, "a_over_Rs": a / radius, **comparison_row(cmp)})
        log.info("finite size %s: pull-off error %s", label, cmp.value("pull_off"))
    x = study.column("a_over_Rs")
    for metric in FITTED_METRICS:
        fit = fit_power_law(x, study.column(metric))
        if fit is not None:
            study.fits[metric] = fit
            study.notes.append(
                f"{metric}: |error| ~ {fit['prefactor']:.3g} (a/R_s)^{fit['exponent']:.2f} "
                f"({fit['n_points']} points)"
            )
    if len(study.rows) and np.all(np.isnan(x)):
        study.notes.append("no run reached contact: a/R_s is undefined")
    study.wall_time = time.perf_counter() - started
    return study
