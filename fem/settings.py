"""Resolve and check the ``[fem]`` settings of a case against its geometry."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from fem.material import SphereLaw, sphere_law, sphere_radius_factor
from meshes.graded import MeshSpec
from vecontact.case import Case
from vecontact.errors import CaseError

__all__ = ["Resolved", "resolve"]

#: the pole element must resolve the force law: at most this many z0
MAX_POLE_ELEMENT_OVER_Z0 = 4.0


@dataclass(frozen=True)
class Resolved:
    """FEM settings with every automatic choice made (SI)."""

    sphere_radius: float  #: m
    mirror: float  #: 1 (flat) or 2 (identical sphere)
    spec: MeshSpec
    law: SphereLaw

    def to_dict(self) -> dict:
        d = {f"mesh_{k}": v for k, v in asdict(self.spec).items() if v is not None}
        d.update(sphere_radius_m=self.sphere_radius, mirror=self.mirror)
        d["mesh_max_size"] = self.spec.largest
        p = self.law.prony
        d["relaxation_moduli_Pa"] = [float(x) for x in p.moduli]
        d["relaxation_times_s"] = [float(1.0 / x) for x in p.rates]
        d["long_term_modulus_Pa"] = p.long_term
        return d


def _geometry_radius(case: Case) -> float:
    """R_s implied by the geometry and the counterface (MODEL.md section 9)."""
    fem, geo = case.fem, case.geometry
    if geo.radius_1 is not None:
        r1, r2 = geo.radius_1, geo.radius_2
        if fem.counterface == "flat":
            finite = [r for r in (r1, r2) if math.isfinite(r)]
            if len(finite) != 1:
                raise CaseError("fem.counterface", "'flat' needs one of geometry.radius_1/2 = inf")
            return finite[0]
        if not math.isclose(r1, r2, rel_tol=1e-12):
            raise CaseError("fem.counterface", "'sphere' (mirror symmetry) needs radius_1 == radius_2")
    return sphere_radius_factor(fem.counterface) * geo.radius


def fine_radius_estimate(case: Case, sphere_radius: float) -> float:
    """Surface radius (m) the contact can reach: Hertz radius at the deepest h0, padded."""
    depth = max(0.0, -case.drive.h0_min) + 6.0 * case.forces.z0
    return min(0.5 * sphere_radius, 1.35 * math.sqrt(case.radius * depth))


def resolve(case: Case) -> Resolved:
    """Check the [fem] section against the case; CaseError names the field."""
    fem = case.fem
    implied = _geometry_radius(case)
    if fem.sphere_radius is not None and not math.isclose(fem.sphere_radius, implied, rel_tol=1e-9):
        raise CaseError(
            "fem.sphere_radius",
            f"is {fem.sphere_radius:g} m but geometry.radius with counterface = "
            f"{fem.counterface!r} implies R_s = {implied:g} m (leave it out or make them agree)",
        )
    z0 = case.forces.z0
    if fem.pole_element_size > MAX_POLE_ELEMENT_OVER_Z0 * z0:
        raise CaseError(
            "fem.pole_element_size",
            f"{fem.pole_element_size:g} m cannot resolve z0 = {z0:g} m; must be <= "
            f"{MAX_POLE_ELEMENT_OVER_Z0:g} z0 = {MAX_POLE_ELEMENT_OVER_Z0 * z0:g} m",
        )
    fine = fem.fine_radius if fem.fine_radius is not None else fine_radius_estimate(case, implied)
    if fine > implied:
        raise CaseError("fem.fine_radius", f"must not exceed the sphere radius {implied:g} m")
    if fine < 4 * fem.pole_element_size:
        raise CaseError("fem.fine_radius", "must cover at least four pole elements")
    largest = fem.max_element_size if fem.max_element_size is not None else implied / 20.0
    if largest < fem.pole_element_size or largest > implied / 4:
        raise CaseError("fem.max_element_size",
                        f"must be in [pole_element_size, R_s/4 = {implied / 4:g} m]")
    spec = MeshSpec(implied, fem.pole_element_size, fine, fem.growth, largest, fem.refinements)
    law = sphere_law(case.material, fem.poisson, fem.counterface, fem.relaxation)
    return Resolved(implied, sphere_radius_factor(fem.counterface), spec, law)
