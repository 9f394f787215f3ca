"""The discretized sphere: mesh, basis, operators and boundary conditions.

Holder (``fem.holder = "equator"``): the equatorial cross-section of the
sphere is held by a rigid, frictionless plate (``u_z = 0`` there, ``u_r``
free), which is the same as a free sphere squeezed symmetrically between
two identical counterfaces. The nominal separation h0 is the distance
from the counterface to the pole of the *undeformed* sphere whose
equator sits at the holder's position; it moves rigidly with the drive.
So the central deformation includes the compliance of the whole
hemisphere between the pole and the equator, where the half-space model
measures it against points far away in the half-space.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementTriP2, ElementVector

from fem.forms import StrainOperator, unit_stiffness
from fem.traction import SurfaceTraction, sphere_sag
from forces import VanDerWaals
from meshes.graded import MeshSpec, build_sphere_mesh

__all__ = ["Model", "build_model"]

log = logging.getLogger(__name__)


@dataclass
class Model:
    """Everything the step solver needs that does not change in time."""

    mesh: object
    basis: Basis
    K_lam: sp.csr_matrix  #: m (unit Lame lambda)
    K_mu: sp.csr_matrix  #: m (unit Lame mu)
    strain: StrainOperator
    fixed: np.ndarray  #: Dirichlet DOFs
    free: np.ndarray
    surface: np.ndarray  #: surface u_z DOFs (the nonlinear block), sorted by r
    surface_r: np.ndarray  #: m, reference radius of each surface DOF
    surface_sag: np.ndarray  #: m, Z(r) of each surface DOF
    traction: SurfaceTraction
    sphere_radius: float  #: m
    mirror: float
    spec: MeshSpec
    seconds: dict

    def stiffness(self, lam: float, mu: float) -> sp.csr_matrix:
        """``lam K_lam + mu K_mu`` (N/m)."""
        return (lam * self.K_lam + mu * self.K_mu).tocsr()

    def surface_vector(self, u: np.ndarray) -> np.ndarray:
        return u[self.surface]


def build_model(spec: MeshSpec, forces: VanDerWaals, *, mirror: float, intorder: int = 8,
                mesh=None) -> Model:
    """Mesh (or use ``mesh``) and assemble the operators (SI units)."""
    t0 = time.perf_counter()
    if mesh is None:
        mesh = build_sphere_mesh(spec)
    t1 = time.perf_counter()
    basis = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)
    K_lam, K_mu = unit_stiffness(basis)
    strain = StrainOperator(basis)
    fixed = np.unique(np.concatenate((basis.get_dofs("axis").all("u^1"),
                                      basis.get_dofs("equator").all("u^2"))))
    free = np.setdiff1d(np.arange(basis.N), fixed)
    surface = np.setdiff1d(basis.get_dofs("surface").all("u^2"), fixed)
    r = basis.doflocs[0, surface]
    order = np.argsort(r, kind="stable")
    surface, r = surface[order], r[order]
    traction = SurfaceTraction(basis, mesh.boundaries["surface"], surface, forces,
                               spec.sphere_radius, mirror, intorder=intorder)
    t2 = time.perf_counter()
    log.info("mesh %.2f s, assembly %.2f s, %d DOFs, %d surface DOFs", t1 - t0, t2 - t1,
             basis.N, len(surface))
    return Model(mesh, basis, K_lam, K_mu, strain, fixed, free, surface, r,
                 sphere_sag(r, spec.sphere_radius), traction, spec.sphere_radius, mirror, spec,
                 {"mesh": t1 - t0, "assembly": t2 - t1})
