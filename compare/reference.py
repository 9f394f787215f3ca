r"""Closed-form elastic indentation: the limits the solvers are checked against.

A rigid axisymmetric probe of profile f(r) (:class:`vecontact.probe.Probe`)
pressed without adhesion into an elastic half space of contact modulus
``E* = E_s / (1 - nu^2)`` (N/m^2; the project's E is 2 E*,
docs/model.md section 3), to the depth delta (m, > 0 into the sample),
touches over a disc of radius a (m) with (Sneddon 1965)

.. math:: \delta = a \int_0^1 \frac{f'(a x)}{\sqrt{1 - x^2}}\,dx,\qquad
          F = 2 E^* a^2 \int_0^1 \frac{x^2 f'(a x)}{\sqrt{1 - x^2}}\,dx,

so that ``dF/d delta = 2 a E*`` for every profile. Its closed forms:

- paraboloid ``r^2/(2R)`` (Hertz): ``a^2 = R delta``,
  ``F = (4/3) E* sqrt(R) delta^(3/2)``;
- cone of half-angle alpha, the angle between the axis and the face
  (Sneddon): ``a = 2 delta tan(alpha) / pi``,
  ``F = (2/pi) E* tan(alpha) delta^2``. A blunter cone (alpha toward
  pi/2) needs more force, as ``tan(alpha)`` says; written with the angle
  ``beta = pi/2 - alpha`` between the face and the surface it is
  ``(2/pi) E* delta^2 / tan(beta)``;
- flat punch of radius c: stiffness ``dF/d delta = 2 c E*``.

:func:`sneddon_indentation` evaluates the integrals for any profile,
which accounts for a cone's rounded tip and a punch's rounded rim.

A layer of thickness t on a rigid base (Dimitriadis et al. 2002):
:func:`dimitriadis_factor` is the correction of the Hertz force for
``chi = sqrt(R delta) / t``, bonded or frictionless, for a general
Poisson ratio; :func:`garcia_factor` the bonded incompressible one of
Garcia and Garcia 2018.

References
----------
I. N. Sneddon, "The relation between load and penetration in the
axisymmetric Boussinesq problem for a punch of arbitrary profile",
Int. J. Eng. Sci. 3, 47 (1965), doi:10.1016/0020-7225(65)90019-4.

E. K. Dimitriadis, F. Horkay, J. Maresca, B. Kachar, R. S. Chadwick,
"Determination of elastic moduli of thin layers of soft material using
the atomic force microscope", Biophys. J. 82, 2798 (2002),
doi:10.1016/S0006-3495(02)75620-8.

P. D. Garcia and R. Garcia, "Determination of the elastic moduli of a
single cell cultured on a rigid support by force microscopy", Biophys.
J. 114, 2923 (2018).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

from vecontact.probe import Probe

__all__ = [
    "dimitriadis_coefficients",
    "dimitriadis_factor",
    "dimitriadis_force",
    "flat_punch_stiffness",
    "garcia_factor",
    "hertz_force",
    "sneddon_cone_force",
    "sneddon_indentation",
    "sneddon_force",
]


def hertz_force(depth: float, radius: float, contact_modulus: float) -> float:
    """Hertz: ``F = (4/3) E* sqrt(R) delta^(3/2)`` (N); depth, radius in m, E* in Pa."""
    return 4.0 / 3.0 * contact_modulus * math.sqrt(radius) * max(depth, 0.0) ** 1.5


def sneddon_cone_force(depth: float, half_angle: float, contact_modulus: float) -> float:
    """Sneddon's sharp cone: ``F = (2/pi) E* tan(alpha) delta^2`` (N).

    ``half_angle`` alpha (rad) between the axis and the face (module
    docstring); depth in m, E* in Pa.
    """
    return 2.0 / math.pi * contact_modulus * math.tan(half_angle) * max(depth, 0.0) ** 2


def flat_punch_stiffness(punch_radius: float, contact_modulus: float) -> float:
    """A flat punch's stiffness ``dF/d delta = 2 c E*`` (N/m); c in m, E* in Pa."""
    return 2.0 * punch_radius * contact_modulus


def _breaks(probe: Probe, a: float) -> list[float]:
    """Angles ``theta`` (x = sin theta) where the profile's pieces meet, inside the contact."""
    knots = []
    if probe.kind == "cone":
        knots.append(probe.tip_radius * math.cos(probe.half_angle))
    elif probe.kind == "flat_punch":
        knots.append(probe.punch_radius)
    elif probe.kind == "table":
        knots.extend(r for r, _ in probe.table)
    return [math.asin(k / a) for k in knots if 0.0 < k < a]


def sneddon_indentation(probe: Probe, contact_radius: float,
                        contact_modulus: float) -> tuple[float, float]:
    """Depth (m) and force (N) of a frictionless rigid probe at contact radius a (m).

    The integrals of the module docstring with ``x = sin(theta)`` (no
    end singularity), split where the profile's pieces meet. E* in Pa.
    """
    a = float(contact_radius)
    slope = probe.slope
    points = _breaks(probe, a) or None

    def integral(weight):
        value, _ = quad(lambda th: weight(th) * float(slope(a * math.sin(th))), 0.0,
                        0.5 * math.pi, points=points, limit=200, epsabs=0.0, epsrel=1e-12)
        return value

    depth = a * integral(lambda th: 1.0)
    force = 2.0 * contact_modulus * a * a * integral(lambda th: math.sin(th) ** 2)
    return depth, force


