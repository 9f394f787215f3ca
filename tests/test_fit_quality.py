"""The fit's residual, robust loss, quality block and start handling, without long solver runs.

The excursion test builds a measured curve with a snap-in and a model that
equals it but for a narrow spike next to the snap-in (what an overlay of a
real MFP3D curve showed, hidden by the bin averages): the binned residual's
effective variance (half a bin of the steep force change) swallows it, the
sample residual and the quality block report it.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import least_squares

from fit.data import Curve
from fit.engine import FitSettings, _derived, fit_curves
from fit.params import WORK_KEY, Free, case_with, parse_free
from fit.quality import DEVIATION_NOISE, curve_quality, quality_warnings
from fit.residual import bin_curve, force_noise, robust_cost, robust_weights, sample_curve
from fit.synthetic import synthetic_curve
from forces import tabor_parameter, work_of_adhesion
from vecontact.case import default_case
from vecontact.errors import CaseError

NOISE = 1e-10  # N


def _snap_curve(n=400, seed=1):
    """Approach with a 50-noise snap-in at h0 = 0, then a linear repulsion; retract mirrored."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, n)
    h0 = np.where(t < 1.0, 10e-9 * (1 - 2 * t), 10e-9 * (2 * t - 3))
    clean = np.where(h0 > 0, 0.0, -50 * NOISE - 0.5 * h0)  # 0.5 N/m repulsion below contact
    force = clean + NOISE * rng.standard_normal(n)
    return Curve(file="snap.csv", t=t, h0=h0, force=force, segment=(t > 1.0).astype(int)), clean


def test_sample_residual_reports_an_excursion_the_bins_hide():
    curve, clean = _snap_curve()
    model = clean.copy()
    snap = int(np.flatnonzero(curve.h0 <= 0)[0])  # the first sample in contact
    model[snap:snap + 2] += 30 * NOISE  # a spike of 30 noise, two samples wide, at the snap-in
    bins = bin_curve(curve, 40)
    binned = (bins.mean(model) - bins.force) / bins.sigma
    assert np.abs(binned).max() < 3.0  # hidden: within the bins' own uncertainty
    samples = sample_curve(curve)
    per_sample = (samples.project(model) - samples.force) / samples.sigma
    assert np.abs(per_sample).max() > 20.0
    q = curve_quality(curve, model, np.zeros(len(curve)), 0.0)
    assert q["largest_deviation_noise"] > 20.0
    assert abs(q["largest_deviation_at"]["t_s"] - curve.t[snap]) <= curve.t[1] - curve.t[0]
    warnings = quality_warnings([q], [0.0])
    assert any("largest deviation" in w for w in warnings), warnings
    # the model without the spike: no deviation warning
    q_clean = curve_quality(curve, clean, np.zeros(len(curve)), 0.0)
    assert q_clean["largest_deviation_noise"] < DEVIATION_NOISE
    assert not any("largest deviation" in w for w in quality_warnings([q_clean], [0.0]))


def test_quality_pull_off_and_contact_warnings():
    curve, clean = _snap_curve()
    q = curve_quality(curve, 0.5 * clean, np.zeros(len(curve)), 0.0)  # half the adhesion
    assert q["pull_off_fitted_N"] == pytest.approx(0.5 * q["pull_off_measured_N"], rel=0.1)
    assert q["jump_in_measured_m"] == pytest.approx(0.0, abs=3 * 20e-9 / 200)  # 3 sample spacings
    warnings = quality_warnings([q], [2 * q["indentation_m"]])
    assert any("pull-off" in w for w in warnings)
    assert any("contact offset moved" in w for w in warnings)


@pytest.mark.parametrize("loss", ["linear", "soft_l1", "huber"])
def test_robust_cost_and_weights_are_scipys(loss):
    r0 = np.array([0.3, -2.0, 5.0, -40.0])
    res = least_squares(lambda x: r0 + 0 * x[0], [0.0], loss=loss, f_scale=3.0, max_nfev=1)
    assert robust_cost(r0, loss, 3.0) == pytest.approx(res.cost, rel=1e-12)
    # the weights are d cost / d r_i divided by r_i (the normal equations of the loss)
    h = 1e-6
    for i in range(len(r0)):
        up, dn = r0.copy(), r0.copy()
        up[i] += h
        dn[i] -= h
        grad = (robust_cost(up, loss, 3.0) - robust_cost(dn, loss, 3.0)) / (2 * h)
        assert grad == pytest.approx(robust_weights(r0, loss, 3.0)[i] * r0[i], rel=1e-6)


def test_work_of_adhesion_key_and_derived_sigmas():
    case = default_case()
    w = case.work_of_adhesion
    moved = case_with(case, {WORK_KEY: 2 * w, "forces.z0": 2 * case.forces.z0})
    assert moved.work_of_adhesion == pytest.approx(2 * w, rel=1e-12)
    assert moved.forces.hamaker == pytest.approx(16 * math.pi * (2 * case.forces.z0) ** 2 * 2 * w)
    with pytest.raises(CaseError, match="either"):
        parse_free([f"forces.hamaker,{WORK_KEY}"], case)
    # delta method on ln A and ln z0 with correlation rho: w = A / (16 pi z0^2)
    sa, sz, rho = 0.1, 0.05, 0.6
    free = [Free("forces.hamaker", 1e-19, 1e-21, 1e-17, log=True),
            Free("forces.z0", 5e-10, 1e-10, 1e-9, log=True)]
    corr = np.array([[1.0, rho], [rho, 1.0]])
    out = _derived(SimpleNamespace(free=free), case, np.array([sa, sz]), corr)
    assert out["work_of_adhesion"]["value"] == pytest.approx(work_of_adhesion(1e-19, 5e-10))
    assert out["work_of_adhesion"]["sigma"] == pytest.approx(
        w * math.sqrt(sa**2 + 4 * sz**2 - 4 * rho * sa * sz), rel=1e-12)
    mu = tabor_parameter(case.radius, 1e-19, 5e-10, case.material.E_inf)
    g = np.array([2 / 3, -7 / 3])
    cov = corr * np.outer([sa, sz], [sa, sz])
    assert out["tabor_parameter"]["sigma"] == pytest.approx(mu * math.sqrt(g @ cov @ g), rel=1e-12)


