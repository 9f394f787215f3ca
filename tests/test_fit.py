"""``vecontact fit``: synthetic round trips against known truth, identifiability.

The synthetic curves come from the solver at its default (fine) numerics;
the fit runs at its coarse-but-converged numerics, so the round trips
also measure the bias of the fitting numerics. To keep the suite short
the curves are short (5 nm -> -3 nm -> 5 nm; the SLS round trip 6 -> -4 nm),
the sphere small (R = 1 um, the SLS round trip 2 um: fewer grid nodes), and one start is
used; the benchmark
(bench/bench_fit.py) runs the full-size case 3 problem with 3 starts.

Tolerances: 5 % and 3 sigma for every parameter, with 1 %
force noise (of max |F|). A fixed seed makes each test deterministic. The
SLS round trip was checked for noise seeds 0-2, 100-102, 200-202 and 300-302
(all converged, |error| <= 1.4 %, |pull| <= 1.8 after the numerics bias below);
its design is chosen so that 5 % is > 5 sigma for every parameter, so the
check is not decided by the luck of a seed.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from fit.data import curve_csv
from fit.engine import FitSettings, fit_curves
from fit.output import case_toml
from fit.synthetic import synthetic_curve
from vecontact.case import default_case, load_case
from vecontact.cli import main

SMALL = {"geometry.radius": 1e-6, "drive.start": 5e-9, "drive.turn": -3e-9}
# the SLS round trip needs more contact to separate E_0 from A: R = 2 um, 6 nm -> -4 nm
# (at R = 1 um, 5 -> -3 nm, E_0 came out 7.5 % high at sigma 5 %)
SMALL_SLS = {"geometry.radius": 2e-6, "drive.start": 6e-9, "drive.turn": -4e-9}
SPEEDS = (0.5e-6, 1e-6, 2e-6)  # speed x tau = 0.5-2 nm, the edge-zone width ~1.5 nm
# The SLS round trip spans speed x tau = 0.2-5 nm, relaxed to nearly glassy edges, with 800
# samples in 100 bins per segment (the forward runs cost the same): sigma(E_0) 0.9 %. With
# 0.5-2 um/s, 200 samples and 30 bins sigma(E_0) was 6 %, and E_0 missed 5 % for seed 200
# (-6 % at the cost minimum), however well the fit converged.
SLS_SPEEDS = (0.2e-6, 1e-6, 5e-6)
SLS_SAMPLES, SLS_BINS = 800, 100
# Bias of the fitting numerics (coarse steps and frozen grid against the fine numerics of the
# synthetic curves), relative: the fit of the noise-free curves with the noisy curves' weights
# (same residual, least_squares from the truth; "to go" <= 0.3 sigma). At sigma(A) = 0.17 %
# A's +0.45 % is 2.7 sigma of a systematic error, not noise: the pulls are taken from the
# truth moved by this bias (the 5 % criterion is on the raw error). Mean error over the seeds
# 0, 100, 200, 300 (sigma of a mean ~1/2 of one fit's): A +0.46 %, E_0 +0.54 %, tau -0.43 %,
# E_inf +0.19 %, force offset -0.26 %, contact offset +0.07 %.
SLS_NUMERICS_BIAS = {"material.E_inf": 6e-4, "material.E_0": 3.8e-3, "material.tau": -1.2e-3,
                     "forces.hamaker": 4.5e-3, "data.force_offset": 2.9e-3, "data.h0_offset": 5e-4}
FORCE_OFFSET = 2e-8  # N (max |F| ~ 0.1-0.3 uN here)
H0_OFFSET = 0.8e-9  # m
SETTINGS = FitSettings(n_starts=1, n_bins=30, workers=2)


def _curves(case, speeds, n_points=200, seed=0):
    return [
        synthetic_curve(case, v, n_points=n_points, noise=0.01, force_offset=FORCE_OFFSET,
                        h0_offset=H0_OFFSET, seed=seed + i)
        for i, v in enumerate(speeds)
    ]


def _check_recovery(result, truth: dict[str, float], bias: dict[str, float] | None = None) -> None:
    """Every parameter identified, within 5 % of the truth and 3 sigma of the biased truth."""
    params = result.parameters()
    assert set(params) == set(truth)
    assert result.optimizer["converged"], (result.optimizer, result.warnings)
    assert not any("did not converge" in w for w in result.warnings), result.warnings
    bias = bias or {}
    report = {k: (p["value"] / truth[k] - 1, (p["value"] - truth[k] * (1 + bias.get(k, 0.0))) / p["sigma"])
              for k, p in params.items()}
    for key, p in params.items():
        err, pull = report[key]
        assert p["identified"], (key, report)
        assert abs(err) < 0.05, (key, report)
        assert abs(pull) < 3.0, (key, report)


@pytest.mark.slow
def test_sls_three_speeds_round_trip():
    truth_case = default_case().with_overrides(SMALL_SLS)
    curves = _curves(truth_case, SLS_SPEEDS, n_points=SLS_SAMPLES)
    # start off by factors 2-3 (E_0 > E_inf kept)
    start = truth_case.with_overrides({"material.E_inf": 2e9, "material.E_0": 2.5e10,
                                       "material.tau": 3.3e-4, "forces.hamaker": 4e-20})
    result = fit_curves(start, curves, settings=FitSettings(n_starts=1, n_bins=SLS_BINS, workers=2))
    _check_recovery(result, {
        "material.E_inf": 1e9, "material.E_0": 1e10, "material.tau": 1e-3, "forces.hamaker": 1e-19,
        "data.force_offset": FORCE_OFFSET, "data.h0_offset": H0_OFFSET,
    }, SLS_NUMERICS_BIAS)
    assert result.correlation.shape == (6, 6)
    assert np.allclose(np.diag(result.correlation), 1.0)
    for cf in result.curves:  # pull-off: fitted vs measured within the noise of the minimum
        assert cf.pull_off_fitted == pytest.approx(cf.pull_off_measured, rel=0.05)


@pytest.mark.slow
def test_elastic_round_trip_through_the_command_line(tmp_path):
    """CSV files -> ``vecontact fit`` -> fit.json and a fitted_case.toml that ``vecontact run`` runs."""
    truth_case = default_case().with_overrides({**SMALL, "material.E": 1e9})
    curves = _curves(truth_case, SPEEDS[1:2])
    data = tmp_path / "curve.csv"
    data.write_text(curve_csv(curves[0], comment="synthetic elastic curve"))
    start = tmp_path / "start.toml"
    start.write_text(case_toml(truth_case.with_overrides({"material.E": 2.5e9, "forces.hamaker": 3e-20})
                               .to_dict()))
    out = tmp_path / "out"
    assert main(["fit", str(start), str(data), "--out", str(out), "--starts", "1", "--bins", "30",
                 "--quiet"]) == 0
    fit = json.loads((out / "fit.json").read_text())
    for key in ("parameters", "correlation", "residual_rms_N", "n_forward_runs", "wall_time_s", "curves"):
        assert key in fit
    assert [c["file"] for c in fit["curves"]] == [str(data)]
    assert set(fit["curves"][0]) >= {"file", "n_points", "spring_constant_N_per_m", "pull_off_measured_N",
                                     "pull_off_fitted_N", "rms_N"}
    truth = {"material.E": 1e9, "forces.hamaker": 1e-19, "data.force_offset": FORCE_OFFSET,
             "data.h0_offset": H0_OFFSET}
    for key, p in fit["parameters"].items():
        assert p["identified"], (key, p)
        assert abs(p["value"] / truth[key] - 1) < 0.05, (key, p)
        assert abs(p["value"] - truth[key]) < 3 * p["sigma"], (key, p)
    assert len(list(out.glob("fit_0_*.png"))) == 1
    fitted = load_case(out / "fitted_case.toml")
    assert fitted.material.E_0 == pytest.approx(fit["parameters"]["material.E"]["value"], rel=1e-12)
    assert main(["run", str(out / "fitted_case.toml"), "--out", str(tmp_path / "run"), "--quiet",
                 "--no-plots"]) == 0


@pytest.mark.slow
def test_two_creep_terms_round_trip():
    # E_0 and A known (e.g. from a fast and a slow calibration); the two creep terms fitted
    terms = [{"E": 3e9, "tau": 2e-4}, {"E": 2e9, "tau": 3e-3}]
    truth_case = default_case().with_overrides({**SMALL, "material.terms": terms})
    curves = _curves(truth_case, (0.2e-6, 1e-6, 5e-6))
    # start 1.4-1.5x off (starting far away is the SLS round trip's question: 2-3x there);
    # from 2-3x off this fit took 204 forward runs instead of 135 to the same minimum
    start = truth_case.with_overrides({"material.terms": [{"E": 4.5e9, "tau": 3e-4},
                                                          {"E": 1.4e9, "tau": 2e-3}]})
    free = {k: None for k in ("material.terms[0].E", "material.terms[0].tau",
                              "material.terms[1].E", "material.terms[1].tau")}
    result = fit_curves(start, curves, free, settings=SETTINGS)
    _check_recovery(result, {
        "material.terms[0].E": 3e9, "material.terms[0].tau": 2e-4,
        "material.terms[1].E": 2e9, "material.terms[1].tau": 3e-3,
        "data.force_offset": FORCE_OFFSET, "data.h0_offset": H0_OFFSET,
    })


@pytest.mark.slow
def test_single_slow_curve_does_not_identify_tau():
    # speed x tau = 0.1 pm, far below the edge-zone width (~1.5 nm): the body stays relaxed.
    # (At 10 nm/s, speed x tau = 0.01 nm, the fit still found tau to 9 %: the contact edge
    # runs much faster than the drive near the jumps, and the pull-off keeps some rate
    # dependence; at 1 nm/s tau was at 35 % and E_0 at 73 %.)
    # The offsets are known here (a curve without them, held fixed): they are identified by
    # any curve and only add forward runs to a fit whose question is tau's identifiability.
    truth_case = default_case().with_overrides(SMALL)
    curves = [synthetic_curve(truth_case, 1e-10, n_points=200, noise=0.01, seed=0)]
    settings = dataclasses.replace(SETTINGS, fix=("data.h0_offset", "data.force_offset"))
    result = fit_curves(truth_case.with_overrides({"material.tau": 3e-4}), curves, settings=settings)
    params = result.parameters()
    for key in ("material.tau", "material.E_0"):
        p = params[key]
        assert not p["identified"], (key, p)
        # no falsely small uncertainty: sigma is at least 30 % of the value (or infinite);
        # written as ">=" so that a NaN value or sigma fails
        assert math.isfinite(p["value"]) and p["sigma"] >= 0.3 * p["value"], (key, p)
        assert any(key in w for w in result.warnings)
    # what a slow curve does determine: the relaxed modulus and the Hamaker constant
    for key, true in (("material.E_inf", 1e9), ("forces.hamaker", 1e-19)):
        assert params[key]["identified"]
        assert params[key]["value"] == pytest.approx(true, rel=0.05)


def test_uncertainty_linear_model_and_undetermined_direction():
    """Against ordinary least squares; a column the data do not see gives sigma = inf."""
    from fit.uncertainty import uncertainty

    rng = np.random.default_rng(3)
    x = np.linspace(0, 1, 50)
    jac = np.column_stack([np.ones_like(x), x, np.zeros_like(x)])  # the third: no effect at all
    res = 0.1 * rng.standard_normal(50)
    sd, corr = uncertainty(jac, res, 3)
    s2 = res @ res / (50 - 3)
    expected = np.sqrt(np.diag(s2 * np.linalg.inv(jac[:, :2].T @ jac[:, :2])))
    np.testing.assert_allclose(sd[:2], expected, rtol=1e-10)
    assert np.isinf(sd[2]) and np.isnan(corr[0, 2]) and corr[2, 2] == 1.0
    assert -1 < corr[0, 1] < 0  # intercept and slope of x in [0, 1] anticorrelate


def test_uncertainty_does_not_depend_on_the_units_of_the_parameters():
    """Columns scaled by 1e4 and 1e-4 (a force offset in units of the force
    range next to a contact offset in z0): the same sigmas as ordinary least
    squares, scaled back. Unscaled, the third direction fell below the
    singular-value cutoff and every sigma was infinite."""
    from fit.uncertainty import uncertainty

    rng = np.random.default_rng(4)
    x = np.linspace(0, 1, 60)
    base = np.column_stack([np.ones_like(x), x, x**2])
    units = np.array([1e4, 1.0, 1e-4])
    res = 0.1 * rng.standard_normal(60)
    sd, _ = uncertainty(base * units, res, 3)
    s2 = res @ res / (60 - 3)
    expected = np.sqrt(np.diag(s2 * np.linalg.inv(base.T @ base))) / units
    assert np.all(np.isfinite(sd))
    np.testing.assert_allclose(sd, expected, rtol=1e-8)


def test_remaining_step_of_a_linear_model_in_sigmas():
    """At the least-squares solution nothing is left to go; k sigma away, k sigma."""
    from fit.engine import remaining_step
    from fit.params import Free

    rng = np.random.default_rng(5)
    x = np.linspace(0, 1, 40)
    jac = np.column_stack([np.ones_like(x), x])
    y = 1.0 + 2.0 * x + 0.1 * rng.standard_normal(40)
    free = [Free("data.force_offset", 0.0, -10.0, 10.0, log=False), Free("data.force_slope", 0.0, -10.0, 10.0,
                                                                             log=False)]
    best = np.linalg.lstsq(jac, y, rcond=None)[0]
    assert remaining_step(jac, jac @ best - y, free, best) == pytest.approx([0, 0], abs=1e-9)
    from fit.uncertainty import uncertainty

    sd, _ = uncertainty(jac, jac @ best - y, 2)
    off = best + np.array([2.5 * sd[0], 0.0])  # the residual scale moves with it: compare there
    sd_off, _ = uncertainty(jac, jac @ off - y, 2)
    np.testing.assert_allclose(remaining_step(jac, jac @ off - y, free, off), [2.5 * sd[0] / sd_off[0], 0],
                               atol=1e-9)
    # a bound in the way: the step is clipped to it
    tight = [Free("data.force_offset", 0.0, best[0] + sd[0], 10.0, log=False), free[1]]
    assert remaining_step(jac, jac @ off - y, tight, off)[0] == pytest.approx(1.5 * sd[0] / sd_off[0])


def test_a_fit_stopped_short_says_so():
    """One evaluation from a start 2.5x off is no minimum: not converged, and a warning."""
    truth_case = default_case().with_overrides({**SMALL, "material.E": 1e9})
    curves = _curves(truth_case, SPEEDS[1:2], n_points=100)
    start = truth_case.with_overrides({"material.E": 2.5e9})
    result = fit_curves(start, curves, {"material.E": None},
                        settings=FitSettings(n_starts=1, n_bins=20, workers=1, max_nfev=1, max_restarts=0))
    assert not result.optimizer["converged"]
    assert result.optimizer["step_to_go_sigma"] > 1
    assert any("did not converge" in w for w in result.warnings), result.warnings


def test_a_curve_whose_contact_holds_to_its_end_reports_no_pull_off():
    from fit.quality import pull_off as _pull_off

    peel = np.concatenate([np.linspace(0.0, -1e-7, 50), np.linspace(-1e-7, -1e-9, 5)])
    assert _pull_off(peel, width=1) == pytest.approx(1e-7)
    held = np.linspace(0.0, -1e-7, 50)  # least force at the end: still in contact
    assert _pull_off(held, width=1) is None
    assert _pull_off(np.linspace(1e-8, 0.0, 20)) is None  # no tension at all
