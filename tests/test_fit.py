"""``vecontact fit``: synthetic round trips against known truth, identifiability.

The synthetic curves come from the solver at its default (fine) numerics;
the fit runs at its coarse-but-converged numerics, so the round trips
also measure the bias of the fitting numerics. To keep the suite short
the curves are short (5 nm -> -3 nm -> 5 nm; the SLS round trip 6 -> -4 nm),
the sphere small (R = 1 um, the SLS round trip 2 um: fewer grid nodes), and one start is used; the benchmark
(bench/bench_fit.py) runs the full-size case 3 problem with 3 starts.

Tolerances: the issue's, 5 % and 3 sigma for every parameter, with 1 %
force noise (of max |F|). A fixed seed makes each test deterministic;
the 3-sigma bound is what makes a different seed pass too (a pull
beyond 3 happens for 0.3 % of honest fits).
"""

from __future__ import annotations

import json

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
FORCE_OFFSET = 2e-8  # N (max |F| ~ 0.1-0.3 uN here)
H0_OFFSET = 0.8e-9  # m
SETTINGS = FitSettings(n_starts=1, n_bins=30, workers=2)


def _curves(case, speeds, n_points=200):
    return [
        synthetic_curve(case, v, n_points=n_points, noise=0.01, force_offset=FORCE_OFFSET,
                        h0_offset=H0_OFFSET, seed=i)
        for i, v in enumerate(speeds)
    ]


def _check_recovery(result, truth: dict[str, float]) -> None:
    params = result.parameters()
    assert set(params) == set(truth)
    report = {k: (p["value"] / truth[k] - 1, (p["value"] - truth[k]) / p["sigma"]) for k, p in params.items()}
    for key, p in params.items():
        err, pull = report[key]
        assert p["identified"], (key, report)
        assert abs(err) < 0.05, (key, report)
        assert abs(pull) < 3.0, (key, report)


@pytest.mark.slow
def test_sls_three_speeds_round_trip():
    truth_case = default_case().with_overrides(SMALL_SLS)
    curves = _curves(truth_case, SPEEDS)
    # start off by factors 2-3 (E_0 > E_inf kept)
    start = truth_case.with_overrides({"material.E_inf": 2e9, "material.E_0": 2.5e10,
                                       "material.tau": 3.3e-4, "forces.hamaker": 4e-20})
    result = fit_curves(start, curves, settings=SETTINGS)
    _check_recovery(result, {
        "material.E_inf": 1e9, "material.E_0": 1e10, "material.tau": 1e-3, "forces.hamaker": 1e-19,
        "data.force_offset": FORCE_OFFSET, "data.h0_offset": H0_OFFSET,
    })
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
    start = truth_case.with_overrides({"material.terms": [{"E": 6e9, "tau": 6e-4},
                                                          {"E": 1e9, "tau": 1e-3}]})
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
    truth_case = default_case().with_overrides(SMALL)
    curves = _curves(truth_case, (1e-10,))
    result = fit_curves(truth_case.with_overrides({"material.tau": 3e-4}), curves, settings=SETTINGS)
    params = result.parameters()
    for key in ("material.tau", "material.E_0"):
        p = params[key]
        assert not p["identified"], (key, p)
        # no falsely small uncertainty: sigma is at least 30 % of the value (or infinite)
        assert not p["sigma"] < 0.3 * p["value"], (key, p)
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
