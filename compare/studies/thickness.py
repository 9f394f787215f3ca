r"""Thickness study: the error of the half-space assumption on a layer on a rigid base.

The half-space solver runs the case on a layer of thickness t
(``[sample]``, the layer kernel of :mod:`halfspace.layer`) over a range
of t, and once with the plain half space (infinite thickness). The
layer run is the truth, the half space the assumption, and the errors
are tabulated against ``chi = sqrt(R delta) / t`` (delta the deepest
indentation ``-u0`` of the layer run) and ``a / t`` (a its largest
contact radius):

- ``apparent_E``: ``E_fit(layer) / E_fit(half space) - 1``, where
  ``E_fit`` is the modulus a half-space Hertz fit with a force offset,
  ``F = K delta^(3/2) + F_0`` with ``delta = -u0``, gives on the
  approach in contact (:func:`hertz_fit`). Dividing by the half space's
  own fit cancels what the Hertz form misses of the adhesive,
  viscoelastic half space, and leaves what the layer adds: positive for
  a layer that looks stiffer than its material (the bottom effect);
- ``pull_off``, ``dissipation`` (loop area), ``max_contact_radius`` and
  the other metrics of :func:`compare.metrics.compare_results` with the
  half space as the test and the layer as the reference
  (``(half space - layer) / layer``).

The published thin-layer corrections are evaluated on the same footing:
the Hertz fit of ``delta^(3/2) * factor(sqrt(R delta) / t)`` on the
layer run's own approach depths, for Dimitriadis et al. 2002 (chi <= 1,
the range of their series) and, for a bonded incompressible layer,
Garcia and Garcia 2018 (:mod:`compare.reference`). At a few thickness
points (``fem_chis``) the FEM layer body runs the same case, and the
layer kernel is compared with it (``fem_*`` columns: half-space layer
kernel minus FEM, relative to the FEM).

The error law: ``|error| = C chi^k`` fitted (log-log least squares, as
the finite-size study fits its law) on the rows with chi <= ``FIT_CHI_MAX``
(where the layer is a correction to the half space; beyond, the thin
layer's own scaling takes over), and the same against a/t.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from compare import reference as ref
from compare.metrics import compare_results
from compare.runner import RunCache, SolverUnavailable
from compare.studies.common import METRIC_COLUMNS, METRIC_UNITS, Study, comparison_row, fit_power_law
from vecontact.case import Case, default_case
from vecontact.drive import APPROACH
from vecontact.errors import CaseError, SolverError
from vecontact.result import Result

__all__ = ["DEFAULT_CHIS", "DEFAULT_FEM_CHIS", "FIT_CHI_MAX", "FITTED_METRICS", "REDUCED_CHIS",
           "REDUCED_FEM_CHIS", "hertz_fit", "layer_case", "nominal_depth", "reference_apparent_E",
           "thickness"]

log = logging.getLogger(__name__)

#: nominal chi = sqrt(R d) / t of the layers (d the drive's depth): t from 25 to 0.2 sqrt(R d),
#: which puts a/t (a > sqrt(R d) with adhesion) over about 0.05-7 on case 3
DEFAULT_CHIS = (0.04, 0.06, 0.1, 0.15, 0.25, 0.35, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0)
#: where the FEM layer body runs too (each a full FEM loop: 30-60 s CPU on case 3)
DEFAULT_FEM_CHIS = (0.25, 1.0)
REDUCED_CHIS = (0.1, 0.5, 2.0)
REDUCED_FEM_CHIS = ()
#: the error law is fitted where the layer is a correction: chi up to this
FIT_CHI_MAX = 1.0
#: metrics whose trend against chi and a/t is fitted
FITTED_METRICS = ("apparent_E", "pull_off", "dissipation", "max_contact_radius")
#: the Dimitriadis series is given for chi < 1
DIMITRIADIS_CHI_MAX = 1.0
#: Poisson ratio of Garcia and Garcia's bonded series (incompressible layers)
GARCIA_POISSON = 0.5
#: the layer kernel against the FEM layer body, at ``fem_chis``
FEM_COLUMNS = ("fem_apparent_E", "fem_pull_off", "fem_dissipation", "fem_max_contact_radius",
               "fem_force_rms")
#: the sign convention, said in the report beside the table
CONVENTION = ("Errors of the half space against the layer, (half space - layer) / layer; "
              "apparent_E = E_fit(layer) / E_fit(half space) - 1 of a Hertz fit to the approach; "
              "fem_*: the layer kernel against the FEM layer body, (kernel - FEM) / FEM.")


def nominal_depth(case: Case) -> float:
    """The drive's depth ``-min h0`` (m, > 0), the scale of the indentation."""
    if case.drive.is_load:
        raise CaseError("drive.kind", "the thickness study needs a separation drive, not 'load'")
    depth = -float(np.min(case.drive.knots()[1]))
    if depth <= 0:
        raise CaseError("drive", "the thickness study needs a drive into the sample (h0 < 0 "
                        f"somewhere); the deepest h0 is {-depth:g} m")
    return depth


