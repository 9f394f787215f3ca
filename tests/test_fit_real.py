"""``vecontact fit`` on instrument-like data: drag, the cantilever-driven model, real files.

The drag test holds the model at the truth (only the nuisance parameters
free, the contact point known), so it checks the drag column of the fit
in two forward runs. The cantilever round trip measures a synthetic curve
as an AFM does (base Z driven, h0 = Z + F/k converted from the noisy
force) and fits it through the cantilever. The real-file tests run the
shared files as docs/fit.md shows, with ``--max-time`` so that each ends
in bounded time, and compare the JPK cell curve's Hertz-limit modulus with
nanite's on the same data (nanite, the AFM fitting peer, is a test dependency).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import fit.preprocess
from fit.data import approach_only, crop, read_curve
from fit.engine import FitSettings, fit_curves
from fit.synthetic import synthetic_curve
from vecontact.case import default_case, load_case
from vecontact.cli import main

ROOT = Path(__file__).resolve().parents[1]
AFM = ROOT / "tests" / "data" / "afm"
SMALL = {"geometry.radius": 1e-6, "drive.start": 5e-9, "drive.turn": -3e-9, "material.E": 1e9}


def test_drag_coefficient_comes_back(monkeypatch):
    truth = default_case().with_overrides(SMALL)
    speed = 1e-6
    drag = 5e-9 / speed  # 5 nN on each branch: 5 % of the largest force (~0.1 uN)
    curve = synthetic_curve(truth, speed, n_points=200, noise=0.01, force_offset=2e-8, drag=drag, seed=4)
    monkeypatch.setattr(fit.preprocess, "contact_start", lambda c, method: 0.0)  # contact known
    result = fit_curves(truth, [curve], {"data.drag": None},
                        FitSettings(n_starts=1, workers=1, default_physical=False,
                                    fix=("data.h0_offset",)))
    p = result.parameters()
    assert set(p) == {"data.force_offset", "data.drag"}
    assert p["data.drag"]["value"] == pytest.approx(drag, rel=0.05)
    assert abs(p["data.drag"]["value"] - drag) < 3 * p["data.drag"]["sigma"]
    assert result.n_forward_runs == 2  # the calibration and one run: the rest is linear


@pytest.mark.slow
def test_cantilever_driven_round_trip():
    """Base Z through a 20 N/m lever: E and A back within 3 % and 3 sigma, the jump in
    within one sample spacing of the measured one.

    The lever is comparable to the contact stiffness (~E a ~ 30 N/m here): with 1 N/m
    the base travel went into the lever's deflection and E came back 9 % high at a sigma of
    9.6 % (consistent, not determined to 3 %)."""
    truth = default_case().with_overrides({**SMALL, "drive.start": 8e-9, "drive.turn": -5e-9})
    truth = truth.with_overrides({"cantilever": {"spring_constant": 20.0}})
    curve = synthetic_curve(truth, 1e-6, n_points=300, noise=0.01, force_offset=2e-8,
                            h0_offset=0.8e-9, seed=5)
    start = truth.with_overrides({"material.E": 2e9, "forces.hamaker": 5e-20})
    result = fit_curves(start, [curve], {}, FitSettings(n_starts=1, workers=1, drive="base"))
    assert result.curves and result.curves[0].quality
    assert result.optimizer["converged"], result.warnings
    truth_values = {"material.E": 1e9, "forces.hamaker": 1e-19}
    for key, want in truth_values.items():
        p = result.parameters()[key]
        assert p["value"] == pytest.approx(want, rel=0.03), (key, p)
        assert abs(p["value"] - want) < 3 * p["sigma"], (key, p)
    q = result.curves[0].quality
    dt = curve.t[1] - curve.t[0]
    assert q["jump_in_time_measured_s"] is not None
    assert abs(q["jump_in_time_fitted_s"] - q["jump_in_time_measured_s"]) <= dt


def _nanite_hertz(path: Path, radius: float) -> tuple[float, float]:
    """nanite's Hertz paraboloid on the approach: (E_Young, sigma), Pa, nu = 0.5."""
    import warnings

    import nanite

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = nanite.IndentationGroup(str(path))[0]
        ds.apply_preprocessing(["compute_tip_position", "correct_force_offset", "correct_tip_offset"])
        params = ds.get_initial_fit_parameters(model_key="hertz_para")
        params["R"].set(value=radius, vary=False)
        params["nu"].set(value=0.5, vary=False)
        # unweighted, like this fit (nanite's default weight_cp down-weights the data within
        # 0.5 um of the contact point: 21.70 +- 0.80 kPa there, against 20.85 +- 0.09 kPa)
        ds.fit_model(model_key="hertz_para", params_initial=params, segment="approach", weight_cp=False)
    fitted = ds.fit_properties["params_fitted"]["E"]
    return float(fitted.value), float(fitted.stderr)


