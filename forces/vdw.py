r"""Finite-range van der Waals force law between two planar surfaces.

Units are SI throughout: separations in m, pressures in Pa, energies per
area in J/m^2, forces in N.

Sign conventions (docs/model.md §2):

- the pressure ``p(h)`` is positive when **repulsive**;
- ``W(h)`` is the interaction free energy per unit area, with
  ``p = -dW/dh`` and ``W(z0) = -gamma``.

.. math::

    p(h) = \frac{A}{6\pi h^3}\Big[\Big(\frac{z_0}{h}\Big)^6 - 1\Big],\qquad
    W(h) = \frac{A}{12\pi h^2}\Big[\frac{z_0^6}{4h^6} - 1\Big]

References
----------
P. Attard, Langmuir 17, 4322 (2001), eq 8. doi:10.1021/la001753m
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "VanDerWaals",
    "adhesion_parameter",
    "derjaguin_force",
    "dmt_pull_off",
    "jkr_pull_off",
    "jkr_separation",
    "lever_jump_in_base",
    "tabor_parameter",
    "work_of_adhesion",
]


def work_of_adhesion(hamaker: float, z0: float) -> float:
    """Work of adhesion ``gamma = A / (16 pi z0^2)``, J/m^2 (positive).

    Examples
    --------
    >>> round(work_of_adhesion(1e-20, 0.5e-9) * 1e3, 3)
    0.796
    """
    return hamaker / (16.0 * math.pi * z0**2)


def adhesion_parameter(radius: float, hamaker: float, z0: float, modulus: float) -> float:
    """Attard-Parker adhesion parameter ``sigma = gamma sqrt(R/z0^3) / E``.

    ``modulus`` is E of docs/model.md §3 (``2/E = sum (1-nu_i^2)/E_i``,
    i.e. twice the usual contact modulus E*), Pa; ``radius`` the effective
    radius R, m.
    """
    return work_of_adhesion(hamaker, z0) * math.sqrt(radius / z0**3) / modulus


def tabor_parameter(radius: float, hamaker: float, z0: float, modulus: float) -> float:
    """Tabor parameter ``mu = (R gamma^2 / (E*^2 z0^3))^(1/3)`` with E* = E/2.

    Equal to ``(2 sigma)^(2/3)`` with ``sigma`` the adhesion parameter.
    """
    gamma = work_of_adhesion(hamaker, z0)
    contact_modulus = modulus / 2.0
    return (radius * gamma**2 / (contact_modulus**2 * z0**3)) ** (1.0 / 3.0)


def jkr_pull_off(radius: float, work: float) -> float:
    """JKR pull-off force ``1.5 pi R gamma``, N (positive tension)."""
    return 1.5 * math.pi * radius * work


def jkr_separation(radius: float, work: float, modulus: float) -> float:
    """Nominal separation h0 (m, > 0) at which a JKR contact lets go under drive control.

    The fold of ``delta(a) = a^2/R - sqrt(2 pi w a / E*)``, where a rigid
    drive (fixed grips) loses the contact:
    ``h0 = -delta_c = (3/4) (pi^2 w^2 R / E*^2)^(1/3)`` with ``E* = E/2``
    (``modulus`` is E of docs/model.md §3, Pa). An estimate for adhesive
    contacts with a large Tabor parameter (219 nm at R = 10 um, w = 7.96
    mJ/m^2, E = 1 MPa, against 219.8 nm of the static half-space curve);
    it ignores the range z0 of the force and any viscoelastic delay.
    """
    e_star = modulus / 2.0
    return 0.75 * (math.pi**2 * work**2 * radius / e_star**2) ** (1.0 / 3.0)


def lever_jump_in_base(radius: float, hamaker: float, spring_constant: float) -> float:
    """Base position Z (m, > 0) at which a cantilever of ``spring_constant`` (N/m) jumps in.

    The rigid sphere in the far field of the force, ``F = -A R / (6 h^2)``:
    the probe loses stability where ``dF/dh = k``, at ``h* = (A R / (3 k))^(1/3)``,
    and hangs there at ``Z = h* - F/k = 1.5 h*``. An estimate: a deformable
    body's bulge moves the jump out a little (the finite range moves it in).
    """
    h_star = (hamaker * radius / (3.0 * spring_constant)) ** (1.0 / 3.0)
    return 1.5 * h_star


def dmt_pull_off(radius: float, work: float) -> float:
    """DMT pull-off force ``2 pi R gamma``, N (positive tension)."""
    return 2.0 * math.pi * radius * work


def derjaguin_force(h: ArrayLike, radius: float, hamaker: float, z0: float) -> NDArray:
    """Rigid-sphere (Derjaguin) force ``2 pi R W(h)``, N (positive = repulsive)."""
    return 2.0 * math.pi * radius * VanDerWaals(hamaker, z0).energy(h)


@dataclass(frozen=True)
class VanDerWaals:
    """The planar van der Waals law of eq 8 with a hard-core repulsion.

    Parameters
    ----------
    hamaker
        Hamaker constant A, J (> 0).
    z0
        Equilibrium separation of planar solids under zero load, m (> 0).
    """

    hamaker: float  #: J
    z0: float  #: m

    @property
    def work_of_adhesion(self) -> float:
        """``gamma = A / (16 pi z0^2)``, J/m^2."""
        return work_of_adhesion(self.hamaker, self.z0)

    @property
    def pressure_unit(self) -> float:
        """``A / (6 pi z0^3)``, Pa: the natural pressure scale of the law."""
        return self.hamaker / (6.0 * math.pi * self.z0**3)

    @property
    def max_tension(self) -> float:
        """Largest attractive pressure ``-min p``, Pa, at ``h = 3^(1/6) z0``."""
        return float(-self.pressure(3.0 ** (1.0 / 6.0) * self.z0))

    def pressure(self, h: ArrayLike) -> NDArray:
        """Pressure ``p(h)``, Pa, positive = repulsive; ``h`` in m (> 0)."""
        inv = 1.0 / np.asarray(h, dtype=float)
        inv3 = inv * inv * inv
        x3 = self.z0**3 * inv3
        return self.hamaker / (6.0 * math.pi) * inv3 * (x3 * x3 - 1.0)

    def traction(self, gap: ArrayLike) -> tuple[NDArray, NDArray]:
        """Return ``(p, dp/dh)`` at separation ``gap`` (m): Pa and Pa/m.

        ``p`` is positive when repulsive. ``dp/dh`` is negative in the
        hard-core region (``h < z0 * 3^(1/6)``) where the repulsion stiffens.
        """
        h = np.asarray(gap, dtype=float)
        # products instead of powers: this sits in the solvers' inner loops
        inv = 1.0 / h
        inv3 = inv * inv * inv
        z3 = self.z0 * self.z0 * self.z0
        x6 = (z3 * inv3) * (z3 * inv3)
        c = self.hamaker / (6.0 * math.pi)
        p = c * inv3 * (x6 - 1.0)
        dp = c * inv3 * inv * (3.0 - 9.0 * x6)
        return p, dp

    def energy(self, h: ArrayLike) -> NDArray:
        """Interaction free energy per area ``W(h)``, J/m^2; ``W(z0) = -gamma``."""
        h = np.asarray(h, dtype=float)
        x6 = (self.z0 / h) ** 6
        return self.hamaker / (12.0 * math.pi * h**2) * (x6 / 4.0 - 1.0)