def layer_case(case: Case, thickness: float, *, base: str | None = None,
               poisson: float | None = None) -> Case:
    """``case`` on a layer of ``thickness`` (m).

    Base and Poisson ratio: the arguments, else the case's ``[sample]``,
    else a bonded layer with the FEM's ``fem.poisson`` (the Poisson ratio
    the case's FEM sphere has).
    """
    sample = case.sample
    base = base or (sample.base if sample is not None else "bonded")
    if poisson is None:
        poisson = sample.poisson if sample is not None else case.fem.poisson
    return case.with_overrides({"sample": {"thickness": float(thickness), "base": base,
                                           "poisson": float(poisson)}})


def _approach_contact(result: Result) -> np.ndarray:
    """Indices of the approach in contact with the surface pressed in (``-u0 > 0``)."""
    mask = result.on_branch(APPROACH) & (result.contact_radius > 0) & (result.u0 < 0)
    return np.flatnonzero(mask)


def _fit_k(depth: np.ndarray, force: np.ndarray) -> float | None:
    """K of ``force = K depth^(3/2) + F_0`` (least squares); None below 3 points."""
    if len(depth) < 3 or np.ptp(depth) <= 0:
        return None
    A = np.column_stack((depth**1.5, np.ones_like(depth)))
    (k, _), *_ = np.linalg.lstsq(A, force, rcond=None)
    return float(k)


def hertz_fit(result: Result) -> float | None:
    """``K`` (N/m^1.5) of a Hertz fit ``F = K delta^(3/2) + F_0`` to the approach in contact.

    ``delta = -u0`` (m, the surface's depth on the axis under the rigid
    probe), over the approach samples in contact with ``delta > 0``. For a
    non-adhesive elastic half space ``K = (4/3) E* sqrt(R)``; the study
    uses ratios of K only. None when fewer than 3 samples qualify.
    """
    idx = _approach_contact(result)
    return _fit_k(-result.u0[idx], result.force[idx])


def reference_apparent_E(result: Result, factor) -> float | None:
    """``K_fit / K - 1`` of a published correction on ``result``'s approach depths.

    ``factor(chi)`` is the correction ``F / F_Hertz`` at ``chi = sqrt(R
    delta) / t``; the Hertz fit of :func:`hertz_fit` is applied to
    ``delta^(3/2) factor(chi(delta))`` on the depths of the run's approach
    in contact, as it is to the run's force.
    """
    idx = _approach_contact(result)
    depth = -result.u0[idx]
    chi = np.sqrt(result.case.radius * depth) / result.case.sample.thickness
    k = _fit_k(depth, depth**1.5 * np.asarray(factor(chi), float))
    return None if k is None else k - 1.0


def _references(layer: Result, chi_max: float) -> dict[str, float | None]:
    sample = layer.case.sample
    out = {"dimitriadis_apparent_E": None, "garcia_apparent_E": None}
    if chi_max <= DIMITRIADIS_CHI_MAX:
        out["dimitriadis_apparent_E"] = reference_apparent_E(
            layer, lambda x: ref.dimitriadis_factor(x, sample.poisson, sample.base))
        if sample.base == "bonded" and sample.poisson == GARCIA_POISSON:
            out["garcia_apparent_E"] = reference_apparent_E(layer, ref.garcia_factor)
    return out


def _ratio_minus_one(k_test: float | None, k_ref: float | None) -> float | None:
    return None if k_test is None or k_ref is None or k_ref == 0 else k_test / k_ref - 1.0


def _fem_columns(cache: RunCache, layer: Result, variant: Case, label: str,
                 study: Study) -> dict[str, float | None]:
    """The layer kernel against the FEM layer body on ``variant`` (``fem_*`` columns)."""
    try:
        fe = cache.run("fem", variant)
    except (SolverError, CaseError) as exc:
        study.failures.append(f"{label}, FEM: {exc}")
        return {}
    cmp = compare_results(layer, fe, test_label="layer kernel", reference_label="FEM layer")
    row = {f"fem_{k}": cmp.value(k) for k in ("pull_off", "dissipation", "max_contact_radius",
                                              "force_rms")}
    if layer.case.geometry.probe.is_paraboloid:
        row["fem_apparent_E"] = _ratio_minus_one(hertz_fit(layer), hertz_fit(fe))
    return row


