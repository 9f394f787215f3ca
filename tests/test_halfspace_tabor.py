"""Half-space solver at large Tabor parameter: the edge-following grid.

Physics checks: static elastic pull-off against Maugis-Dugdale and JKR,
the JKR contact radius and fixed-grips jump-out at mu ~ 59, grid
convergence with observed order; and the bad-input rules of the grid.
"""

import functools
import math

import numpy as np
import pytest

import halfspace
from forces.maugis_dugdale import MAUGIS_PER_TABOR, md_pull_off_ratio
from halfspace.edge_grid import EdgeGridSpec, reference_nodes
from halfspace.grids import build_grid
from halfspace.transfer import transfer
from vecontact.case import default_case
from vecontact.drive import RETRACT
from vecontact.errors import CaseError
from vecontact.observables import pull_off_force

R, Z0, A = 10e-6, 0.5e-9, 1e-19
GAMMA = A / (16 * math.pi * Z0**2)


def jkr_scale(modulus):
    """(pi^2 w^2 R / E*^2)^(1/3) (m): JKR fixed-grips jump-out at 3/4 of it."""
    return (math.pi**2 * GAMMA**2 * R / (modulus / 2) ** 2) ** (1 / 3)


def tabor(modulus):
    return (R * GAMMA**2 / ((modulus / 2) ** 2 * Z0**3)) ** (1 / 3)


def modulus_at(mu):
    """The modulus (Pa) of Tabor parameter mu in this geometry."""
    return 2 * math.sqrt(R * GAMMA**2 / (mu**3 * Z0**3))


@functools.cache
def static_run(modulus, turn=-1e-9, **numerics):
    """Static elastic path far enough out to pass the pull-off and jump-out."""
    over = {"material.E": modulus, "drive.kind": "static", "drive.turn": turn,
            "drive.start": max(10e-9, 1.5 * jkr_scale(modulus) + 4e-9)}
    over.update({f"numerics.{k}": v for k, v in numerics.items()})
    return halfspace.solve(default_case().with_overrides(over))


def ratio(result):
    return pull_off_force(result) / (1.5 * math.pi * R * GAMMA)


def test_maugis_dugdale_limits_and_monotone():
    """MD pull-off: DMT (4/3 of JKR) for lambda -> 0, JKR for lambda -> inf."""
    lam = np.logspace(-3, 4, 15)
    values = np.array([md_pull_off_ratio(x) for x in lam])
    assert values[0] == pytest.approx(4 / 3, abs=2e-3)
    assert values[-1] == pytest.approx(1.0, abs=1e-8)
    assert np.all(np.diff(values) < 0)
    with pytest.raises(ValueError, match="Maugis parameter"):
        md_pull_off_ratio(0.0)


@pytest.mark.parametrize("modulus", [1e9, 1e8, 1e7])
def test_edge_grid_is_automatic_above_the_switch(modulus):
    """The default case keeps its graded grid; soft cases get the edge grid."""
    case = default_case().with_overrides({"material.E": modulus, "drive.kind": "static"})
    assert build_grid(case).kind == ("fixed" if modulus == 1e9 else "edge")


def test_static_pull_off_falls_to_jkr_above_maugis_dugdale():
    """Pull-off / (1.5 pi R gamma) at mu = 2.7, 12.7, 59: monotone to 1, > MD.

    The finite-range law sits above MD at lambda = 1.16 mu (docs/model.md
    eq 8 has a longer tail than the Dugdale step), both tending to JKR.
    Measured: 1.0389, 1.0050, 1.0008 against MD 1.0005, 1.0000, 1.0000.
    """
    moduli = (1e9, 1e8, 1e7)
    values = np.array([ratio(static_run(E, **({"grid": "edge"}))) for E in moduli])
    md = np.array([md_pull_off_ratio(MAUGIS_PER_TABOR * tabor(E)) for E in moduli])
    assert np.all(np.diff(values) < 0)
    assert np.all(values > md)
    # the excess over JKR shrinks about like mu^-1.1 (measured): at mu = 59
    # it is below 0.2 %
    assert values[-1] - 1 < 2e-3
    # the edge grid reproduces the graded grid at mu = 2.7 (its fine zone
    # resolves the edge there: 1.03869)
    assert values[0] == pytest.approx(ratio(static_run(1e9)), rel=5e-4)


