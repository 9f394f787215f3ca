"""Observables of docs/model.md §5 on synthetic data with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from foundation_helpers import NM, STIFFNESS, S, synthetic_result

from forces import jkr_pull_off
from vecontact.case import default_case
from vecontact.observables import (
    CONTACT_GAP_FACTOR,
    contact_radius,
    detect_jumps,
    dissipated_energy,
    pull_off_force,
    summary,
)
from vecontact.table import format_summary

Z0 = 0.5 * NM
LEVEL = CONTACT_GAP_FACTOR * Z0


# -- contact radius --------------------------------------------------------------------------
def test_contact_radius_of_a_linear_profile_is_the_exact_crossing():
    r = np.linspace(0, 100 * NM, 101)
    # gap = g0 + slope * r crosses 1.1 z0 at r* = (1.1 z0 - g0) / slope, between nodes
    g0, slope = 0.4 * NM, 0.013
    gap = g0 + slope * r
    r_star = (LEVEL - g0) / slope
    assert contact_radius(r, gap, Z0) == pytest.approx([r_star], rel=1e-12)
    assert 11.3 * NM < r_star < 11.7 * NM  # really between two nodes


def test_contact_radius_of_a_paraboloid_converges_to_the_analytic_value():
    radius = 10e-6
    h_c = 0.45 * NM
    exact = math.sqrt(2 * radius * (LEVEL - h_c))  # h_c + r^2/2R = 1.1 z0
    for n in (51, 101, 201, 401):
        r = np.linspace(0, 400 * NM, n)
        dr = r[1]
        found = contact_radius(r, h_c + r**2 / (2 * radius), Z0)[0]
        # linear interpolation of a convex gap: never beyond the crossing, and off by at
        # most dr^2 g''/(8 g') = dr^2 / (8 r*) (second order in the spacing)
        assert exact - dr**2 / (8 * exact) * 1.0001 <= found <= exact * (1 + 1e-12)
    assert exact - found < 1e-3 * exact


def test_contact_radius_zero_when_nothing_is_inside():
    r = np.linspace(0, 100 * NM, 11)
    assert contact_radius(r, np.full(11, 2 * Z0), Z0).tolist() == [0.0]
    # exactly at the level is not inside (strict <)
    assert contact_radius(r, np.full(11, LEVEL), Z0).tolist() == [0.0]


def test_contact_radius_whole_grid_when_all_inside():
    r = np.linspace(0, 100 * NM, 11)
    assert contact_radius(r, np.full(11, 0.9 * Z0), Z0).tolist() == [100 * NM]


def test_contact_radius_only_the_first_node_inside():
    r = np.array([0.0, 10 * NM, 20 * NM])
    gap = np.array([0.5, 0.7, 1.0]) * NM  # level 0.55 nm: a quarter of the way to node 1
    assert contact_radius(r, gap, Z0)[0] == pytest.approx(2.5 * NM, rel=1e-12)


def test_contact_radius_is_the_largest_r_inside_for_a_ring():
    r = np.linspace(0, 10 * NM, 11)
    gap = np.full(11, 2 * Z0)
    gap[6:8] = 0.5 * Z0  # a ring of contact, open at the centre
    gap[8] = 1.5 * Z0
    # crossing between node 7 (0.25 nm) and node 8 (0.75 nm) at 0.55 nm
    assert contact_radius(r, gap, Z0)[0] == pytest.approx(7.6 * NM, rel=1e-12)


def test_contact_radius_vectorized_over_leading_axes():
    rng = np.random.default_rng(3)
    r = np.linspace(0, 50 * NM, 26)
    gaps = Z0 * (0.6 + 1.2 * rng.random((4, 5, 26)))
    gaps[0, 0] = 3 * Z0
    gaps[0, 1] = 0.5 * Z0
    out = contact_radius(r, gaps, Z0)
    assert out.shape == (4, 5)
    rows = np.array([[contact_radius(r, g, Z0)[0] for g in block] for block in gaps])
    np.testing.assert_array_equal(out, rows)
    assert out[0, 0] == 0.0 and out[0, 1] == r[-1]
    flat = contact_radius(r, gaps.reshape(20, 26), Z0)
    np.testing.assert_array_equal(flat, out.ravel())


def test_contact_radius_checks_the_grid_length():
    with pytest.raises(ValueError, match="radial nodes"):
        contact_radius(np.linspace(0, 1, 5), np.ones((2, 6)), Z0)


# -- pull-off force and dissipation ----------------------------------------------------------
def test_pull_off_is_the_most_negative_retract_force_as_a_tension():
    lag = 2e-9
    res = synthetic_result(lag=lag)
    # unloading, u = (S - h0)/S: F = lag u^2 + (k S - 2 lag) u, minimum -(2 lag - k S)^2 / (4 lag)
    exact = (2 * lag - STIFFNESS * S) ** 2 / (4 * lag)
    assert pull_off_force(res) == pytest.approx(exact, rel=1e-6)
    f = res.force[res.on_branch("retract")]
    assert pull_off_force(res) == -f.min() > 0


def test_pull_off_ignores_the_approach_branch():
    res = synthetic_result()
    force = res.force.copy()
    force[res.on_branch("approach")] = -1.0  # huge attraction on approach only
    force[res.on_branch("retract")] = np.linspace(0.0, -3e-9, res.on_branch("retract").sum())
    res2 = synthetic_result(force=force)
    assert pull_off_force(res2) == pytest.approx(3e-9, rel=1e-12)


def test_pull_off_is_zero_for_a_purely_repulsive_retract_and_none_without_retract():
    res = synthetic_result()
    assert pull_off_force(synthetic_result(force=np.abs(res.force) + 1e-9)) == 0.0
    case = default_case().with_overrides(
        {"drive": {"kind": "path", "points": [[0, 10 * NM], [1e-3, -10 * NM]]}}
    )
    t = np.linspace(0, 1e-3, 11)
    approach_only = synthetic_result(
        case, t=t, h0=case.drive.h0(t), force=-np.ones(11), u0=np.zeros(11),
        h_center=np.ones(11) * NM, contact_radius=np.zeros(11), branch=case.drive.branches(t),
        profiles=None,
    )
    assert pull_off_force(approach_only) is None
    assert dissipated_energy(approach_only) is None  # an open path has no loop
    s = summary(approach_only)
    assert s["pull_off_force_N"] is None and s["pull_off_over_jkr"] is None


@pytest.mark.parametrize("lag", [1e-9, 5e-9])
def test_dissipated_energy_is_the_analytic_loop_area(lag):
    res = synthetic_result(lag=lag)
    assert dissipated_energy(res) == pytest.approx(4 * lag * S / 3, rel=1e-6)


def test_dissipation_sign_convention_and_elastic_zero():
    assert dissipated_energy(synthetic_result(lag=2e-9)) > 0  # unloading below loading
    assert dissipated_energy(synthetic_result(lag=-2e-9)) < 0  # unphysical: above
    assert dissipated_energy(synthetic_result(lag=0.0)) == pytest.approx(0.0, abs=1e-30)


def test_dissipation_does_not_depend_on_the_step_count():
    coarse = dissipated_energy(synthetic_result(n=201, lag=2e-9))
    fine = dissipated_energy(synthetic_result(n=4001, lag=2e-9))
    assert coarse == pytest.approx(fine, rel=1e-4)


# -- jumps -----------------------------------------------------------------------------------
def jump_trajectory(n=2001):
    """Approach: h = h0 down to 2 nm, then a snap to 0.5 nm; retract: out at 4 nm."""
    h0_app = np.linspace(10 * NM, -10 * NM, n)
    h0_ret = h0_app[::-1][1:]
    h0 = np.concatenate([h0_app, h0_ret])
    t = np.arange(len(h0)) * 1e-5
    on_app = np.arange(len(h0)) < n
    stuck = np.where(on_app, h0 <= 2 * NM, h0 < 4 * NM)
    h_center = np.where(stuck, Z0 + 0.001 * (h0 - 2 * NM) ** 2 / NM, h0)
    force = np.where(stuck, 5e-9 * (2 * NM - h0) / NM, -1e-9 * NM**2 / (h0**2 + NM**2))
    return t, h0, h_center, force


def test_detect_jumps_in_and_out_at_the_right_positions():
    t, h0, hc, f = jump_trajectory()
    jumps = detect_jumps(t, h0, hc, f, Z0)
    assert [j.kind for j in jumps] == ["in", "out"]
    jin, jout = jumps
    i = int(np.flatnonzero(h0[:2001] <= 2 * NM)[0]) - 1  # last free step on approach
    assert (jin.t, jin.h0, jin.h0_end) == (t[i], h0[i], h0[i + 1])
    assert jin.h0 > 2 * NM >= jin.h0_end and jin.h0 - jin.h0_end == pytest.approx(0.01 * NM, rel=1e-6)
    assert jin.h_center_before == hc[i] and jin.h_center_after == hc[i + 1]
    assert jin.force_before == f[i] and jin.force_after == f[i + 1]
    assert jin.h_center_after < jin.h_center_before
    assert jout.h0 < 4 * NM <= jout.h0_end
    assert jout.h_center_after > jout.h_center_before
    assert jout.t > jin.t
    d = jin.to_dict()
    assert set(d) == {"kind", "t_s", "h0_m", "h0_end_m", "force_before_N", "force_after_N",
                      "h_center_before_m", "h_center_after_m"}


def test_a_jump_over_several_steps_is_one_jump():
    h0 = np.linspace(10 * NM, 0.0, 1001)
    t = np.linspace(0, 1e-2, 1001)
    hc = h0.copy()
    k = 700
    hc[k:] = Z0
    hc[k - 3:k] = h0[k - 3:k] - np.array([0.5, 1.0, 1.5]) * NM  # accelerating in 3 steps
    jumps = detect_jumps(t, h0, hc, np.zeros_like(h0), Z0)
    assert len(jumps) == 1
    assert jumps[0].kind == "in" and jumps[0].h0 == h0[k - 4] and jumps[0].h0_end == h0[k]


def test_smooth_trajectories_and_small_wiggles_have_no_jumps():
    h0 = np.linspace(10 * NM, 0.0, 1001)
    t = np.linspace(0, 1e-2, 1001)
    assert detect_jumps(t, h0, 0.9 * h0 + Z0, np.zeros_like(h0), Z0) == ()
    hc = h0 + Z0
    hc[500] += 0.4 * Z0  # fast but smaller than z0 in total
    assert detect_jumps(t, h0, hc, np.zeros_like(h0), Z0) == ()


# -- summary ---------------------------------------------------------------------------------
REQUIRED = {"pull_off_force_N", "pull_off_over_jkr", "dissipated_energy_J", "max_contact_radius_m",
            "max_force_N", "jumps", "wall_time_s"}


def test_summary_has_the_interface_keys_and_consistent_values():
    res = synthetic_result(lag=2e-9)
    s = summary(res)
    assert REQUIRED <= set(s)
    jkr = jkr_pull_off(res.case.radius, res.case.work_of_adhesion)
    assert s["jkr_pull_off_N"] == pytest.approx(jkr, rel=1e-15)
    assert s["pull_off_over_jkr"] == pytest.approx(s["pull_off_force_N"] / jkr, rel=1e-15)
    assert s["dissipated_energy_J"] == dissipated_energy(res)
    assert s["max_contact_radius_m"] == res.contact_radius.max()
    assert s["max_force_N"] == res.force.max() and s["min_force_N"] == res.force.min()
    assert s["n_steps"] == len(res) and s["wall_time_s"] == 0.25
    assert s["jumps"] == []


def test_summary_lists_the_jumps():
    t, h0, hc, f = jump_trajectory()
    jumps = detect_jumps(t, h0, hc, f, Z0)
    res = synthetic_result(jumps=jumps)
    assert [j["kind"] for j in summary(res)["jumps"]] == ["in", "out"]
    table = format_summary(res)
    assert "jump in" in table and "jump out" in table


def test_format_summary_table():
    res = synthetic_result(lag=2e-9)
    table = format_summary(res)
    for label in ("solver", "pull-off force", "pull-off / JKR", "dissipated energy", "max contact radius",
                  "max force", "steps", "n newton", "max residual", "run time"):
        assert label in table
    assert "halfspace / newton" in table and " nN" in table and " aJ" in table
    # two columns: every value starts in the same column
    lines = table.splitlines()
    labels = ["solver", "pull-off force", "steps", "run time"]
    starts = {line.index(line.strip()[len(lab):].strip(), 2 + len(lab))
              for line in lines for lab in labels if line.strip().startswith(lab + " ")}
    assert len(starts) == 1
