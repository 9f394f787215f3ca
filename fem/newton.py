r"""Globalized Newton for one step: surface-condensed (fast) and full.

Each step minimizes the incremental energy

.. math:: \Pi(u) = \tfrac12 u^T A u - b^T u + \Phi(u_S),\qquad
          \Phi = \frac1c \int W(h)\,dA

(A: algorithmic bulk stiffness of the step, b: history load, Phi: the
interaction energy of :class:`fem.traction.SurfaceTraction`). The bulk is
linear, so eliminating it leaves a dense problem on the surface block:
``Pi(s) = 1/2 (s - s_b)^T S (s - s_b) + Phi(s)`` with ``S`` the Schur
complement and ``s_b`` the surface part of ``A^-1 b``.

Globalization. Where the Hessian is positive definite, both paths take
the Newton direction with a backtracking line search on Pi that keeps
every gap positive. Where the step problem has lost convexity (at and
past the folds that are the jumps into and out of contact), the
condensed path takes trust-region steps, solved exactly (Moré-Sorensen,
including the hard case) on the subspace of the gradient, a direction of
negative curvature (from an LDL^T factorization) and the previous step,
extended to a block Krylov subspace of the Hessian (block Lanczos).
So it leaves a degenerate saddle along negative curvature in a few steps
instead of creeping off it with shifted Newton steps, and the descent
lands on the next stable branch. The full path is a plain
reference and only line-searches. Once Newton converges quadratically
the condensed path keeps its Cholesky factor for chord steps while they
contract, and refactors when they stop doing so.

References
----------
J. J. Moré and D. C. Sorensen, SIAM J. Sci. Stat. Comput. 4, 553 (1983);
R. H. Byrd, R. B. Schnabel and G. A. Shultz, Math. Program. 40, 247 (1988);
J. Nocedal and S. J. Wright, *Numerical Optimization*, 2nd ed., ch. 4.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.linalg.lapack import dpotrs
from scipy.sparse.linalg import splu

from vecontact.errors import NewtonFailure

__all__ = ["NewtonInfo", "cho_solve", "newton_condensed", "newton_full"]

log = logging.getLogger(__name__)
#: block Krylov depth of the trust-region subspace
KRYLOV_BLOCKS = 8
#: keep the factor after a full Newton step this much smaller than the previous one
CHORD_ONSET = 0.1
#: and use it while every chord step shrinks at least this much
CHORD_CONTRACTION = 0.3
#: energy changes below this share of the energy are round-off
ENERGY_ROUNDOFF = 1e-14


@dataclass
class NewtonInfo:
    iterations: int
    shifted: int  #: iterations on an indefinite Hessian (trust-region steps)
    residual: float  #: final max |gradient| (N)
    active: int = 0  #: size of the nonlinear block (0: not reported)
    passes: int = 0  #: far-field updates of the contact-local block
    far_error: float = 0.0  #: m, last far-field change (bounds the lag error)
    contraction: float = 0.0  #: measured contraction of the far-field iteration
    #: Cholesky factor (scipy cho_factor) of the last Hessian used: for the
    #: caller's chord steps and as the start of the next step
    factor: object = field(default=None, repr=False, compare=False)


def _line_search(energy, x, d, grad_dot_d, gap_ok, step_limit, max_halvings=40):
    """Backtracking (Armijo) on the energy; the full step where the energy cannot tell.

    Near convergence the decrease ``-g.d`` falls below the round-off of
    the energy (~1e-16 of its parts), and comparing energies would cut
    good Newton steps at random; there a full step no longer than
    ``step_limit`` (m) is taken as it is.
    """
    e0 = energy(x)
    if -grad_dot_d <= 1e-12 * abs(e0) and np.max(np.abs(d)) <= step_limit and gap_ok(x + d):
        return x + d, 1.0
    alpha = 1.0
    for _ in range(max_halvings):
        xn = x + alpha * d
        if gap_ok(xn):
            en = energy(xn)
            if en <= e0 + 1e-4 * alpha * grad_dot_d or abs(en - e0) <= ENERGY_ROUNDOFF * abs(e0):
                return xn, alpha
        alpha *= 0.5
    raise NewtonFailure("line search failed")


def _trust_region_step(lam: np.ndarray, Q: np.ndarray, g: np.ndarray, radius: float):
    """Exact minimizer of ``g.d + d.H.d / 2`` over ``|d|_2 <= radius``.

    ``H = Q diag(lam) Q^T`` (ascending ``lam``). Returns the step and the
    model's predicted change (< 0).
    """
    gq = Q.T @ g
    tiny = 1e-12 * max(np.abs(lam).max(), 1e-300)
    if lam[0] > tiny:
        dq = -gq / lam
        if np.linalg.norm(dq) <= radius:
            return Q @ dq, float(gq @ dq + 0.5 * np.sum(lam * dq**2))
    lo = max(0.0, -lam[0]) + tiny
    upper = lam - lam[0] > tiny  # all but the lowest eigenspace
    if np.linalg.norm(gq[~upper]) <= tiny * radius and np.linalg.norm(
            gq[upper] / (lam[upper] + lo)) <= radius:
        # hard case: g has (almost) no component along the lowest mode;
        # move along it to the boundary
        dq = np.zeros_like(gq)
        dq[upper] = -gq[upper] / (lam[upper] - lam[0])
        dq[0] -= math.copysign(math.sqrt(max(radius**2 - dq @ dq, 0.0)), gq[0])
    else:
        # |d(sigma)| = |gq / (lam + sigma)| falls monotonically for sigma > lo:
        # bisect (in log scale) for |d| = radius
        a, b = lo, lo + np.linalg.norm(gq) / radius + np.abs(lam).max()
        for _ in range(200):
            mid = math.sqrt(a * b)
            if np.linalg.norm(gq / (lam + mid)) > radius:
                a = mid
            else:
                b = mid
            if b - a <= 1e-12 * b:
                break
        dq = -gq / (lam + b)
    return Q @ dq, float(gq @ dq + 0.5 * np.sum(lam * dq**2))


def _negative_curvature(H: np.ndarray) -> np.ndarray:
    """A direction v with ``v.H.v < 0`` from the LDL^T (Bunch-Kaufman) of H.

    With ``H = L D L^T``, ``v = L^-T z`` has ``v.H.v = z.D.z``; z is the
    lowest eigenvector of the most negative 1x1 or 2x2 block of D.
    """
    lu, D, perm = sla.ldl(H, lower=True, check_finite=False)
    n = len(H)
    a = np.diag(D).copy()
    off = np.append(np.diag(D, 1), 0.0)
    # lowest eigenvalue of each 2x2 block starting at i (off[i] != 0), else of d_ii
    c = np.append(a[1:], 0.0)
    block_low = 0.5 * (a + c) - np.hypot(0.5 * (a - c), off)
    low = np.where(off != 0.0, block_low, a)
    second = np.append(False, off[:-1] != 0.0)  # second row of a 2x2 block
    low[second] = np.inf
    i = int(np.argmin(low))
    z = np.zeros(n)
    if off[i] != 0.0:
        ev = np.array([off[i], low[i] - a[i]])
        if not np.any(ev):
            ev = np.array([1.0, 0.0])
        z[i:i + 2] = ev / np.linalg.norm(ev)
    else:
        z[i] = 1.0
    v = np.empty(n)
    v[perm] = sla.solve_triangular(lu[perm], z, lower=True, trans="T", check_finite=False)
    return v


def _block_krylov(H: np.ndarray, start: np.ndarray, blocks: int) -> np.ndarray:
    """Orthonormal basis of span{X, H X, ..., H^(blocks-1) X}: block Lanczos, full reorthogonalization."""
    Q, _ = np.linalg.qr(start)
    out, last = [Q], Q
    for _ in range(blocks - 1):
        W = H @ last
        for _ in range(2):  # classical Gram-Schmidt twice keeps it orthogonal
            for B in out:
                W -= B @ (B.T @ W)
        W, R = np.linalg.qr(W)
        keep = np.abs(np.diag(R)) > 1e-10 * np.abs(R).max(initial=0.0)
        if not keep.any():
            break
        last = W[:, keep]
        out.append(last)
    return np.hstack(out)


def cho_solve(cho, x):
    """``cho_solve`` without its per-call checks (it is called thousands of times)."""
    out, info = dpotrs(cho[0], x, lower=cho[1])
    if info != 0:  # pragma: no cover - LAPACK argument error
        raise ValueError(f"dpotrs failed ({info})")
    return out


def newton_condensed(schur, s_b, traction, h0, s0, *, tol, max_iterations=60,
                     start_factor=None):
    """Solve the condensed step problem; return (s, NewtonInfo).

    ``tol`` is the convergence limit on ``max |delta s|`` (m); only a
    Newton step on a positive definite Hessian can converge.
    ``start_factor``: Cholesky factor of an earlier Hessian of the same
    block (the previous step's) to begin with chord steps: between steps
    the Hessian changes only where the gap did, and a chord step costs
    two triangular solves against a factorization (~1/14 of it at
    n = 1400, measured).
    """
    s = s0.copy()
    radius = traction.forces.z0  # initial trust radius (m); adapted below

    def energy(x):
        d = x - s_b
        return 0.5 * d @ (schur @ d) + traction.energy(x, h0)

    def gap_ok(x):
        return bool(np.all(traction.gap(x, h0) > 0.0))

    n_trust, previous = 0, None
    chord, last = start_factor, math.inf  # Cholesky factor kept while Newton contracts fast
    for it in range(1, max_iterations + 1):
        f, _ = traction.force_vector(s, h0)
        g = schur @ (s - s_b) - f
        if chord is not None:
            # chord step with the factor of an earlier iterate: in the quadratic
            # regime the Hessian barely changes and refactoring is most of the cost
            d = -cho_solve(chord, g)
            size = np.max(np.abs(d))
            if size <= CHORD_CONTRACTION * last:
                if size < 0.5 * tol:  # error <= size / (1 - contraction)
                    return s + d, NewtonInfo(it, n_trust, float(np.max(np.abs(g))),
                                             active=len(s), factor=chord)
                s_new, alpha = _line_search(energy, s, d, g @ d, gap_ok, traction.forces.z0)
                s, previous, last = s_new, s_new - s, size
                if alpha < 1.0:
                    chord = None
                continue
            chord = None  # poor contraction: refactor at this iterate
        H = schur - traction.tangent(s, h0).toarray()
        try:
            cho = sla.cho_factor(H, check_finite=False)
        except np.linalg.LinAlgError:
            cho = None
        if cho is not None:
            d = -cho_solve(cho, g)
            size = np.max(np.abs(d))
            if size < tol:
                return s + d, NewtonInfo(it, n_trust, float(np.max(np.abs(g))), active=len(s),
                                         factor=cho)
            s_new, alpha = _line_search(energy, s, d, g @ d, gap_ok, traction.forces.z0)
            if alpha == 1.0 and size <= CHORD_ONSET * last:
                chord = cho  # quadratic convergence has set in
            s, previous, last = s_new, s_new - s, size
            continue
        last = math.inf
        n_trust += 1
        # trust region on the block Krylov subspace of the gradient, a direction
        # of negative curvature and the previous step: it holds the Cauchy step
        # and the lowest Ritz modes, at the cost of one LDL^T and a few dozen
        # products instead of a full eigendecomposition (~10x cheaper at n = 2700)
        start = [g, _negative_curvature(H)] + ([previous] if previous is not None else [])
        V = _block_krylov(H, np.column_stack(start), KRYLOV_BLOCKS)
        lam, W = np.linalg.eigh(V.T @ (H @ V))
        gv = V.T @ g
        e0 = energy(s)
        for _ in range(60):
            dv, predicted = _trust_region_step(lam, W, gv, radius)
            d = V @ dv
            trial = s + d
            ratio = -1.0
            if gap_ok(trial):
                actual = energy(trial) - e0
                ratio = actual / predicted if predicted < 0 else -1.0
                if abs(actual) <= ENERGY_ROUNDOFF * abs(e0) and predicted > -ENERGY_ROUNDOFF * abs(e0):
                    ratio = 1.0  # both below the round-off of the energy
            if ratio < 0.25:
                radius *= 0.25
            elif ratio > 0.75 and np.linalg.norm(d) > 0.99 * radius:
                radius *= 2.0
            if ratio > 0.0:
                s, previous = trial, d
                break
        else:
            raise NewtonFailure(f"trust region collapsed (radius {radius:.3g} m)")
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
        u, _ = _line_search(energy, u, d, g[free] @ d[free], gap_ok, traction.forces.z0)
    raise NewtonFailure(f"no convergence in {max_iterations} iterations")
