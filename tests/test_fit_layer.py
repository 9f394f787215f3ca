"""Fitting a film: the forward model runs the case's layer and probe.

A synthetic curve of a bonded layer (nu = 0.3, chi = sqrt(R delta)/t ~ 0.5:
a film as thin as the contact is wide) is fitted for E with the thickness
fixed, and again with the half space. Small and cheap, as the round trips
of tests/test_fit.py: R = 1 um, 5 nm -> -3 nm -> 5 nm at 1 um/s, an elastic
material, weak adhesion (A = 1e-20 J: 2 pi R gamma = 5 nN against about
100 nN of contact force, so the layer acts on a Hertz-like force), E and the
force baseline free, the contact point known.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from compare.reference import dimitriadis_factor
from fit.engine import FitSettings, fit_curves
from fit.forward import Drive, _path_case
from fit.output import case_toml
from fit.synthetic import synthetic_curve
from halfspace import solve
from halfspace.layer import transfer_minus_one
from vecontact.case import default_case, load_case

E = 1e9
SMALL = {"geometry.radius": 1e-6, "drive.start": 5e-9, "drive.turn": -3e-9, "material.E": E,
         "forces.hamaker": 1e-20}
POISSON = 0.3
THICKNESS = math.sqrt(1e-6 * 3e-9) / 0.5  # m: chi = 0.5 at the drive's depth
LAYER = {"sample": {"thickness": THICKNESS, "base": "bonded", "poisson": POISSON}}
SETTINGS = FitSettings(n_starts=1, n_bins=30, workers=1, nuisance=("data.force_offset",))


def test_the_forward_run_and_the_fitted_case_keep_the_layer_and_the_probe(tmp_path):
    case = default_case().with_overrides({**LAYER, "geometry.probe": "cone",
                                          "geometry.half_angle": 1.2})
    drive = Drive(np.array([0.0, 1e-2]), np.array([5e-9, -3e-9]))
    for coarse in (True, False):
        run = _path_case(case, drive, 0.0, coarse=coarse)
        assert run.sample == case.sample and run.geometry == case.geometry
        assert run.drive.kind == "path"
    (tmp_path / "fitted_case.toml").write_text(case_toml(case.to_dict()))  # as fit/output.py does
    fitted = load_case(tmp_path / "fitted_case.toml")
    assert fitted.sample == case.sample and fitted.geometry == case.geometry


@pytest.fixture(scope="module")
def film():
    truth = default_case().with_overrides({**SMALL, **LAYER})
    curve = synthetic_curve(truth, 1e-6, n_points=200, noise=0.01, force_offset=2e-8, seed=0)
    start = {"material.E": 1.3 * E}
    on_layer = fit_curves(truth.with_overrides(start), [curve], {"material.E": None},
                          settings=SETTINGS)
    half = fit_curves(default_case().with_overrides({**SMALL, **start}), [curve],
                      {"material.E": None}, settings=SETTINGS)
    return truth, on_layer, half


def test_a_film_fitted_with_its_thickness_recovers_e(film):
    """Within 5 % and 3 sigma (the tolerance of the elastic round trips of tests/test_fit.py)."""
    _, on_layer, _ = film
    p = on_layer.parameters()["material.E"]
    assert on_layer.optimizer["converged"] and p["identified"]
    assert abs(p["value"] / E - 1) < 0.05 and abs(p["value"] - E) < 3 * p["sigma"]
    assert on_layer.case.sample == film[0].sample  # and the fitted case keeps the layer


def test_the_half_space_fit_of_a_film_is_biased_stiff(film):
    """The bottom effect: the half space explains the film's force with a larger E.

    For a bonded layer the force at depth delta is the half space's times
    ``1 + c1 chi + ...`` (``c1 = -2 alpha_0 / pi`` the first-order rigid shift,
    the higher terms positive), ``chi = sqrt(R delta) / t``. A least-squares
    scale of the Hertz-like force ``~ delta^3/2`` on depths uniform in time
    weights chi by ``F^2 ~ delta^3``: its mean is (8/9) of the deepest chi,
    so ``E_fit / E > 1 + (8/9) c1 chi_max``. It cannot exceed the deepest
    point's ratio, Dimitriadis et al.'s series there, which the layer kernel
    exceeds by 4.5 % at chi = 0.5 (docs/halfspace.md).
    """
    truth, _, half = film
    p = half.parameters()["material.E"]
    deepest = -float(solve(truth).u0.min())
    chi = math.sqrt(truth.radius * deepest) / THICKNESS
    alpha = quad(lambda x: transfer_minus_one(x, "bonded", POISSON), 0, 60, limit=400)[0]
    c1 = -2 * alpha / math.pi
    ratio = p["value"] / E
    assert ratio - 1 > 10 * p["sigma"] / E  # a bias, not noise
    assert 1 + 8 / 9 * c1 * chi < ratio < 1.05 * float(dimitriadis_factor(chi, POISSON, "bonded"))