@pytest.mark.slow
def test_jpk_cell_elastic_approach_agrees_with_nanite():
    """Same file, same R and approach, adhesion negligible (Tabor 0.3): E within 5 % of
    nanite's, converted to this project's E = 2 E_Y / (1 - nu^2), and a relative sigma
    within 2x of nanite's. Measured: 54.74 +- 0.29 kPa against nanite's 55.60 +- 0.25 kPa
    (R = 5 um; nanite's R default, 10 um, gives the 41.0 kPa quoted elsewhere)."""
    path = AFM / "fmt-jpk-fd_spot3-0192.jpk-force"
    radius = 5e-6
    e_young, s_young = _nanite_hertz(path, radius)
    case = load_case(ROOT / "bench" / "fit_real" / "hertz.toml")
    curve = crop(approach_only(read_curve(path)), 8e-7)  # the contact and 0.6 um of baseline
    # every sample with a robust loss, as nanite compares every sample (the bins' effective
    # variance, made for jumps, gives this smooth Hertz curve a 9x wider sigma)
    result = fit_curves(case, [curve], {"material.E": None},
                        FitSettings(n_starts=1, workers=2, max_time=600, residual="samples",
                                    loss="soft_l1"))
    p = result.parameters()["material.E"]
    nanite_e = 2 * e_young / (1 - 0.5**2)
    assert p["value"] == pytest.approx(nanite_e, rel=0.05), (p, nanite_e, result.warnings)
    ratio = (p["sigma"] / p["value"]) / (s_young / e_young)
    assert 0.5 < ratio < 2.0, (p, s_young / e_young)


SHARED_FITS = {
    "cell": ["bench/fit_real/cell.toml", "fmt-jpk-fd_spot3-0192.jpk-force", "--window", "8e-7",
             "--free", "material.E,forces.hamaker"],
    "gel": ["bench/fit_real/gel.toml", "fmt-jpk-cc_pr14-polymergel-2021.06.30.jpk-force", "--window",
            "3e-6", "--free", "material.E_inf,material.E_0"],
    "workshop": ["bench/fit_real/workshop.toml", "fmt-afm-workshop-fd_single_2021-10-22_14.16.csv",
                 "--spring-constant", "0.1", "--speed", "1e-6", "--free", "material.E"],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SHARED_FITS))
def test_shared_file_fit_exits_0_with_its_warnings(tmp_path, name):
    """Started as bench/fit_real shows (one or two free keys), bounded by --max-time: 10 s,
    where the gel's SLS fit takes about 30 s to its end, the workshop's 12 s and the cell's 5 s
    (what is checked holds at any end: the exit status, the status, the quality, the warnings;
    the gel's first 10 s are 19 forward runs, its calibration included)."""
    case, data, *rest = SHARED_FITS[name]
    out = tmp_path / name
    code = main(["fit", str(ROOT / case), str(AFM / data), *rest, "--starts", "1", "--max-time", "10",
                 "--out", str(out), "--quiet", "--no-plots"])
    assert code == 0
    fit_json = json.loads((out / "fit.json").read_text())
    assert fit_json["status"] in ("converged", "not converged", "time limit")
    # the status says what the optimizer says: never "converged" when it did not
    assert (fit_json["status"] == "converged") == fit_json["optimizer"]["converged"]
    q = fit_json["quality"]["curves"][0]
    assert math.isfinite(q["largest_deviation_N"])
    # what the model does not explain is said: the adhesion of these curves is not a surface
    # force on a sphere, so the pull-off warning is there whenever the fitted one is off
    meas, fitted = q["pull_off_measured_N"], q["pull_off_fitted_N"]
    if meas and (not fitted or abs(fitted - meas) > 0.2 * meas):
        assert any("pull-off" in w for w in fit_json["warnings"])
