"""Central deformation approximation (docs/model.md §6): limits and the full model."""

from __future__ import annotations

import numpy as np
import pytest

from forces import dmt_pull_off
from halfspace import cda_static as curve
from halfspace import solve
from halfspace.cda import kappa, rates
from vecontact.case import default_case
from vecontact.observables import pull_off_force

NM = 1e-9
#: docs/model.md Figure 1 case: A = 1e-20 J, approach from 10 nm at 1 um/s
FIG1 = {"forces.hamaker": 1e-20, "numerics.method": "cda"}


def approach(speed: float, h_end: float = 2 * NM, **over):
    """Approach path 10 nm -> h_end at ``speed`` (m/s), Figure 1 case."""
    points = [[0.0, 10 * NM], [(10 * NM - h_end) / speed, h_end]]
    return default_case().with_overrides({**FIG1, "drive.points": points, **over})


def test_integrals_match_model_md():
    values = [curve.cda_integral(m) for m in (2, 3, 8, 9)]
    assert values == pytest.approx([1.17810, 0.98175, 0.61695, 0.58267], abs=5e-6)


def test_stiffness_is_minus_shape_derivative():
    h = np.linspace(0.8, 20.0, 50)
    eps = 1e-6 * h
    fd = -(curve.shape(h + eps) - curve.shape(h - eps)) / (2 * eps)
    assert curve.stiffness(h) == pytest.approx(fd, rel=1e-7)


def test_one_term_reduces_to_eq12():
    rng = np.random.default_rng(1)
    c0, c_inf, tau = 0.7, 7.0, 1.0
    for _ in range(20):
        h0, rate = rng.uniform(2, 20), rng.uniform(-5, 5)
        u = rng.uniform(-0.2, 0.5)
        h = h0 - u
        v = -u - c0 * curve.shape(h)  # consistent history
        got = rates(np.array([u, v]), h0, rate, c0, np.array([c_inf - c0]), np.array([tau]))[0]
        g, s = curve.stiffness(h), curve.shape(h)
        eq12 = (tau * c0 * rate * g - u - c_inf * s) / (tau * (1 + c0 * g))
        assert got == pytest.approx(eq12, rel=1e-12)


def static_u0(case, modulus, h0):
    """Static CDA central deformation u = h0 - h on the outer branch (m)."""
    z0 = case.forces.z0
    k = kappa(case, modulus)
    h = curve.invert(h0 / z0, k, np.zeros(len(h0), bool), curve.folds(k))
    return h0 - h * z0


def test_slow_drive_tends_to_relaxed_static_curve():
    # 1 nm/s: tau |h0dot| = 1e-12 m, the relaxed limit
    case = approach(1e-9)
    res = solve(case)
    tau, speed = 1e-3, 1e-9
    u_inf = static_u0(case, 1e9, res.h0)
    du_dh0 = np.abs(np.gradient(u_inf, res.h0))
    # the SLS response lags the relaxed one by at most tau*h0dot in h0
    assert np.all(np.abs(res.u0 - u_inf) <= tau * speed * du_dh0 * 1.05 + 1e-16)
    assert np.abs(res.u0 - u_inf).max() > 0  # and it does lag


def test_fast_drive_is_instantaneous_response():
    # 8 nm of travel in 0.8 us << tau: history frozen at the relaxed start
    speed = 1e-2
    case = approach(speed)
    res = solve(case)
    z0 = case.forces.z0
    k0, k_inf = kappa(case, 1e10), kappa(case, 1e9)
    h_start = res.h_center[0] / z0
    v = (k_inf - k0) * curve.shape(h_start)
    u_inst = -k0 * curve.shape(res.h_center / z0) - v  # u = -k0 S(h) - v (frozen v)
    frozen_error = (res.t[-1] / 1e-3) * np.abs((k_inf - k0) * curve.shape(res.h_center / z0) - v)
    assert np.all(np.abs(res.u0 / z0 - u_inst) <= 1.05 * frozen_error + 1e-12)
    # so that the curve lies on the E_0 static curve shifted by the start offset
    u0_static = static_u0(case, 1e10, res.h0)
    offset = res.u0[0] - u0_static[0]
    assert res.u0 - u0_static == pytest.approx(offset, abs=0.02 * res.u0[-1])
    assert res.u0[-1] < static_u0(case, 1e9, res.h0[-1:])[0]


def test_agrees_with_full_model_before_contact():
    case = approach(1e-6, h_end=1.0 * NM)
    cda = solve(case)
    # the reference resolved well below the 1e-4 asserted (pinned, not automatic)
    full = solve(case.with_overrides({"numerics.method": "newton", "numerics.step_tol": 1e-15,
                                      "numerics.dr": 3e-9, "numerics.pressure_order": 2}))
    levels = np.array([6, 4, 3, 2, 1.5, 1.2, 1.0]) * NM
    u_cda = np.interp(-levels, -cda.h0, cda.u0)
    u_full = np.interp(-levels, -full.h0, full.u0)
    rel = (u_cda - u_full) / u_full
    # CDA sets h(r) - h0(r) to -u(0) where the true -u(r) is smaller: it
    # overestimates the bulge, by a relative amount below u0 / h0 (the
    # neglected gap change over the gap)
    assert np.all(rel > -1e-4)
    assert np.all(rel < u_full / levels)
    assert rel[levels <= 1.5 * NM].min() > 0  # just before contact: larger bulge
    assert np.abs(rel[levels >= 2 * NM]).max() < 3e-3  # beyond ~1 nm: agreement


def test_static_curve_jumps_at_folds_and_pulls_off_at_dmt():
    case = default_case().with_overrides({"numerics.method": "cda", "drive.kind": "static"})
    res = solve(case)
    z0 = case.forces.z0
    k = kappa(case, case.material.E_inf)
    h_a, h_b = curve.folds(k)
    jump_in, jump_out = res.jumps
    assert (jump_in.kind, jump_out.kind) == ("in", "out")
    assert jump_in.h0 / z0 == pytest.approx(h_b - k * curve.shape(h_b), rel=1e-9)
    assert jump_out.h0 / z0 == pytest.approx(h_a - k * curve.shape(h_a), rel=1e-9)
    assert jump_in.h_center_before / z0 == pytest.approx(h_b)
    assert jump_out.h_center_before / z0 == pytest.approx(h_a)
    # Derjaguin force at the actual separation: its minimum -2 pi R gamma at h = z0
    dmt = dmt_pull_off(case.radius, case.work_of_adhesion)
    assert pull_off_force(res) == pytest.approx(dmt, rel=1e-6)


def test_viscoelastic_fold_of_instantaneous_response_jumps():
    # case 3: 1 + kappa_0 G(h) = 0 is reached on approach
    case = default_case().with_overrides({"numerics.method": "cda"})
    res = solve(case)
    k0 = kappa(case, case.material.E_0)
    assert curve.folds(k0) is not None
    kinds = [j.kind for j in res.jumps]
    assert kinds == ["in", "out"]
    z0 = case.forces.z0
    for j in res.jumps:  # landed on a stable branch of the instantaneous response
        assert curve.slope(j.h_center_after / z0, k0) > 0
        assert curve.slope(j.h_center_before / z0, k0) == pytest.approx(0, abs=1e-3)
    assert np.all(np.isfinite(res.force)) and res.h_center.min() > 0
    assert res.profiles is not None and res.profiles.gap.shape[0] == 21
