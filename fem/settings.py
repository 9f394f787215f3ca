"""Resolve and check the ``[fem]`` settings of a case against its geometry."""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass

from fem.material import SphereLaw, sphere_law, sphere_radius_factor
from meshes.graded import MeshSpec
from vecontact.case import Case
from vecontact.errors import CaseError

__all__ = ["Resolved", "edge_zone_width", "fine_radius_estimate", "jkr_contact_radius", "resolve"]

log = logging.getLogger(__name__)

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
    """R_s implied by the geometry and the counterface (docs/model.md §9)."""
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


#: pole elements per adhesive-zone width below which a warning is logged
ELEMENTS_PER_EDGE_ZONE = 0.25


def jkr_contact_radius(radius: float, penetration: float, modulus: float, work: float) -> float:
    """JKR contact radius (m) at a penetration (m), fixed grips.

    ``delta = a^2 / R - sqrt(2 pi w a / E*)`` (E* = E/2, docs/model.md section
    3; w the work of adhesion), solved for the stable (outer) root by
    the contracting fixed point ``a = sqrt(R (delta + sqrt(2 pi w a / E*)))``.
    """
    contact_modulus = 0.5 * modulus
    a = math.sqrt(radius * max(penetration, 0.0)) + 1e-12
    for _ in range(200):
        a_new = math.sqrt(radius * (penetration + math.sqrt(2 * math.pi * work * a / contact_modulus)))
        if abs(a_new - a) <= 1e-12 * a_new:
            break
        a = a_new
    return a_new


def edge_zone_width(modulus: float, z0: float, work: float) -> float:
    """Width (m) of the adhesive zone at a contact edge, ``(pi/64) E z0^2 / w``.

    Where the crack-tip opening ``sqrt(32 w x / (pi E*))`` reaches z0
    (the same estimate the half-space solver uses; restated here so the
    FEM stays an independent path).
    """
    return math.pi / 64 * modulus * z0**2 / work


def fine_radius_estimate(case: Case, sphere_radius: float) -> float:
    """Surface radius (m) the contact edge can reach, known before the run.

    The larger of the Hertz radius at the deepest h0 (padded, the former
    estimate) and the JKR radius with the relaxed modulus, the softest
    one (a bound on the viscoelastic contact: 411 nm against 381 nm for
    case 3). JKR exceeds the padded Hertz radius only for soft, adhesive
    spheres: at E_inf = 1e8 Pa, R = 10 um the half-space solver's largest
    contact is 495 nm, the padded Hertz radius 487 nm, JKR 590 nm. So case 3
    keeps its mesh at every R_s.
    """
    z0 = case.forces.z0
    depth = max(0.0, -case.drive.h0_min)
    hertz = 1.35 * math.sqrt(case.radius * (depth + 6.0 * z0))
    jkr = jkr_contact_radius(case.radius, depth + z0, case.material.E_inf,
                             case.forces.work_of_adhesion)
    return min(0.5 * sphere_radius, max(hertz, jkr))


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
    zone = edge_zone_width(case.material.E_inf, z0, case.forces.work_of_adhesion)
    if fem.mesh == "uniform" and fem.pole_element_size / 2**fem.refinements > zone / ELEMENTS_PER_EDGE_ZONE:
        log.warning("fem.pole_element_size %.3g m is coarser than %g x the adhesive zone "
                    "(%.3g m at E_inf): the contact edge is under-resolved", fem.pole_element_size,
                    1 / ELEMENTS_PER_EDGE_ZONE, zone)
    spec = MeshSpec(implied, fem.pole_element_size, fine, fem.growth, largest, fem.refinements)
    law = sphere_law(case.material, fem.poisson, fem.counterface, fem.relaxation)
    return Resolved(implied, sphere_radius_factor(fem.counterface), spec, law)
