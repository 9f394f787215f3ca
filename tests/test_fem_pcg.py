"""CG with a kept Cholesky factor (fem.newton.pcg) solves the changed Hessian.

The condensed Hessian is ``K - T`` (K dense SPD, T the sparse banded
traction tangent). A factor of ``K - T_f`` from an earlier iterate
preconditions CG on ``K - T``; the products with K come from the CG
recurrences, so the test compares against a dense direct solve.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from fem.newton import HessianFactor, pcg


def _problem(n=300, k=12, seed=0):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    K = A @ A.T / n + np.eye(n)  # SPD, condition ~ 5
    band = -0.2 * rng.random(n)  # a repulsive (negative) tangent: K - T stays SPD
    T_f = sp.diags([band], [0], format="csr")
    change = np.zeros(n)
    change[n // 2:n // 2 + k] = -2.0 * rng.random(k)  # the tangent moves on k DOFs (an edge)
    T = sp.diags([band + change], [0], format="csr")
    factor = HessianFactor(sla.cho_factor(K - T_f.toarray()), T_f)
    return K, T, factor, rng.standard_normal(n)


def test_pcg_solves_the_changed_hessian_in_few_iterations():
    """A change of rank k leaves k + 1 distinct eigenvalues of M^-1 H: CG needs about k + 1
    iterations (exactly, in exact arithmetic; 3 spare for round-off). The answer matches the
    direct solve to its error estimate: here H >= M (the change is repulsive), so the error
    H^-1 r is at most about the last correction M^-1 r (factor 10 for the max norm)."""
    K, T, factor, b = _problem()
    H = K - T.toarray()
    exact = np.linalg.solve(H, b)
    x, Hx, solves, err = pcg(factor, T, b, atol=1e-12 * np.abs(exact).max(), rel=1e-12)
    assert solves <= 12 + 3
    np.testing.assert_allclose(x, exact, rtol=0, atol=10 * max(err, 1e-12 * np.abs(exact).max()))
    # the returned product is (K - T) x, from the recurrences, to round-off
    np.testing.assert_allclose(Hx, H @ x, rtol=0, atol=1e-10 * np.abs(b).max())


def test_pcg_relative_stop_and_fresh_factor():
    """With the Hessian's own factor the first preconditioned residual is the answer (two solves:
    the direction and the check); a loose relative target stops early with a bounded error."""
    K, T, _, b = _problem()
    H = K - T.toarray()
    exact = np.linalg.solve(H, b)
    own = HessianFactor(sla.cho_factor(H), T)
    x, _, solves, _ = pcg(own, T, b, atol=0.0, rel=1e-8)
    assert solves <= 2
    np.testing.assert_allclose(x, exact, rtol=0, atol=1e-10 * np.abs(exact).max())
    _, T2, factor, _ = _problem()
    x, _, solves, err = pcg(factor, T2, b, atol=0.0, rel=1e-2)
    assert err <= 1e-2 * np.abs(x).max()
    assert np.abs(x - exact).max() <= 10 * err


@pytest.mark.parametrize("shift", [5.0, 50.0])
def test_pcg_refuses_negative_curvature(shift):
    """An attractive tangent that makes K - T indefinite: CG reports it (None) instead of
    returning a step toward the saddle; the caller then factors and takes a trust-region step."""
    K, T, factor, b = _problem()
    lam_min = np.linalg.eigvalsh(K)[0]
    T_bad = T + sp.identity(len(b), format="csr") * (lam_min + shift)
    assert np.linalg.eigvalsh(K - T_bad.toarray())[0] < 0
    assert pcg(factor, T_bad, b, atol=0.0, rel=1e-12) is None