def test_no_runnable_start_is_a_case_error_naming_the_region():
    """Every forward run over the (absurd) time limit: the regular starts, then the gentler
    ones with the adhesion scaled down, then exit 2 saying where and what the data suggest."""
    truth = default_case().with_overrides({"geometry.radius": 1e-6, "drive.start": 5e-9,
                                           "drive.turn": -3e-9, "material.E": 1e9})
    curve = synthetic_curve(truth, 1e-6, n_points=100, seed=3)
    settings = FitSettings(n_starts=2, workers=1, run_time_limit=1e-3)
    with pytest.raises(CaseError) as err:
        fit_curves(truth, [curve], {"material.E": None, "forces.hamaker": None}, settings)
    text = str(err.value)
    assert "start 0" in text and "start 1" in text and "gentler start" in text
    assert "time limit" in text
    assert "Tabor parameter" in text and "pull-off" in text


def test_noise_estimate_of_the_sample_weights():
    curve, _ = _snap_curve(n=4000, seed=2)
    assert force_noise(curve.force) == pytest.approx(NOISE, rel=0.1)
    assert sample_curve(curve).sigma[0] == pytest.approx(force_noise(curve.force))


def test_baseline_tilt_and_named_contact_estimators():
    from fit import preprocess

    curve, clean = _snap_curve(n=2000, seed=6)
    tilt = 0.3  # N/m: a baseline rising away from the sample, 18 noise over the far field
    tilted = Curve(file="tilted", t=curve.t, h0=curve.h0, force=curve.force + tilt * curve.h0,
                   segment=curve.segment)
    assert preprocess.tilt_start(tilted) == pytest.approx(tilt, rel=0.05)
    assert preprocess.offset_start(tilted, preprocess.tilt_start(tilted)) == pytest.approx(0.0, abs=3 * NOISE)
    spacing = 20e-9 / 1000  # h0 per sample
    # an adhesive snap in at h0 = 0: snap and auto find it; onset finds the repulsion beyond it
    assert preprocess.contact_start(curve, "snap") == pytest.approx(0.0, abs=3 * spacing)
    assert preprocess.contact_start(curve, "auto") == preprocess.contact_start(curve, "snap")
    # no adhesion: auto is onset, the first sample 10 % of the range above the baseline
    noise = NOISE * np.random.default_rng(7).standard_normal(len(curve))
    repulsive = Curve(file="rep", t=curve.t, h0=curve.h0, segment=curve.segment,
                      force=np.where(curve.h0 > 0, 0.0, -0.5 * curve.h0) + noise)  # 0.5 N/m
    onset = preprocess.contact_start(repulsive, "onset")
    assert preprocess.contact_start(repulsive, "auto") == onset
    f_range = repulsive.force[repulsive.segment == 0].max()
    assert onset == pytest.approx(0.1 * f_range / 0.5, abs=3 * spacing)
    with pytest.raises(CaseError, match="estimator"):
        preprocess.contact_start(curve, "nanite")


def test_start_from_the_measured_pull_off():
    """A case 100x too adhesive: the data start has the JKR adhesion of the measured
    pull-off (F = 1.5 pi R w, w = A / (16 pi z0^2); the snap curve's tension is 50 noise,
    5 nN, so A within the noise's share of it); within 3x, or with the adhesion held, none."""
    from fit.engine import _adhesion_from_data

    curve, _ = _snap_curve()
    radius, z0 = 1e-6, 0.5e-9
    a_data = 2 * 50 * NOISE / (3 * math.pi * radius) * 16 * math.pi * z0**2

    def problem(hamaker, keys=("forces.hamaker",)):
        case = default_case().with_overrides({"geometry.radius": radius, "forces.hamaker": hamaker,
                                              "forces.z0": z0})
        free = [Free(k, hamaker, hamaker / 1e4, hamaker * 1e4, log=True) for k in keys]
        return SimpleNamespace(free=free, curves=[curve], case_at=lambda x: case,
                               baseline_start=lambda i: 0.0), np.log([hamaker] * len(keys))

    p, x = problem(100 * a_data)
    y = _adhesion_from_data(p, x)
    assert math.exp(y[0]) == pytest.approx(a_data, rel=0.1)
    assert _adhesion_from_data(*problem(2.5 * a_data)) is None
    assert _adhesion_from_data(*problem(100 * a_data, keys=("material.E",))) is None


def test_contact_offset_keeps_the_model_touching_the_sample():
    """The contact offset's upper bound puts the deepest sample at zero separation: past
    it the model would fit the far field alone and call the curve contact-free."""
    from fit.engine import _nuisance_free

    curve, _ = _snap_curve()
    case = default_case()
    free = {f.key: f for f in _nuisance_free([curve], case, FitSettings(), {})}
    offset = free["data.h0_offset"]
    assert offset.hi == pytest.approx(-curve.h0.min())
    assert offset.lo < offset.start <= offset.hi
