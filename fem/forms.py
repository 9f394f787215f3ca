r"""Axisymmetric small-strain forms on the (r, z) half-plane (scikit-fem).

Displacement ``u = (u_r, u_z)`` with quadratic triangles. Strain in the
order ``(rr, zz, tt, rz)``: ``eps_rr = du_r/dr``, ``eps_zz = du_z/dz``,
the hoop strain ``eps_tt = u_r / r`` evaluated at quadrature points
(which lie inside the triangles, so ``r > 0``), and the engineering shear
``gamma_rz = du_r/dz + du_z/dr``. Every integral carries the weight
``2 pi r`` (:func:`radius`), so forces are in N and the stiffness in N/m.

An isotropic stress ``lam tr(eps) I + 2 mu eps`` has the stiffness
``lam K_lam + mu K_mu`` with the two unit matrices of
:func:`unit_stiffness`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from skfem import BilinearForm, asm
from skfem.helpers import ddot, sym_grad, trace

__all__ = ["StrainOperator", "radius", "stress", "unit_stiffness"]


def radius(w) -> np.ndarray:
    """Cylindrical radius r (m) of the quadrature points of a form."""
    return w.x[0]


@BilinearForm
def _k_lam(u, v, w):
    r = radius(w)
    return (trace(sym_grad(u)) + u[0] / r) * (trace(sym_grad(v)) + v[0] / r) * 2.0 * math.pi * r


@BilinearForm
def _k_mu(u, v, w):
    r = radius(w)
    return 2.0 * (ddot(sym_grad(u), sym_grad(v)) + u[0] * v[0] / r**2) * 2.0 * math.pi * r


def unit_stiffness(basis) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``(K_lam, K_mu)``: stiffness of unit Lame coefficients, m."""
    return asm(_k_lam, basis).tocsr(), asm(_k_mu, basis).tocsr()


def stress(lam: float, mu: float, eps: np.ndarray) -> np.ndarray:
    """Isotropic stress ``(rr, zz, tt, rz)`` of the strain ``eps`` (4, ...)."""
    tr = eps[0] + eps[1] + eps[2]
    return np.stack((lam * tr + 2 * mu * eps[0], lam * tr + 2 * mu * eps[1],
                     lam * tr + 2 * mu * eps[2], mu * eps[3]))


class StrainOperator:
    """Sparse map from DOFs to strains at the quadrature points.

    ``strain(u)`` returns the (4, n_elements, n_qp) strain; ``force(s)``
    the internal force vector ``int B^T s 2 pi r`` (N) of a stress field
    ``s`` of that shape (Pa). Built once per basis; no element loops.
    """

    def __init__(self, basis):
        nel, nqp = basis.dx.shape
        self.shape = (nel, nqp)
        r = basis.mapping.F(basis.X)[0]  # (nel, nqp) physical radii
        self.r = r
        self.weights = (basis.dx * 2.0 * math.pi * r).ravel()
        rows = np.arange(nel * nqp).reshape(nel, nqp)
        comps = [[], [], [], []]
        for i, phi in enumerate(basis.basis):
            f = phi[0]
            cols = np.broadcast_to(basis.element_dofs[i][:, None], (nel, nqp))
            g = f.grad  # (2 comps, 2 derivs, nel, nqp)
            vals = (g[0, 0], g[1, 1], np.asarray(f)[0] / r, g[0, 1] + g[1, 0])
            for c in range(4):
                comps[c].append((vals[c].ravel(), cols.ravel()))
        n = basis.N
        self.B = []
        for c in range(4):
            data = np.concatenate([v for v, _ in comps[c]])
            col = np.concatenate([k for _, k in comps[c]])
            row = np.tile(rows.ravel(), len(comps[c]))
            keep = data != 0.0
            self.B.append(sp.csr_matrix((data[keep], (row[keep], col[keep])), shape=(nel * nqp, n)))
        self._BT = [b.T.tocsr() for b in self.B]

    def strain(self, u: np.ndarray) -> np.ndarray:
        """Strain (rr, zz, tt, rz-engineering) at quadrature points."""
        return np.stack([b @ u for b in self.B]).reshape(4, *self.shape)

    def force(self, s: np.ndarray) -> np.ndarray:
        """Internal force ``int B^T s dV`` (N) of a stress field (Pa)."""
        s = s.reshape(4, -1) * self.weights
        return self._BT[0] @ s[0] + self._BT[1] @ s[1] + self._BT[2] @ s[2] + self._BT[3] @ s[3]