def _row(cache: RunCache, case: Case, half: Result, k_half: float | None, chi_target: float,
         depth: float, fem: bool, study: Study, **sample) -> dict | None:
    t = math.sqrt(case.radius * depth) / chi_target
    variant = layer_case(case, t, **sample)
    label = f"t = {t * 1e9:.4g} nm"
    try:
        layer = cache.run("halfspace", variant)
    except (SolverError, CaseError) as exc:
        study.failures.append(f"{label}: {exc}")
        return None
    cmp = compare_results(half, layer, test_label="half space", reference_label="layer")
    indent = float(-layer.u0.min())
    a = float(layer.contact_radius.max())
    chi = math.sqrt(case.radius * max(indent, 0.0)) / t
    row = {"thickness_m": t, "chi": chi, "a_over_t": a / t, "indentation_m": indent,
           "contact_radius_m": a, "apparent_E": None, "dimitriadis_apparent_E": None,
           "garcia_apparent_E": None, **comparison_row(cmp)}
    if k_half is not None:  # a probe a Hertz fit describes
        row["apparent_E"] = _ratio_minus_one(hertz_fit(layer), k_half)
        row.update(_references(layer, chi))
    if fem:
        row.update(_fem_columns(cache, layer, variant, label, study))
    log.info("thickness %s: chi %.3g, apparent E %s", label, chi, row["apparent_E"])
    return row


def _fit_laws(study: Study) -> None:
    chi = study.column("chi")
    for x_name, label in (("chi", "chi"), ("a_over_t", "a/t")):
        x = study.column(x_name)
        for metric in FITTED_METRICS:
            y = np.where(chi <= FIT_CHI_MAX, study.column(metric), np.nan)
            fit = fit_power_law(x, y)
            if fit is None:
                continue
            fit.update({"x": x_name, "chi_max": FIT_CHI_MAX})
            study.fits[metric if x_name == "chi" else f"{metric} vs a/t"] = fit
            study.notes.append(
                f"{metric}: |error| ~ {fit['prefactor']:.3g} ({label})^{fit['exponent']:.2f} "
                f"({fit['n_points']} points with chi <= {FIT_CHI_MAX:g})")


def thickness(
    case: Case | None = None, *, chis=DEFAULT_CHIS, fem_chis=DEFAULT_FEM_CHIS,
    base: str | None = None, poisson: float | None = None, cache: RunCache | None = None,
) -> Study:
    """Run the thickness study (module docstring).

    Parameters
    ----------
    case : Case, optional
        Probe, material, forces, drive (default: the embedded case 3). Its
        ``[sample]`` thickness is replaced by each layer's.
    chis : sequence of float
        Nominal ``chi = sqrt(R d) / t`` of the layers, d the drive's depth
        (:func:`nominal_depth`): t = sqrt(R d) / chi.
    fem_chis : sequence of float
        Where the FEM layer body runs too (added to ``chis``; empty: no FEM
        run).
    base, poisson : optional
        The layer's base and Poisson ratio (:func:`layer_case`).
    cache : RunCache, optional
        Solvers and memoized runs (default: the real solvers).

    Returns
    -------
    Study
        One row per layer: ``thickness_m``, ``chi``, ``a_over_t``, the
        apparent modulus error, its published references, the metric
        columns (half space against the layer) and, at ``fem_chis``, the
        ``fem_*`` columns. ``fits[metric]`` and ``fits["<metric> vs a/t"]``
        hold the error laws.
    """
    case = case or default_case()
    cache = cache or RunCache()
    started = time.perf_counter()
    study = Study(
        name="thickness",
        title="Layer thickness: half-space error against chi = sqrt(R delta)/t and a/t",
        columns=["thickness_m", "chi", "a_over_t", "indentation_m", "contact_radius_m",
                 "apparent_E", "dimitriadis_apparent_E", "garcia_apparent_E", *METRIC_COLUMNS,
                 *FEM_COLUMNS, "undefined"],
        units={"thickness_m": "m", "chi": "1", "a_over_t": "1", "indentation_m": "m",
               "contact_radius_m": "m", "apparent_E": "1", "dimitriadis_apparent_E": "1",
               "garcia_apparent_E": "1", **METRIC_UNITS,
               **{c: "1" if c != "fem_force_rms" else "1 (of pull-off)" for c in FEM_COLUMNS}},
        x="chi",
        notes=[CONVENTION],
    )
    hertz = case.geometry.probe.is_paraboloid  # the probes a Hertz fit describes
    if not hertz:
        study.notes.append(f"probe {case.geometry.probe.kind!r}: the apparent modulus (a Hertz "
                           "fit) is not defined; the other errors are")
    depth = nominal_depth(case)
    half_case = case if case.sample is None else case.with_overrides({"sample.thickness": math.inf})
    try:
        half = cache.run("halfspace", half_case)
    except SolverUnavailable as exc:
        study.skipped = str(exc)
        return study
    except (SolverError, CaseError) as exc:
        study.failures.append(f"half space: {exc}")
        return study
    k_half = hertz_fit(half) if hertz else None
    fem_set = [c for c in fem_chis if cache.has("fem")]
    if len(fem_set) < len(tuple(fem_chis)):
        study.notes.append(f"FEM points skipped: {cache.missing_reason('fem')}")
    for chi in sorted(set(chis) | set(fem_chis)):
        fem = any(math.isclose(chi, c, rel_tol=1e-9) for c in fem_set)
        row = _row(cache, case, half, k_half, chi, depth, fem, study, base=base, poisson=poisson)
        if row is not None:
            study.rows.append(row)
    _fit_laws(study)
    study.wall_time = time.perf_counter() - started
    return study