def test_jkr_jump_out_and_contact_radius_at_large_tabor():
    """mu = 59: jump-out at the JKR fixed-grips point, a(F) on the JKR curve.

    JKR (E* = E/2, K = 4 E*/3): ``F = K a^3 / R - sqrt(6 pi w K a^3)``,
    jump-out under fixed grips at ``delta = -(3/4) (pi^2 w^2 R/E*^2)^(1/3)``.
    The finite range shifts h0 by about z0 and the radius by the
    adhesive-zone width; the tolerances are the measured deviation at
    mu = 59 with a margin, which is below the same deviation at mu = 12.7
    (JKR is the limit, approached as mu grows).
    """
    errors = {}
    for modulus in (1e8, 1e7):
        res = static_run(modulus, grid="edge")
        out = [j for j in res.jumps if j.kind == "out"]
        assert len(out) == 1
        errors[modulus, "jump"] = abs(out[0].h0 - 0.75 * jkr_scale(modulus)) / jkr_scale(modulus)
        K = 4 / 3 * modulus / 2
        sel = res.on_branch(RETRACT) & (res.contact_radius > 0)
        a, F = res.contact_radius[sel], res.force[sel]
        jkr = K * a**3 / R - np.sqrt(6 * math.pi * GAMMA * K * a**3)
        errors[modulus, "force"] = float(np.abs(F - jkr).max() / (1.5 * math.pi * R * GAMMA))
    assert errors[1e7, "jump"] < errors[1e8, "jump"]
    assert errors[1e7, "force"] < errors[1e8, "force"]
    assert errors[1e7, "jump"] < 0.02
    assert errors[1e7, "force"] < 0.02


def test_transfer_is_accurate_on_resolved_fields():
    """Cubic transfer: smooth fields to 1e-7, a resolved edge profile to 1e-4.

    Spline error ~ h^4 f^(4) / 384: 2e-8 measured for the Gaussian, where
    the outer spacing is 0.1 r.
    """
    spec = EdgeGridSpec(fine=1e-3, growth=1.1, extent=30.0, pre_scale=3.0)
    old = 2.0 * reference_nodes(spec, 2.0)
    new = 2.0 * (1 + 3e-3) * reference_nodes(spec, 2.0)  # the edge moved by 3 spacings
    smooth = np.exp(-old**2 / 4)
    assert np.abs(transfer(smooth, old, new) - np.exp(-new**2 / 4)).max() < 1e-7

    def crack(r, a):  # a crack-like opening regularized over the fine spacing
        x = (r - a) / 1e-3
        return np.sqrt(0.5 * (x + np.sqrt(x * x + 4.0)))

    inside = new <= old[-1]  # beyond, the transfer assumes the 1/r far-field decay
    err = transfer(crack(old, 2.0), old, new[inside]) - crack(new[inside], 2.0)
    assert np.abs(err).max() < 1e-4 * crack(new, 2.0).max()


def test_transfer_is_the_clamped_not_a_knot_spline_for_any_number_of_fields():
    """The transfer solves the spline's slope system itself (LAPACK gtsv): it is scipy's
    CubicSpline with zero slope on the axis and not-a-knot at the end (round-off apart:
    measured 2.5e-15 relative), for one field, a stack of fields, and none (an elastic
    body's empty Kelvin-Voigt history); beyond the old grid the 1/r far-field decay."""
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(7)
    for n, shape in ((3, ()), (4, (2,)), (57, ()), (370, (3, 2))):
        old = np.concatenate(([0.0], np.cumsum(0.01 + rng.random(n - 1))))
        new = np.sort(rng.random(2 * n) * 1.2 * old[-1])
        values = rng.standard_normal(shape + (n,))
        spline = CubicSpline(old, values, axis=-1,
                             bc_type=((1, np.zeros(shape)), "not-a-knot"))
        inside = new <= old[-1]
        got = transfer(values, old, new)
        assert got.shape == shape + (2 * n,)
        np.testing.assert_allclose(got[..., inside], spline(new[inside]), rtol=0,
                                   atol=1e-13 * np.abs(values).max())
        np.testing.assert_allclose(got[..., ~inside],
                                   values[..., -1:] * old[-1] / new[~inside], rtol=1e-14)
    assert transfer(np.empty((0, 5)), np.arange(5.0), np.arange(7.0) / 2).shape == (0, 7)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("n_points", 300, "n_points: has no meaning with grid = 'edge'"),
        ("r_fine", 1e-6, "r_fine: has no meaning with grid = 'edge'"),
        ("pressure_order", 2, "pressure_order: must be 1 with grid = 'edge'"),
        ("method", "picard", "grid: 'edge' is for method = 'newton'"),
    ],
)
def test_edge_grid_rejects_meaningless_keys(key, value, match):
    with pytest.raises(CaseError, match=match):
        default_case().with_overrides({"numerics.grid": "edge", f"numerics.{key}": value})


def test_out_of_reach_grid_is_refused_before_work():
    """A fixed grid too large for memory/time: exit-2 error with what to change."""
    case = default_case().with_overrides({"material.E": 1e7, "drive.kind": "static",
                                          "numerics.dr": 1e-12})
    with pytest.raises(CaseError, match=r"numerics.dr: gives \d+ grid points: about .* GB.*"
                                        r"grid = 'edge'"):
        build_grid(case)


