"""``vecontact fit``: synthetic round trips against known truth, identifiability.

The synthetic curves come from the solver at its default (fine) numerics;
the fit runs at its coarse-but-converged numerics, so the round trips
also measure the bias of the fitting numerics. To keep the suite short
the curves are short (6 nm -> -4 nm -> 6 nm), the sphere small
(R = 2 um: fewer grid nodes), and one start is used; the benchmark
(bench/bench_fit.py) runs the full-size case 3 problem with 3 starts.

Tolerances: the issue's, 5 % and 3 sigma for every parameter, with 1 %
force noise (of max |F|). A fixed seed makes each test deterministic;
the 3-sigma bound is what makes a different seed pass too (a pull
beyond 3 happens for 0.3 % of honest fits).
"""

from __future__ import annotations

import numpy as np
import pytest

from fit.engine import FitSettings, fit_curves
from fit.synthetic import synthetic_curve
from vecontact.case import default_case

SMALL = {"geometry.radius": 2e-6, "drive.start": 6e-9, "drive.turn": -4e-9}
SPEEDS = (0.5e-6, 1e-6, 2e-6)  # speed x tau = 0.5-2 nm, the edge-zone width ~1.5 nm
FORCE_OFFSET = 2e-8  # N (max |F| ~ 0.3 uN here)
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
    truth_case = default_case().with_overrides(SMALL)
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
def test_elastic_round_trip():
    truth_case = default_case().with_overrides({**SMALL, "material.E": 1e9})
    curves = _curves(truth_case, SPEEDS[1:2])
    start = truth_case.with_overrides({"material.E": 2.5e9, "forces.hamaker": 3e-20})
    result = fit_curves(start, curves, settings=SETTINGS)
    _check_recovery(result, {"material.E": 1e9, "forces.hamaker": 1e-19,
                             "data.force_offset": FORCE_OFFSET, "data.h0_offset": H0_OFFSET})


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
