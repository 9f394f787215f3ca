r"""The static-like equilibrium problem of one step, and Newton for it.

Every half-space computation (static elastic curves, each implicit
viscoelastic step, each continuation point) solves, in the units of
:mod:`halfspace.model`,

.. math::

    F(u; h_0) = u - u_\mathrm{hist} + c\,\big(G\,p(h) + T\,p(h_\mathrm{tail})\big) = 0,
    \qquad h = h_0 + r^2/2 - u

for the nodal deformation ``u`` (positive = bulge toward the other body),
with an effective compliance ``c`` and a known history term
``u_hist`` (zero for an elastic body). The tail gap beyond the grid uses
the far-field decay ``u(s) = u_N r_N / s``.

The Jacobian is dense, ``J = I - c G diag(p'(h))`` (plus the tail column);
``sign(det J) > 0`` on stable branches of a drive-controlled path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from forces import VanDerWaals
from halfspace.model import Model

__all__ = ["Evaluation", "NewtonFailure", "StepProblem", "newton", "unit_law"]

#: the force law in the model units (p = h^-9 - h^-3): A = 6 pi, z0 = 1
unit_law = VanDerWaals(hamaker=6.0 * math.pi, z0=1.0)


class NewtonFailure(RuntimeError):
    """Newton did not converge (the caller shrinks the step or jumps)."""


@dataclass(frozen=True)
class Evaluation:
    """Residual and derivatives of :class:`StepProblem` at (u, h0)."""

    u: np.ndarray
    h0: float
    gap: np.ndarray
    pressure: np.ndarray
    q: np.ndarray  # G p + tail: the compliance field (without -c)
    residual: np.ndarray
    force: float  # nondimensional, positive = repulsive


@dataclass(frozen=True)
class StepProblem:
    """``F(u; h0) = u - u_hist + c q(u, h0)`` on the grid of ``model``."""

    model: Model
    compliance: float
    u_hist: np.ndarray

    def evaluate(self, u: np.ndarray, h0: float) -> Evaluation:
        m = self.model
        gap = h0 + 0.5 * m.r**2 - u
        p, _ = unit_law.traction(gap)
        tail_gap = h0 + 0.5 * m.s_tail**2 - u[-1] * m.r[-1] / m.s_tail
        p_tail, _ = unit_law.traction(tail_gap)
        q = m.G @ p + m.T_tail @ p_tail
        force = float(m.weights @ p + m.w_tail @ p_tail)
        residual = u - self.u_hist + self.compliance * q
        return Evaluation(u, h0, gap, p, q, residual, force)

    def jacobian(self, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
        """``dF/du`` (dense) and ``dF/dh0`` at an evaluation."""
        m = self.model
        _, dp = unit_law.traction(ev.gap)
        tail_gap = ev.h0 + 0.5 * m.s_tail**2 - ev.u[-1] * m.r[-1] / m.s_tail
        _, dp_tail = unit_law.traction(tail_gap)
        c = self.compliance
        J = m.G * (-c * dp)[None, :]
        J[np.diag_indices_from(J)] += 1.0
        J[:, -1] -= c * (m.T_tail @ (dp_tail * m.r[-1] / m.s_tail))
        dF_dh0 = c * (m.G @ dp + m.T_tail @ dp_tail)
        return J, dF_dh0


def det_sign(lu_piv: tuple[np.ndarray, np.ndarray]) -> int:
    """Sign of the determinant from an LU factorization."""
    lu, piv = lu_piv
    swaps = int(np.count_nonzero(piv != np.arange(len(piv))))
    neg = int(np.count_nonzero(np.diag(lu) < 0))
    return -1 if (swaps + neg) % 2 else 1


def max_step_fraction(gap: np.ndarray, du: np.ndarray, shrink: float = 0.7) -> float:
    """Largest alpha <= 1 so that no gap shrinks by more than ``shrink``."""
    closing = du > shrink * gap  # h - alpha du >= (1 - shrink) h
    if not closing.any():
        return 1.0
    return float(min(1.0, np.min(shrink * gap[closing] / du[closing])))


def newton(
    problem: StepProblem,
    u: np.ndarray,
    h0: float,
    *,
    tol: float,
    max_iter: int,
) -> tuple[Evaluation, dict]:
    """Damped Newton for ``F(u; h0) = 0`` from the guess ``u``.

    Converged when the update is below ``tol`` (in z0). The step is
    damped so that gaps stay positive and backtracked on ``|F|``.

    Returns the final evaluation and info: ``iterations``, ``residual``
    (max |F|), ``det_sign`` of the Jacobian at the solution.

    Raises
    ------
    NewtonFailure
        No convergence within ``max_iter`` iterations.
    """
    ev = problem.evaluate(u, h0)
    norm = np.abs(ev.residual).max()
    for it in range(1, max_iter + 1):
        J, _ = problem.jacobian(ev)
        lu = lu_factor(J, check_finite=False)
        du = -lu_solve(lu, ev.residual, check_finite=False)
        alpha = max_step_fraction(ev.gap, du)
        for _ in range(30):
            trial = problem.evaluate(ev.u + alpha * du, h0)
            trial_norm = np.abs(trial.residual).max()
            if trial_norm <= (1 - 1e-4 * alpha) * norm or trial_norm < tol:
                break
            alpha *= 0.5
        else:
            raise NewtonFailure(f"line search failed (|F| = {norm:.3g})")
        ev, norm = trial, trial_norm
        step = alpha * np.abs(du).max()
        if step < tol and alpha == 1.0 or norm < 1e-3 * tol:
            # the last factorization is within tol of the solution: its sign holds
            return ev, {"iterations": it, "residual": float(norm), "det_sign": det_sign(lu)}
    raise NewtonFailure(f"no convergence in {max_iter} iterations (|F| = {norm:.3g})")
