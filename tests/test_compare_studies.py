"""Studies, verdicts and the report with stand-in solvers of known error.

The stand-ins are analytic loops (tests/foundation_helpers.py): the "FEM"
is the exact loop, the "half-space" the same loop with a force error
chosen per test (a power law in a/R_s, or a discretization error of
known order), so the studies must return those numbers.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from foundation_helpers import synthetic_result

from compare.pipeline import run_compare
from compare.runner import RunCache
from compare.studies import convergence, finite_size, observed_order, poisson_holder, relaxation
from compare.studies.convergence import REDUCED_LEVELS
from compare.verdicts import PULL_OFF_TOL, study_verdicts
from vecontact.case import default_case
from vecontact.errors import SolverError

PREFACTOR, EXPONENT = 8.0, 1.5


def _fem(case):
    return dataclasses.replace(synthetic_result(case), solver="fem", method="stand-in")


def _a_max(result) -> float:
    return float(result.contact_radius.max())


def _halfspace_power_law(case):
    exact = synthetic_result(case)
    err = PREFACTOR * (_a_max(exact) / case.radius) ** EXPONENT
    return dataclasses.replace(exact, force=exact.force * (1 + err))


def _halfspace_second_order(case):
    exact = synthetic_result(case)
    dr0 = math.sqrt(case.radius * case.forces.z0) / 12
    dr = case.numerics.dr or dr0
    return dataclasses.replace(exact, force=exact.force * (1 + 0.01 * (dr / dr0) ** 2))


def test_finite_size_recovers_the_power_law_of_the_error():
    cache = RunCache({"halfspace": _halfspace_power_law, "fem": _fem})
    radii = (1e-6, 3e-6, 1e-5, 3e-5, 1e-4)
    study = finite_size(default_case(), sphere_radii=radii, cache=cache)
    assert [r["sphere_radius_m"] for r in study.rows] == list(radii)
    fit = study.fits["pull_off"]
    assert fit["exponent"] == pytest.approx(EXPONENT, rel=1e-9)
    assert fit["prefactor"] == pytest.approx(PREFACTOR, rel=1e-9)
    for row in study.rows:
        assert row["pull_off"] == pytest.approx(PREFACTOR * row["a_over_Rs"] ** EXPONENT, rel=1e-9)
    # the verdict names the smallest radius from which the error stays below 1 %
    verdict = next(v for v in study_verdicts(study) if v.label == "pull-off force")
    first_ok = min(r["sphere_radius_m"] for r in study.rows if r["pull_off"] <= PULL_OFF_TOL)
    assert first_ok > radii[0]  # the smallest sphere fails the rule
    assert verdict.sentence == f"half-space pull-off force within 1 % for R_s >= {first_ok * 1e6:g} um"


def test_convergence_measures_the_order_of_a_known_discretization_error():
    cache = RunCache({"halfspace": _halfspace_second_order, "fem": _fem})
    study = convergence(default_case(), levels=REDUCED_LEVELS[:1], cache=cache)
    fit = study.fits["halfspace numerics.dr"]["pull_off_force_N"]
    assert fit["order"] == pytest.approx(2.0, rel=1e-6)
    # the default level (factor 1) is the finest here: its error is bounded by the change
    # from the next coarser level, 0.01 (2 - 1) / (1 + 0.01)
    assert fit["error_default"] == pytest.approx(0.01 / 1.01, rel=1e-9)
    assert fit["estimate"].startswith("default is the finest level")
    assert "model error" in study.fits


def test_observed_order_of_exact_powers():
    h = [4.0, 2.0, 1.0]
    assert observed_order(h, [1 + 0.1 * x**3 for x in h]) == pytest.approx(3.0)
    assert observed_order(h, [1.0, 1.0, 1.0]) is None  # nothing to measure


def test_variant_studies_with_a_solver_that_ignores_them_report_zero_model_error():
    cache = RunCache({"halfspace": lambda c: synthetic_result(c), "fem": _fem})
    study = poisson_holder(default_case(), poissons=(0.0, 0.3), cache=cache)
    assert [r["poisson"] for r in study.rows] == [0.0, 0.3]
    assert all(r["pull_off"] == 0.0 for r in study.rows)
    rel = relaxation(default_case(), poissons=(0.3,), cache=cache)
    assert [r["relaxation"] for r in rel.rows] == ["proportional", "shear"]
    assert rel.rows[1]["fem_shift_pull_off"] == 0.0


def test_a_failing_fem_run_is_recorded_and_the_study_goes_on():
    def flaky(case):
        if case.radius < 2e-6:
            raise SolverError("mesh too coarse", h0=-3e-9)
        return _fem(case)

    cache = RunCache({"halfspace": _halfspace_power_law, "fem": flaky})
    study = finite_size(default_case(), sphere_radii=(1e-6, 1e-5, 1e-4), cache=cache)
    assert len(study.rows) == 2
    assert study.failures == ["R_s = 1 um: mesh too coarse (at h0 = -3 nm)"]


def test_compare_collects_every_failed_run_and_the_cli_exits_1(tmp_path, monkeypatch):
    """Failed runs are listed in the report and make ``vecontact compare`` exit 1."""
    def flaky(case):
        if case.radius < 3e-6:  # the case (1 um) and the 2 um variant of the reduced study
            raise SolverError("mesh too coarse", h0=-3e-9)
        return _fem(case)

    cache = RunCache({"halfspace": _halfspace_power_law, "fem": flaky})
    run = run_compare(default_case().with_overrides({"geometry.radius": 1e-6}), tmp_path / "r",
                      studies=("finite_size",), cache=cache, reduced=True, plots=False)
    assert run.failures[0].startswith("case: mesh too coarse")
    assert any(f.startswith("finite_size: R_s = ") and "mesh too coarse" in f for f in run.failures)

    import compare.pipeline as pipeline
    from vecontact.cli import main

    real = pipeline.run_compare
    monkeypatch.setattr(pipeline, "run_compare",
                        lambda case, out, **kw: real(case, out, **{**kw, "cache": cache}))
    status = main(["compare", "--quiet", "--no-plots", "--set", "geometry.radius=1e-6",
                   "--out", str(tmp_path / "cli")])
    assert status == 1
    assert (tmp_path / "cli" / "report.md").exists()  # the report is written before the exit


def test_a_variant_the_fem_refuses_is_a_failed_row_not_an_abort():
    from vecontact.errors import CaseError

    def picky(case):
        if case.radius > 5e-5:
            raise CaseError("fem.max_element_size", "too large for this sphere")
        return _fem(case)

    cache = RunCache({"halfspace": _halfspace_power_law, "fem": picky})
    study = finite_size(default_case(), sphere_radii=(1e-5, 1e-4), cache=cache)
    assert [r["sphere_radius_m"] for r in study.rows] == [1e-5]
    assert study.failures == ["R_s = 100 um: fem.max_element_size: too large for this sphere"]


def test_compare_writes_report_tables_and_plots(tmp_path):
    cache = RunCache({"halfspace": _halfspace_power_law, "fem": _fem})
    run = run_compare(default_case(), tmp_path, cache=cache, reduced=True)
    for name in ("finite_size", "poisson_holder", "relaxation", "convergence", "case"):
        assert (tmp_path / f"{name}.csv").exists(), name
        assert (tmp_path / f"{name}.png").stat().st_size > 5000, name
    md = (tmp_path / "report.md").read_text()
    page = (tmp_path / "report.html").read_text()
    assert "![" in md and "finite_size.png" in md
    assert page.count("data:image/png;base64,") >= 5 and "src='finite_size.png'" not in page
    assert "Verdict thresholds" in md and "pull-off force" in md
    assert run.comparison is not None and run.fem_missing is None
    # the stand-in half-space force is the exact one times 1 + 8 (a_max/R_s)^1.5: on the default
    # case (a_max = sqrt(12) 10 nm, R_s = 10 um) the pull-off is 0.16 % above the FEM, inside 1 %
    case = default_case()
    err = PREFACTOR * (_a_max(_fem(case)) / case.radius) ** EXPONENT
    assert 0.001 < err < PULL_OFF_TOL / 2
    assert run.comparison["pull_off"].value == pytest.approx(err, rel=1e-6)
    case_pull = next(v for v in run.verdicts if v.scope == "case" and v.label == "pull-off force")
    assert case_pull.outcome == "agrees" and "above the FEM" in case_pull.sentence
    assert (tmp_path / "verdicts.csv").read_text().count("\n") == len(run.verdicts) + 1


def test_compare_without_fem_says_so_and_runs_the_half_space_parts(tmp_path):
    cache = RunCache({"halfspace": _halfspace_second_order})
    run = run_compare(default_case(), tmp_path, cache=cache, reduced=True)
    assert run.fem_missing and run.comparison is None
    skipped = {s.name: s.skipped for s in run.studies}
    assert skipped["finite_size"] and skipped["poisson_holder"] and skipped["relaxation"]
    assert skipped["convergence"] is None
    assert "The FEM solver is not available" in (tmp_path / "report.md").read_text()