def x_edge(modulus):
    """Width (m) of the adhesive zone at a contact edge (halfspace.model.edge_zone_width)."""
    return math.pi / 64 * modulus * Z0**2 / GAMMA


@pytest.mark.parametrize("modulus, measured", [(1e9, 1.85), (1e7, 2.27)])
def test_edge_grid_converges_with_observed_order(modulus, measured):
    """Static pull-off at mu = 2.7 and 59 under refinement of the edge grid.

    Each level halves the edge spacing ``dr`` and ``growth - 1`` (the
    grading slopes and the interior spacing); the band widths are fixed
    lengths (in x_edge), so the levels refine one discretization. Measured
    (docs/halfspace.md), dr = x_edge x 1, 1/2, 1/4 (the default), 1/8,
    1/16: mu = 2.7 (E = 1e9) 1.038898, 1.038529, 1.038427 here (orders
    1.85 for these three, 1.89 and 1.96 for the finer triples at E =
    1.01e9); mu = 59 (E = 1e7) 1.000538, 1.000386, 1.000354 here (order
    2.27; 2.20 and 2.13 for the finer triples). The coarsest three levels
    here: their order within 0.3 of the measured one (the spread of the
    orders between level triples is 0.15).
    """
    fine = x_edge(modulus) / 4
    values = [ratio(static_run(modulus, grid="edge", dr=fine * f, growth=1 + 0.1 * f))
              for f in (4.0, 2.0)] + [ratio(static_run(modulus, grid="edge"))]
    d1, d2 = values[0] - values[1], values[1] - values[2]
    assert d1 > 0 and d2 > 0  # monotone convergence from above
    order = math.log2(d1 / d2)
    assert abs(order - measured) < 0.3
    # Richardson: the default is within its own error estimate of the limit
    # (3.7e-5 at mu = 2.7, 9e-6 at 59)
    assert d2 / (2**order - 1) < 5e-5


def test_static_pull_off_is_monotone_at_large_tabor():
    """mu = 30, 59, 131 on the default grid: strictly falling toward 1, above MD.

    Measured 1.001090, 1.000354, 1.000092 against the default's discretization
    error (its distance from the Richardson limit of the levels above):
    9e-6 at mu = 59, 6e-6 at mu = 120, 8e-6 at 270. Each step must fall by
    more than 2e-5, twice the largest error, so the ordering is the
    physics and not the grid.
    """
    moduli = (modulus_at(30.0), 1e7, 3e6)
    values = np.array([ratio(static_run(E, grid="edge")) for E in moduli])
    md = np.array([md_pull_off_ratio(MAUGIS_PER_TABOR * tabor(E)) for E in moduli])
    assert np.all(-np.diff(values) > 2e-5)
    assert np.all(values > md)
    assert np.all(values > 1)


def test_force_slope_matches_finite_difference():
    """dF/dh0 from one back-substitution equals the finite difference."""
    from halfspace.equilibrium import StepProblem, force_slope, newton
    from halfspace.grids import build_model

    model = build_model(default_case())
    problem = StepProblem(model, model.compliance(1e9), np.zeros(model.n))
    h0, dh = 4.5, 1e-5  # just before the jump in (z0), the bulge at its largest
    ev, _ = newton(problem, np.zeros(model.n), h0, tol=1e-10, max_iter=60)
    up, _ = newton(problem, ev.u, h0 + dh, tol=1e-10, max_iter=60)
    down, _ = newton(problem, ev.u, h0 - dh, tol=1e-10, max_iter=60)
    fd = (up.force - down.force) / (2 * dh)
    assert force_slope(problem, ev) == pytest.approx(fd, rel=1e-5)


def test_viscoelastic_loop_on_the_edge_grid_matches_the_fixed_grid():
    """Case 3 to -4 nm at 1 um/s (mu = 2.7): edge grid vs fixed graded grid.

    Two discretizations of one loop. Measured: pull-off 877.43 nN (edge,
    2214 steps, the grid moved at 2001 of them) and 875.29 nN (graded
    default); the graded grid refined to dr = 1.5 nm with step_tol / 4
    gives 876.35 nN, so each is 0.12 % from it, on either side.
    """
    base = default_case().with_overrides({"drive.turn": -4e-9})
    edge = halfspace.solve(base.with_overrides({"numerics.grid": "edge"}))
    fixed = halfspace.solve(base)
    assert edge.settings["grid"] == "edge" and edge.diagnostics["n_grid_moves"] > 100
    assert pull_off_force(edge) == pytest.approx(pull_off_force(fixed), rel=4e-3)
    assert edge.contact_radius.max() == pytest.approx(fixed.contact_radius.max(), rel=1e-2)
