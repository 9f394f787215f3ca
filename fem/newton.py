r"""Globalized Newton for one step: surface-condensed (fast) and full.

Each step minimizes the incremental energy

.. math:: \Pi(u) = \tfrac12 u^T A u - b^T u + \Phi(u_S),\qquad
          \Phi = \frac1c \int W(h)\,dA

(A: algorithmic bulk stiffness of the step, b: history load, Phi: the
interaction energy of :class:`fem.traction.SurfaceTraction`). The bulk is
linear, so eliminating it leaves a dense problem on the surface block:
``Pi(s) = 1/2 (s - s_b)^T S (s - s_b) + Phi(s)`` with ``S`` the Schur
complement and ``s_b`` the surface part of ``A^-1 b``.

Both paths use the same globalization: a Newton direction from the
Hessian, shifted (Levenberg-Marquardt) until it is positive definite
where the step problem has lost convexity (the jumps into and out of
contact), and a backtracking line search on Pi that keeps every gap
positive. Where a branch of equilibria ends, the descent lands on the
next stable branch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import splu

__all__ = ["NewtonInfo", "NewtonFailure", "newton_condensed", "newton_full"]

log = logging.getLogger(__name__)


class NewtonFailure(RuntimeError):
    """A step problem that did not converge (the stepper retries smaller)."""


@dataclass
class NewtonInfo:
    iterations: int
    shifted: int  #: iterations that needed a Levenberg-Marquardt shift
    residual: float  #: final max |gradient| (N)


def _line_search(energy, x, d, grad_dot_d, gap_ok, max_halvings=40):
    e0 = energy(x)
    alpha = 1.0
    for _ in range(max_halvings):
        xn = x + alpha * d
        if gap_ok(xn):
            en = energy(xn)
            if en <= e0 + 1e-4 * alpha * grad_dot_d or abs(en - e0) <= 1e-14 * abs(e0):
                return xn, alpha
        alpha *= 0.5
    raise NewtonFailure("line search failed")


def _shifted_cholesky(H: np.ndarray):
    """Cholesky of H or of ``H + lam diag(H)`` with the smallest lam tried."""
    scale = np.abs(np.diag(H)).mean()
    lam = 0.0
    for _ in range(30):
        try:
            return sla.cho_factor(H + lam * scale * np.eye(len(H)), check_finite=False), lam > 0
        except np.linalg.LinAlgError:
            lam = 1e-6 if lam == 0.0 else lam * 10.0
    raise NewtonFailure("no positive definite shift found")


def newton_condensed(schur, s_b, traction, h0, s0, *, tol, max_iterations=60):
    """Solve the condensed step problem; return (s, NewtonInfo).

    ``tol`` is the convergence limit on ``max |delta s|`` (m).
    """
    s = s0.copy()

    def energy(x):
        d = x - s_b
        return 0.5 * d @ (schur @ d) + traction.energy(x, h0)

    def gap_ok(x):
        return bool(np.all(traction.gap(x, h0) > 0.0))

    shifted = 0
    for it in range(1, max_iterations + 1):
        f, _ = traction.force_vector(s, h0)
        g = schur @ (s - s_b) - f
        H = schur - traction.tangent(s, h0).toarray()
        cho, was_shifted = _shifted_cholesky(H)
        shifted += was_shifted
        d = -sla.cho_solve(cho, g, check_finite=False)
        if np.max(np.abs(d)) < tol and not was_shifted:
            return s + d, NewtonInfo(it, shifted, float(np.max(np.abs(g))))
        s, _ = _line_search(energy, s, d, g @ d, gap_ok)
    raise NewtonFailure(f"no convergence in {max_iterations} iterations")


def newton_full(A, b, free, surface, traction, h0, u0, *, tol, max_iterations=60):
    """Plain full-Newton reference: sparse LU of the whole Jacobian per iteration.

    Same energy, line search and convergence test as
    :func:`newton_condensed`; returns (u, NewtonInfo).
    """
    u = u0.copy()
    n = A.shape[0]
    P = sp.csr_matrix((np.ones(len(surface)), (surface, np.arange(len(surface)))),
                      shape=(n, len(surface)))

    def energy(x):
        return 0.5 * x @ (A @ x) - b @ x + traction.energy(x[surface], h0)

    def gap_ok(x):
        return bool(np.all(traction.gap(x[surface], h0) > 0.0))

    for it in range(1, max_iterations + 1):
        f, _ = traction.force_vector(u[surface], h0)
        g = A @ u - b - P @ f
        J = (A - P @ traction.tangent(u[surface], h0) @ P.T).tocsr()[free][:, free].tocsc()
        d = np.zeros(n)
        d[free] = -splu(J).solve(g[free])
        if np.max(np.abs(d[surface])) < tol:
            return u + d, NewtonInfo(it, 0, float(np.max(np.abs(g[free]))))
        u, _ = _line_search(energy, u, d, g[free] @ d[free], gap_ok)
    raise NewtonFailure(f"no convergence in {max_iterations} iterations")
