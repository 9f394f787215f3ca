"""The contact-local nonlinear block equals the whole surface block.

``fem.method = "local"`` runs Newton only on the surface DOFs near the
contact and lags the far-field traction (:mod:`fem.local`); the far
field is iterated to ``far_tol``, so the drive must reproduce the whole
surface block (``"condensed"``, itself checked against full Newton in
test_fem_newton.py), and the reported far-field change must bound the
error when the iteration is cut short.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from fem.model import build_model
from fem.settings import resolve
from fem.solver import solve
from fem.stepping import StepSystem
from vecontact.case import default_case

#: R_s = 20 um with a coarse bulk (the surface mesh is the default one)
BASE = {"geometry.radius": 20e-6, "fem.size_slope": 0.6, "fem.max_element_size": 2e-6}


def drive_case():
    """Approach 3 nm -> jump in -> -0.5 nm."""
    return default_case().with_overrides({**BASE, "drive.start": 3e-9, "drive.turn": -0.5e-9})


@functools.cache
def whole_surface_block():
    """The drive on the whole surface block: the reference of both local-block paths."""
    return solve(drive_case().with_overrides({"fem.method": "condensed"}))


def test_local_block_equals_whole_surface_block_on_a_drive():
    """Approach 3 nm -> jump in -> -0.5 nm at R_s = 20 um.

    Both Newton paths converge to 1e-9 z0 and the far field to the same
    limit, so the curves agree to round-off times the conditioning; 1e-6
    of the largest value is the required bound (observed ~1e-9).
    """
    case = drive_case()
    local = solve(case)
    whole = whole_surface_block()
    assert local.method == "local" and len(local) == len(whole)
    np.testing.assert_allclose(local.t, whole.t, rtol=1e-12)
    for name in ("force", "u0", "h_center", "contact_radius"):
        a, b = getattr(local, name), getattr(whole, name)
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max())
    d = local.diagnostics
    n_surface = local.settings["n_surface_dofs"]
    assert d["max_block_size"] < n_surface
    assert np.all(whole.diagnostics["block_size"][1:] == n_surface)
    # the zone follows the contact: it grows as the contact does
    block = d["block_size"]
    assert block.max() > block[1]
    assert d["max_far_error_m"] <= case.fem.far_tol * case.forces.z0
    assert 0.0 <= d["max_far_contraction"] < 0.5


def test_cg_path_of_the_local_block_equals_the_chord_path_of_the_whole_block(monkeypatch):
    """The same drive with the CG Newton (fem.newton: kept factors precondition CG; used from
    CG_MIN_BLOCK DOFs, so from ~1000 at R_s = 100 um) forced on the contact-local block,
    against the whole surface block on its chord path (840 DOFs). Both converge to 1e-9 z0
    (the CG path by its error estimate), the far field to 1e-7 z0: 1e-6 of the largest value
    is the required bound, as above."""
    import fem.newton

    case = drive_case()
    whole = whole_surface_block()
    assert whole.diagnostics["n_cg"] > 0  # chord solves
    monkeypatch.setattr(fem.newton, "CG_MIN_BLOCK", 1)
    local = solve(case)
    d = local.diagnostics
    assert len(local) == len(whole)
    np.testing.assert_allclose(local.t, whole.t, rtol=1e-12)
    for name in ("force", "u0", "h_center", "contact_radius"):
        a, b = getattr(local, name), getattr(whole, name)
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max())
    assert d["n_cg"] > 0 and d["n_block_factorizations"] > 0
    assert 0.0 <= d["max_far_contraction"] < 0.5


@pytest.fixture(scope="module")
def step_setup():
    case = default_case().with_overrides(BASE)
    res = resolve(case)
    model = build_model(res.spec, case.forces, mirror=res.mirror)
    z0 = case.forces.z0
    whole = StepSystem(model, res.law, "condensed", tol=1e-9 * z0, max_iterations=60)
    return case, res, model, whole


@pytest.mark.parametrize("h0", [3e-9, 1e-9])  # before contact; relaxed jump into contact
def test_far_field_estimate_bounds_the_lag_error(step_setup, h0):
    """One step from the same state with a small zone and a loose far_tol.

    The iteration stops after its first far-field update, so the result
    carries a real lag error; the reported last change must bound it
    (it is ``q / (1 - q)`` times too large for a contraction q < 1/2).
    Tightening far_tol shrinks the error with it.
    """
    case, res, model, whole = step_setup
    z0 = case.forces.z0
    start, _ = whole.relaxed(whole.zero_state(0.0, h0), h0)
    ref, _ = whole.advance(start, 1e-4, h0 - 0.1e-9)
    errors = []
    for far_tol in (1.0, 1e-9):
        local = StepSystem(model, res.law, "local", tol=1e-9 * z0, max_iterations=60,
                           local_gap=0.5 * z0, far_tol=far_tol * z0)
        new, info = local.advance(start, 1e-4, h0 - 0.1e-9)
        err = np.max(np.abs(local.surface(new) - whole.surface(ref)))
        assert info.active < len(model.surface)
        assert info.far_error > 0.0 and err <= info.far_error
        errors.append(err)
    assert errors[1] < 0.1 * errors[0]
