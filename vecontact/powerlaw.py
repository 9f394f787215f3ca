r"""Power-law (liquid-like) creep and its Kelvin-Voigt (Prony) series.

The material (Schapery; Hui, Lin and Baney) has the creep compliance

.. math:: C(t) = 1/E_0 + C_1 t^m,\qquad 0 < m < 1,\quad E_\infty = 0,

with E the modulus of this project's convention (``E = 2 E*``, see
:mod:`vecontact.case`). Both solvers integrate a generalized Kelvin-Voigt
series ``C_N(t) = 1/E_0 + sum_k a_k (1 - exp(-t/tau_k))``, so the law is
given to them as such a series, fitted to C(t) over the time span
``[0, t_end]`` the drive needs:

- retardation times log-spaced, ``n`` per decade, from ``t_lo`` to
  ``10 t_end`` (``1000 t_end`` if that misses the target: terms slower
  than the drive act as creep linear in t, which exponents near 1 need);
  ``t_lo`` is where the creep part has grown to ``1e-3 / E_0``, so
  that below it the series may miss at most about 0.1 % of C, but not
  below ``1e-8 t_end`` (small exponents rise so steeply at t -> 0 that
  no series does; then the error is claimed from ``t_lo`` on, and a
  step of the drive shorter than that sees a too stiff body);
- amplitudes ``a_k >= 0`` by nonnegative least squares on the *relative*
  error at sample times spread evenly in log t;
- ``n`` is raised (1, 1.5, 2, 3, 4, 6, 8 per decade) until the largest
  relative error of C over a denser check grid of ``[0, t_end]`` is
  below :data:`TARGET_ERROR`.

A fit is about two terms per decade for 0.25 % (the sum of exponentials
ripples around ``t^m`` with the period of the spacing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

__all__ = ["PowerLawFit", "TARGET_ERROR", "fit_power_law", "power_law_compliance"]

#: largest relative error of C(t) over the span that a fit must reach
TARGET_ERROR = 2.5e-3
#: the series starts where the creep part is this share of 1/E_0
CREEP_FLOOR = 1e-3
#: shortest retardation time, relative to the span
SHORTEST = 1e-8
#: retardation times per decade tried in turn
DENSITIES = (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)


def power_law_compliance(t, E_0: float, coefficient: float, exponent: float) -> np.ndarray:
    """``C(t) = 1/E_0 + C_1 t^m`` (1/Pa) for t >= 0 (s)."""
    t = np.asarray(t, dtype=float)
    return 1.0 / E_0 + coefficient * np.power(np.maximum(t, 0.0), exponent)


@dataclass(frozen=True)
class PowerLawFit:
    """A Kelvin-Voigt series for ``C(t) = 1/E_0 + C_1 t^m`` on ``[0, t_end]``.

    Attributes
    ----------
    amplitudes
        ``a_k``, 1/Pa (> 0).
    taus
        Retardation times ``tau_k``, s.
    max_relative_error
        Largest ``|C_N / C - 1|`` over the check grid of
        ``[t_check, t_end]`` (and t = 0, where it is exact).
    t_lo, t_end
        Shortest retardation time and the end of the span, s.
    t_check
        Start of the span of the error claim, s: 0 when ``t_lo`` is the
        creep floor (module docstring), else ``t_lo``.
    """

    amplitudes: np.ndarray
    taus: np.ndarray
    max_relative_error: float
    t_lo: float
    t_end: float
    t_check: float

    def compliance(self, t, E_0: float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        x = np.exp(-np.multiply.outer(t, 1.0 / self.taus))
        return 1.0 / E_0 + (1.0 - x) @ self.amplitudes


def check_times(t_check: float, t_lo: float, t_end: float) -> np.ndarray:
    """Times (s) at which a fit's error is measured: 0 and 50 per decade.

    From ``t_lo / 1000`` when ``t_check`` is 0, else from ``t_check``.
    """
    first = t_lo * 1e-3 if t_check == 0.0 else t_check
    decades = math.log10(t_end / first)
    return np.concatenate(([0.0], np.logspace(math.log10(first), math.log10(t_end),
                                              int(50 * decades) + 1)))


def _fit(E_0, coefficient, exponent, t_lo, t_end, t_check, per_decade, t_hi) -> PowerLawFit:
    # below a claimed span (t_check > 0) two more decades of fast terms carry
    # the creep that has already happened by t_check
    tau_lo = t_lo if t_check == 0.0 else 1e-2 * t_lo
    n = max(2, int(math.ceil(per_decade * math.log10(t_hi / tau_lo))) + 1)
    taus = np.logspace(math.log10(tau_lo), math.log10(t_hi), n)
    ts = np.logspace(math.log10(tau_lo) - 1.0, math.log10(t_end), 12 * n)
    c = power_law_compliance(ts, E_0, coefficient, exponent)
    design = (1.0 - np.exp(-ts[:, None] / taus[None, :])) / c[:, None]
    amps, _ = nnls(design / E_0, (c - 1.0 / E_0) / c)  # unknowns a_k E_0: O(1) columns
    amps = amps / E_0
    keep = amps > 0
    fit = PowerLawFit(amps[keep], taus[keep], 0.0, t_lo, t_end, t_check)
    tc = check_times(t_check, t_lo, t_end)
    exact = power_law_compliance(tc, E_0, coefficient, exponent)
    err = float(np.max(np.abs(fit.compliance(tc, E_0) / exact - 1.0)))
    return PowerLawFit(fit.amplitudes, fit.taus, err, t_lo, t_end, t_check)


def fit_power_law(E_0: float, coefficient: float, exponent: float, t_end: float) -> PowerLawFit:
    """Fit the series on ``[0, t_end]`` (module docstring); SI units.

    Raises
    ------
    ValueError
        When even the densest series misses :data:`TARGET_ERROR`.
    """
    t_floor = (CREEP_FLOOR / (E_0 * coefficient)) ** (1.0 / exponent)
    t_lo = max(min(t_floor, 1e-2 * t_end), SHORTEST * t_end)
    t_check = 0.0 if t_lo <= t_floor else t_lo  # below the floor: small by construction
    best = None
    # the slowest term at 10 t_end keeps the series' E_inf (which sets the
    # solvers' grids) near the modulus of the drive's time scale; exponents near
    # 1 (creep almost linear in t) need terms up to 1000 t_end
    for t_hi in (10.0 * t_end, 1e3 * t_end):
        for per_decade in DENSITIES:
            best = _fit(E_0, coefficient, exponent, t_lo, t_end, t_check, per_decade, t_hi)
            if best.max_relative_error < TARGET_ERROR:
                return best
    raise ValueError(f"the Kelvin-Voigt fit of the power law reaches only "
                     f"{best.max_relative_error:.2g} relative error")
