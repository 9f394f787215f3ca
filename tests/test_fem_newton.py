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
        "fem.size_slope": 0.5, "fem.max_element_size": 0.4e-6, "fem.newton_tol": 1e-12,
    })


@pytest.mark.parametrize("relaxation", ["proportional", "shear"])
def test_condensed_equals_full_newton(relaxation):
    """Also the bulk fields: proportional relaxation steps on the surface alone
    (fem.stepping, "surface-only stepping") and rebuilds u, strain and
    internal variables on demand; full Newton carries them in the bulk."""
    last = {}

    def keep(method):
        return lambda system, state, index: last.__setitem__(method, state)

    fast = solve(_short_case("condensed", relaxation), on_step=keep("condensed"))
    full = solve(_short_case("full", relaxation), on_step=keep("full"))
    a, b = last["condensed"], last["full"]
    for name in ("u", "eps", "hist"):
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-7 * np.abs(y).max())
    assert len(fast) == len(full)
    np.testing.assert_allclose(fast.t, full.t, rtol=1e-12)
    for name in ("force", "u0", "h_center"):
        a, b = getattr(fast, name), getattr(full, name)
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(b).max())
    assert fast.diagnostics["n_factorizations"] >= 1
