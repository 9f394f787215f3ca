"""The fast (surface-condensed) step solver equals plain full Newton."""

from __future__ import annotations

import numpy as np
import pytest

from fem.solver import solve
from vecontact.case import default_case


def _short_case(method: str, relaxation: str = "proportional"):
    return default_case().with_overrides({
        "geometry.radius": 2e-6, "drive.start": 4e-9, "drive.turn": 1.5e-9, "fem.method": method,
        "fem.relaxation": relaxation, "fem.pole_element_size": 2e-9, "fem.fine_radius": 80e-9,
        "fem.growth": 0.5, "fem.max_element_size": 0.4e-6, "fem.newton_tol": 1e-12,
    })


@pytest.mark.parametrize("relaxation", ["proportional", "shear"])
def test_condensed_equals_full_newton(relaxation):
    fast = solve(_short_case("condensed", relaxation))
    full = solve(_short_case("newton", relaxation))
    assert len(fast) == len(full)
    np.testing.assert_allclose(fast.t, full.t, rtol=1e-12)
    for name in ("force", "u0", "h_center"):
        a, b = getattr(fast, name), getattr(full, name)
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(b).max())
    assert fast.diagnostics["n_factorizations"] >= 1