def sneddon_force(probe: Probe, depth: float, contact_modulus: float) -> tuple[float, float]:
    """Force (N) and contact radius (m) of a rigid probe at ``depth`` (m), no adhesion.

    Solves the depth integral of :func:`sneddon_indentation` for a.
    A punch's contact stays within its rim (depths up to its edge
    radius).
    """
    if depth <= 0.0:
        return 0.0, 0.0
    lo = probe.punch_radius if probe.kind == "flat_punch" else 0.0
    hi = probe.radius_at(depth)
    if probe.kind == "flat_punch":
        hi = min(hi, probe.punch_radius + probe.edge_radius * (1 - 1e-12))
    a = brentq(lambda x: sneddon_indentation(probe, x, contact_modulus)[0] - depth,
               max(lo, 1e-3 * hi), hi, xtol=1e-15 * hi, rtol=1e-13)
    return sneddon_indentation(probe, a, contact_modulus)[1], a


def dimitriadis_coefficients(poisson: float, base: str) -> tuple[float, float]:
    """``(alpha_0, beta_0)`` of Dimitriadis et al. 2002 for a Poisson ratio.

    ``base = "bonded"`` (their fit to the exact layer solution):
    ``alpha_0 = -(1.2876 - 1.4678 nu + 1.3442 nu^2) / (1 - nu)``,
    ``beta_0 = (0.6387 - 1.0277 nu + 1.5164 nu^2) / (1 - nu)``;
    ``"frictionless"`` (not bonded, free to slide on the base):
    ``alpha_0 = -0.347 (3 - 2 nu) / (1 - nu)``,
    ``beta_0 = 0.056 (5 - 2 nu) / (1 - nu)``.
    """
    nu = float(poisson)
    if base == "bonded":
        return (-(1.2876 - 1.4678 * nu + 1.3442 * nu**2) / (1.0 - nu),
                (0.6387 - 1.0277 * nu + 1.5164 * nu**2) / (1.0 - nu))
    if base == "frictionless":
        return -0.347 * (3.0 - 2.0 * nu) / (1.0 - nu), 0.056 * (5.0 - 2.0 * nu) / (1.0 - nu)
    raise ValueError(f"unknown base {base!r}")


def dimitriadis_factor(chi, poisson: float, base: str) -> np.ndarray:
    r"""The thin-layer correction ``F / F_Hertz`` of Dimitriadis et al. 2002.

    .. math:: 1 - \frac{2\alpha_0}{\pi}\chi + \frac{4\alpha_0^2}{\pi^2}\chi^2
              - \frac{8}{\pi^3}\Big(\alpha_0^3 + \frac{4\pi^2}{15}\beta_0\Big)\chi^3
              + \frac{16\alpha_0}{\pi^4}\Big(\alpha_0^3 + \frac{3\pi^2}{5}\beta_0\Big)\chi^4

    (their general-nu form), ``chi = sqrt(R delta) / t`` (R the
    paraboloid's radius, delta the depth, t the layer's thickness),
    alpha_0 and beta_0 of :func:`dimitriadis_coefficients`. At nu = 0.5
    it gives 1.133, 1.283, 0.769 for the first three coefficients of the
    bonded layer and 0.884, 0.781, 0.386, 0.0048 for the frictionless
    one, their printed nu = 0.5 forms. The bonded fourth coefficient is
    -0.0975 from the general form but +0.0975 in their printed nu = 0.5
    form: the two differ by 0.6 % of the force at chi = 0.5; the general
    form (consistent with the frictionless nu = 0.5 form) is used here.
    The series is an expansion in chi, given for chi < 1.
    """
    alpha, beta = dimitriadis_coefficients(poisson, base)
    x = np.asarray(chi, dtype=float)
    pi = math.pi
    c1 = -2.0 * alpha / pi
    c2 = 4.0 * alpha**2 / pi**2
    c3 = -8.0 / pi**3 * (alpha**3 + 4.0 * pi**2 * beta / 15.0)
    c4 = 16.0 * alpha / pi**4 * (alpha**3 + 3.0 * pi**2 * beta / 5.0)
    return 1.0 + x * (c1 + x * (c2 + x * (c3 + x * c4)))


#: Garcia and Garcia 2018's bottom-effect series of a paraboloid on a bonded layer, nu = 1/2:
#: the coefficients of chi^1..chi^4
GARCIA_PARABOLOID = (1.133, 1.497, 1.469, 0.755)


def garcia_factor(chi) -> np.ndarray:
    r"""The thin-layer correction ``F / F_Hertz`` of Garcia and Garcia 2018.

    .. math:: 1 + 1.133\chi + 1.497\chi^2 + 1.469\chi^3 + 0.755\chi^4

    for a paraboloid on a bonded incompressible layer (nu = 1/2), ``chi =
    sqrt(R delta) / t`` as in :func:`dimitriadis_factor`. Its first
    coefficient is Dimitriadis et al.'s; the second is the self-consistent
    ``(7/6) c_1^2`` of the rigid shift of the contact where theirs is
    ``c_1^2`` (docs/model.md section 3).
    """
    x = np.asarray(chi, dtype=float)
    c1, c2, c3, c4 = GARCIA_PARABOLOID
    return 1.0 + x * (c1 + x * (c2 + x * (c3 + x * c4)))


def dimitriadis_force(depth: float, radius: float, thickness: float, contact_modulus: float,
                      poisson: float, base: str) -> float:
    """Force (N) of a paraboloid of radius R (m) on a layer of thickness t (m).

    ``F = F_Hertz(delta) * dimitriadis_factor(sqrt(R delta) / t)`` with
    E* in Pa (module docstring), depth in m.
    """
    chi = math.sqrt(radius * max(depth, 0.0)) / thickness
    return hertz_force(depth, radius, contact_modulus) * float(
        dimitriadis_factor(chi, poisson, base))
