"""The statements of docs/model.md §8 on the data of the reduced figures.

All seven reduced figures share one run cache (module fixture); each test
checks one published statement on the numbers behind a figure.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.figures import FIGURES, figure_csv, make_figures
from compare.runner import RunCache, load_solver
from vecontact.drive import APPROACH, RETRACT

NM = 1e-9
UM_S = 1e-6


@pytest.fixture(scope="module")
def figs(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    cache = RunCache({"halfspace": load_solver("halfspace")})
    done = make_figures(out, reduced=True, cache=cache)
    return {n: data for n, (data, _) in done.items()}, out


def _at(series, h0, key, branch=APPROACH):
    """Value of ``key`` at nominal separation ``h0`` on ``branch`` (interpolated)."""
    d = series.data
    m = d["branch"] == branch
    x, y = d["h0_m"][m], d[key][m]
    order = np.argsort(x)
    return float(np.interp(h0, x[order], y[order]))


def _by_speed(fig, kind="viscoelastic"):
    return sorted(fig.select(kind), key=lambda s: s.params["speed_m_s"])


def _static(fig, modulus):
    found = fig.select("static", modulus_Pa=modulus)
    assert found, f"figure {fig.number}: static E = {modulus:g} Pa missing ({fig.notes})"
    return found


def _loop_area(series):
    return -np.trapezoid(series.data["force_N"], series.data["h0_m"])


def test_every_figure_is_written_as_csv_and_png(figs):
    data, out = figs
    assert sorted(data) == sorted(FIGURES)
    for n, fig in data.items():
        assert (out / f"figure_{n}.png").stat().st_size > 5000
        text = (out / f"figure_{n}.csv").read_text()
        assert text == figure_csv(fig)
        assert text.count("\n") > 10
        assert fig.series, n


def test_fig1_bulge_precontact_between_the_static_curves_and_ordered_by_speed(figs):
    fig = figs[0][1]
    e_inf, e_0 = _static(fig, 1e9)[0], _static(fig, 1e10)[0]
    visco = _by_speed(fig)
    assert len(visco) >= 3
    for h0 in (1.5 * NM, 2 * NM, 3 * NM, 5 * NM):
        u_inf, u_0 = _at(e_inf, h0, "u0_m"), _at(e_0, h0, "u0_m")
        assert 0 < u_0 < u_inf  # bulge; the relaxed body bulges most
        us = [_at(s, h0, "u0_m") for s in visco]
        assert all(u_0 * (1 - 1e-3) <= u <= u_inf * (1 + 1e-3) for u in us), (h0, us, u_0, u_inf)
        assert all(np.diff(us) < 0), (h0, us)  # less bulge the faster the drive
    # slow drive near E_inf, fast drive near E_0 (relative position between the two)
    h0 = 2 * NM
    u_inf, u_0 = _at(e_inf, h0, "u0_m"), _at(e_0, h0, "u0_m")
    pos = [(_at(s, h0, "u0_m") - u_0) / (u_inf - u_0) for s in visco]
    assert pos[0] > 0.5 > pos[-1]
    # in contact the surfaces flatten (u < 0) and the curves nearly coincide
    deep = [_at(s, -2 * NM, "u0_m") for s in visco]
    assert max(deep) < 0 and np.ptp(deep) < 0.05 * abs(np.mean(deep))


def test_fig1_cda_agrees_with_the_full_solution_beyond_1nm(figs):
    fig = figs[0][1]
    for full in _by_speed(fig):
        cda = fig.select("cda", speed_m_s=full.params["speed_m_s"])
        assert cda, fig.notes
        for h0 in (2 * NM, 3 * NM, 6 * NM):
            u_full, u_cda = _at(full, h0, "u0_m"), _at(cda[0], h0, "u0_m")
            assert u_cda == pytest.approx(u_full, rel=0.05), (h0, full.label)


def test_fig2_attraction_weakens_with_speed_and_the_rigid_body_is_weakest(figs):
    fig = figs[0][2]
    visco = _by_speed(fig)
    rigid = fig.select("rigid")[0]
    # beyond ~3 nm the speed effect (< 1e-3 relative) is below the step tolerance
    for h0 in (1.0 * NM, 1.5 * NM, 2 * NM):
        forces = [_at(s, h0, "force_N") for s in visco]
        assert all(f < 0 for f in forces)
        assert all(np.diff(forces) > 0), (h0, forces)  # less attraction the faster
        assert _at(rigid, h0, "force_N") > forces[-1]


def test_fig3_loops_dissipate_more_with_speed_and_unload_below_loading(figs):
    fig = figs[0][3]
    visco = _by_speed(fig)
    areas = [_loop_area(s) for s in visco]
    assert all(a > 0 for a in areas) and all(np.diff(areas) > 0), areas
    for s in visco:
        grid = np.linspace(-9 * NM, 9 * NM, 37)
        gap = [_at(s, h, "force_N", APPROACH) - _at(s, h, "force_N", RETRACT) for h in grid]
        assert np.mean(gap) > 0 and np.mean(np.array(gap) >= 0) > 0.9
    pull_offs = [-s.data["force_N"][s.data["branch"] == RETRACT].min() for s in visco]
    assert all(np.diff(pull_offs) > 0)
    static = _static(fig, 1e9)[0]
    assert abs(_loop_area(static)) < 0.2 * areas[0]  # equilibrium: hysteresis only from jumps
    assert min(pull_offs) > -static.data["force_N"][static.data["branch"] == RETRACT].min()


def test_fig4_contact_radius_on_loading_between_the_static_curves(figs):
    fig = figs[0][4]
    e_inf, e_0 = _static(fig, 1e9)[0], _static(fig, 1e10)[0]
    for s in _by_speed(fig):
        for h0 in (-2 * NM, -5 * NM, -8 * NM):
            a = _at(s, h0, "contact_radius_m")
            lo, hi = _at(e_0, h0, "contact_radius_m"), _at(e_inf, h0, "contact_radius_m")
            assert lo * 0.99 <= a <= hi * 1.01, (s.label, h0)
            assert a < _at(s, h0, "contact_radius_m", RETRACT)  # less on loading


def test_fig5_bulge_before_contact_and_a_growing_contact_zone(figs):
    fig = figs[0][5]
    loading = sorted(fig.select("viscoelastic", branch=APPROACH), key=lambda s: -s.params["h0_m"])
    assert len(loading) >= 10
    for s in loading:
        h0 = s.params["h0_m"]
        if h0 >= 4 * NM:
            assert s.data["gap_m"][0] < h0  # the surfaces bulge toward each other
    z0 = 0.5 * NM
    radii = [s.data["r_m"][s.data["gap_m"] < 1.1 * z0].max(initial=0.0) for s in loading
             if s.params["h0_m"] <= 0]
    assert all(np.diff(radii) > 0), radii


def test_fig6_unloading_branches_join_one_envelope(figs):
    fig = figs[0][6]
    pull = {s.params["turn_m"]: s.params["pull_off_N"] for s in fig.select("viscoelastic")}
    assert len(pull) >= 2
    values = np.array(list(pull.values()))
    assert np.ptp(values) < 0.05 * values.mean(), pull


def test_fig7_adhesion_rises_with_speed_and_tends_to_the_static_value(figs):
    fig = figs[0][7]
    curves = {s.params["hamaker_J"]: s for s in fig.select("viscoelastic")}
    static = {s.params["hamaker_J"]: float(s.data["pull_off_over_jkr"][0]) for s in fig.select("static")}
    assert set(static) == set(curves), fig.notes
    for a, s in curves.items():
        v, y = s.data["speed_m_s"], s.data["pull_off_over_jkr"]
        rising = v <= 10 * UM_S
        assert all(np.diff(y[rising]) > 0), (a, y)
        assert y[0] == pytest.approx(static[a], rel=0.05)  # slowest ~ static
        assert static[a] > 1
    low, high = min(curves), max(curves)
    assert static[high] < static[low]  # closer to 1 for larger A
    at = {a: float(np.interp(10 * UM_S, s.data["speed_m_s"], s.data["pull_off_over_jkr"]))
          for a, s in curves.items()}
    force = {a: float(np.interp(10 * UM_S, s.data["speed_m_s"], s.data["pull_off_N"]))
             for a, s in curves.items()}
    assert at[high] < at[low] and force[high] > force[low]


def test_fem_points_come_from_the_fem_solver_given(tmp_path):
    import dataclasses

    from foundation_helpers import synthetic_result

    from compare.figures import figure_3, figure_7

    def fem(case):
        return dataclasses.replace(synthetic_result(case, lag=3e-9), solver="fem", method="stand-in")

    cache = RunCache({"halfspace": lambda case: synthetic_result(case), "fem": fem})
    fig3 = figure_3(reduced=True, cache=cache, fem=True)
    (loop,) = fig3.select("fem")
    assert loop.params["speed_m_s"] == UM_S and len(loop) > 100
    fig7 = figure_7(reduced=True, cache=cache, fem=True)
    (point,) = fig7.select("fem")
    expected = -fem(_case_1um()).force[fem(_case_1um()).on_branch(RETRACT)].min()
    assert point.data["pull_off_N"][0] == pytest.approx(expected, rel=1e-12)
    # without a FEM in the table the figure says why the points are missing
    fig = figure_3(reduced=True, cache=RunCache({"halfspace": lambda case: synthetic_result(case)}),
                   fem=True)
    assert not fig.select("fem") and any("FEM 1 um/s: not drawn" in n for n in fig.notes)


def _case_1um():
    from compare.figures import REDUCED, published_case

    return published_case(REDUCED, hamaker=1e-19, speed=UM_S)
