"""Surface traction: total force = 2 pi int p(h) r dr; tangent = finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fem.model import build_model
from forces import VanDerWaals
from meshes.graded import MeshSpec

R_S = 10e-6
LAW = VanDerWaals(1e-19, 0.5e-9)


@pytest.fixture(scope="module", params=[1.0, 2.0], ids=["flat", "sphere"])
def model(request):
    return build_model(MeshSpec(R_S, 2e-9, 300e-9, 0.3), LAW, mirror=request.param)


def _bump(r):
    """A prescribed smooth surface displacement u_z(r), m (bulge toward the flat)."""
    return -0.3e-9 * np.exp(-((r / 100e-9) ** 2))


@pytest.mark.parametrize("h0", [3e-9, 1.2e-9])
def test_total_force_matches_radial_integral(model, h0):
    s = _bump(model.surface_r)
    F = model.traction.total_force(s, h0)
    c = model.mirror

    def integrand(r):
        z = r * r / (R_S + math.sqrt(R_S * R_S - r * r))
        return 2 * math.pi * r * float(LAW.pressure(h0 + c * (z + _bump(r))))

    exact = quad(integrand, 0, R_S, points=[50e-9, 100e-9, 300e-9, 1e-6], limit=1000)[0]
    assert F == pytest.approx(exact, rel=2e-6)
    f, _ = model.traction.force_vector(s, h0)
    assert f.sum() == pytest.approx(F, rel=1e-8)  # partition of unity (equator node held)


def test_tangent_matches_finite_differences(model):
    h0 = 0.7e-9 + model.mirror * 0.3e-9  # smallest gap 0.7 nm: repulsive core
    s = _bump(model.surface_r)
    K = model.traction.tangent(s, h0)
    rng = np.random.default_rng(1)
    d = rng.standard_normal(len(s)) * 1e-13
    f_plus, _ = model.traction.force_vector(s + d, h0)
    f_minus, _ = model.traction.force_vector(s - d, h0)
    fd = (f_plus - f_minus) / 2
    np.testing.assert_allclose(K @ d, fd, rtol=0, atol=1e-5 * np.abs(fd).max())
    # the force is minus the gradient of the interaction energy
    e_plus = model.traction.energy(s + d, h0)
    e_minus = model.traction.energy(s - d, h0)
    f0, _ = model.traction.force_vector(s, h0)
    assert (e_plus - e_minus) / 2 == pytest.approx(-f0 @ d, rel=1e-6)
