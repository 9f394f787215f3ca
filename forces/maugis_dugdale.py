r"""Maugis-Dugdale pull-off of an elastic sphere (reference for the solvers).

Maugis' model replaces the adhesive stress by a constant ``sigma_0`` acting
over a gap range ``w / sigma_0``. With ``K = (4/3) E*`` (E* the contact
modulus, ``E = 2 E*`` in docs/model.md terms), the nondimensional contact radius
``A = a (K / (pi w R^2))^(1/3)``, the load ``P_bar = P / (pi w R)``, the
Maugis parameter ``lambda = 2 sigma_0 (R / (pi w K^2))^(1/3)`` and
``m = c / a`` (c the outer radius of the cohesive zone), the curve is
(Johnson's form; ``S = sqrt(m^2 - 1)``, ``T = arctan S``)

.. math::

    \frac{\lambda A^2}{2}\big[S + (m^2 - 2) T\big]
      + \frac{4 \lambda^2 A}{3}\big[S T - m + 1\big] = 1, \qquad
    \bar P = A^3 - \lambda A^2 \big[S + m^2 T\big].

The first equation is quadratic in ``A`` for given ``m``; the pull-off is
``-min_m P_bar`` (the most tensile load on the curve, which a
displacement-controlled path passes through). Limits: JKR 1.5 pi R w
(lambda -> infinity), DMT 2 pi R w (lambda -> 0). For the finite-range law
of docs/model.md eq 8 the comparable Maugis parameter is ``lambda = 1.16 mu``
(Tabor mu; Johnson & Greenwood 1997).

References
----------
D. Maugis, J. Colloid Interface Sci. 150, 243 (1992),
doi:10.1016/0021-9797(92)90285-T; K. L. Johnson and J. A. Greenwood,
J. Colloid Interface Sci. 192, 326 (1997), doi:10.1006/jcis.1997.4984.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["MAUGIS_PER_TABOR", "md_load", "md_pull_off_ratio"]

#: Maugis parameter per Tabor parameter for the Lennard-Jones-type law
MAUGIS_PER_TABOR = 1.16


def md_load(m: np.ndarray, maugis: float) -> tuple[np.ndarray, np.ndarray]:
    """Contact radius ``A`` and load ``P_bar`` on the MD curve at ``m = c/a > 1``."""
    return _md_load(np.asarray(m, dtype=float) - 1.0, maugis)


def _md_load(e: np.ndarray, maugis: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`md_load` at ``m = 1 + e``, without cancellation for small e."""
    m = 1.0 + e
    S = np.sqrt(e * (2.0 + e))
    T = np.arctan(S)
    qa = 0.5 * maugis * (S + (m * m - 2.0) * T)
    qb = 4.0 / 3.0 * maugis**2 * (S * T - e)
    # positive root of qa A^2 + qb A - 1 = 0, in the cancellation-free form
    A = 2.0 / (qb + np.sqrt(qb * qb + 4.0 * qa))
    return A, A**3 - maugis * A * A * (S + m * m * T)


def md_pull_off_ratio(maugis: float) -> float:
    """MD pull-off / (1.5 pi R w) at Maugis parameter ``lambda`` (> 0)."""
    if not maugis > 0:
        raise ValueError(f"the Maugis parameter must be > 0; got {maugis!r}")
    # the minimum lies at log(m - 1) in a wide range: scan, then refine
    x = np.linspace(-40.0, 8.0, 4801)
    loads = _md_load(np.exp(x), maugis)[1]
    i = int(np.argmin(loads))
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, len(x) - 1)]
    best = minimize_scalar(lambda t: _md_load(np.exp(t), maugis)[1], bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-12})
    return float(-min(best.fun, loads[i]) / 1.5)
