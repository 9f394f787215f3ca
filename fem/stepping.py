"""One time (or load) step of the viscoelastic sphere with the surface force.

:class:`StepSystem` owns the bulk factorizations (cached per algorithmic
modulus: one for the whole run in the proportional form, whose step
stiffness is a scalar multiple of one matrix; one per step size in the
shear form) and advances a :class:`State` to a new (t, h0) with either
the surface-condensed Newton (``condensed``) or the plain full Newton
(``newton``). States are never mutated.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from fem.forms import stress
from fem.linear import SurfaceFactor, surface_ordering
from fem.local import ContactLocal
from fem.material import SphereLaw
from fem.model import Model
from fem.newton import NewtonInfo, newton_condensed, newton_full

__all__ = ["State", "StepSystem", "step_load", "step_update"]

log = logging.getLogger(__name__)
#: default zone of the contact-local block: gaps within this many z0 of the
#: smallest (the far-field iteration then contracts by ~0.1 per update)
LOCAL_GAP_Z0 = 3.0


@dataclass(frozen=True)
class State:
    """Solution at one instant (SI): displacements, strains, internal variables."""

    t: float  #: s
    h0: float  #: m
    u: np.ndarray  #: m, all DOFs
    eps: np.ndarray  #: (4, nel, nqp) strain (rr, zz, tt, rz engineering)
    hist: np.ndarray  #: (n_terms, 4, nel, nqp) Pa, viscous stresses of the Maxwell branches


def step_load(law: SphereLaw, strain, state: State, dt: float) -> tuple[float, np.ndarray]:
    """Algorithmic modulus (Pa) and history load vector (N) of a step dt (s).

    The step stiffness is ``law.lame(modulus)``; the equilibrium of the
    step is ``A u = b + f_external``.
    """
    prony = law.prony
    decay, g = prony.step_factors(dt)
    sig_old = stress(law.lam_r, law.mu_r, state.eps)
    history = np.tensordot(decay, state.hist, axes=1) - np.sum(prony.moduli * g) * sig_old
    return prony.algorithmic(dt), -strain.force(history)


def step_update(law: SphereLaw, strain, state: State, dt: float, u: np.ndarray):
    """New strain and internal variables after a step to displacement u."""
    prony = law.prony
    decay, g = prony.step_factors(dt)
    eps = strain.strain(u)
    d_sig = stress(law.lam_r, law.mu_r, eps - state.eps)
    hist = decay[:, None, None, None] * state.hist + (prony.moduli * g)[:, None, None, None] * d_sig
    return eps, hist


class StepSystem:
    """Step solver for one model and law.

    Parameters
    ----------
    model, law
        Discretization and material.
    method
        ``"local"`` (contact-local block, :mod:`fem.local`),
        ``"condensed"`` (the whole surface block) or ``"newton"``.
    tol
        Newton tolerance on ``max |du_z|``, m.
    max_iterations
        Newton iteration limit per step.
    local_gap, far_tol
        m; zone and far-field tolerance of the contact-local block.
    """

    def __init__(self, model: Model, law: SphereLaw, method: str, *, tol: float,
                 max_iterations: int, local_gap: float | None = None,
                 far_tol: float | None = None):
        self.model, self.law, self.method = model, law, method
        self.tol, self.max_iterations = tol, max_iterations
        self.local_gap = local_gap if local_gap is not None else LOCAL_GAP_Z0 * model.traction.forces.z0
        self.far_tol = far_tol if far_tol is not None else tol
        self._order = None
        self._factors: dict = {}
        self.n_factorizations = 0
        self.factor_seconds = 0.0

    # -- linear algebra -------------------------------------------------------
    def _factor(self, modulus: float):
        """(factor, scale): ``A(modulus) = scale * factor.A``."""
        law = self.law
        if law.proportional:
            key, scale = "unit", modulus
        else:
            key, scale = float(f"{modulus:.12g}"), 1.0
        if key not in self._factors:
            lam, mu = law.lame(1.0) if key == "unit" else law.lame(modulus)
            A = self.model.stiffness(lam, mu)
            if self._order is None:
                self._order = surface_ordering(A, self.model.free, self.model.surface)
            f = SurfaceFactor(A, self._order, len(self.model.surface))
            self.n_factorizations += 1
            self.factor_seconds += f.seconds
            if self.method == "local":
                f.local = ContactLocal(f.schur, self.model.traction, local_gap=self.local_gap)
                self.factor_seconds += f.local.seconds
            self._factors[key] = f
        return self._factors[key], scale

    def stiffness(self, modulus: float):
        return self.model.stiffness(*self.law.lame(modulus))

    # -- states -----------------------------------------------------------------
    def zero_state(self, t: float, h0: float) -> State:
        m = self.model
        nel, nqp = m.strain.shape
        n_terms = len(self.law.prony.moduli)
        return State(t, h0, np.zeros(m.basis.N), np.zeros((4, nel, nqp)),
                     np.zeros((n_terms, 4, nel, nqp)))

    def relaxed(self, state: State, h0: float, t: float | None = None) -> tuple[State, NewtonInfo]:
        """Equilibrium with the relaxed modulus (no history) at ``h0``."""
        u, info = self._solve(self.law.prony.long_term, np.zeros(self.model.basis.N), h0, state.u)
        return State(state.t if t is None else t, h0, u, self.model.strain.strain(u),
                     np.zeros_like(state.hist)), info

    def advance(self, state: State, t: float, h0: float) -> tuple[State, NewtonInfo]:
        """Viscoelastic step from ``state`` to time t (s) and h0 (m)."""
        modulus, b = step_load(self.law, self.model.strain, state, t - state.t)
        u, info = self._solve(modulus, b, h0, state.u)
        eps, hist = step_update(self.law, self.model.strain, state, t - state.t, u)
        return State(t, h0, u, eps, hist), info

    def _solve(self, modulus: float, b: np.ndarray, h0: float, u_guess: np.ndarray):
        m = self.model
        if self.method == "newton":
            A = self.stiffness(modulus)
            return newton_full(A, b, m.free, m.surface, m.traction, h0, u_guess,
                               tol=self.tol, max_iterations=self.max_iterations)
        factor, scale = self._factor(modulus)
        u_b = factor.solve(b) / scale
        if self.method == "local":
            s, info = factor.local.solve(scale, u_b[m.surface], h0, u_guess[m.surface],
                                         tol=self.tol, far_tol=self.far_tol,
                                         max_iterations=self.max_iterations)
        else:
            s, info = newton_condensed(scale * factor.schur, u_b[m.surface], m.traction, h0,
                                       u_guess[m.surface], tol=self.tol,
                                       max_iterations=self.max_iterations)
        f, _ = m.traction.force_vector(s, h0)
        load = np.zeros(m.basis.N)
        load[m.surface] = f
        u = u_b + factor.solve(load) / scale
        u[m.surface] = s  # identical up to round-off; keep the converged values
        return u, info
