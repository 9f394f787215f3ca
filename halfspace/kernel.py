r"""Axisymmetric Boussinesq influence operator (MODEL.md eq 2).

For a pressure ``p(s)`` that is piecewise linear on radial nodes ``s_j``
(hat functions, zero beyond the last node), the surface integral

.. math::

    q(r) = \int d^2s \, \frac{p(s)}{|r - s|}
         = \int_0^\infty p(s)\, \frac{4 s K(m)}{r + s}\, ds,\qquad
    m = \frac{4 r s}{(r+s)^2}

is ``q = G @ p`` with the matrix ``G`` built here by product integration
(``K`` = complete elliptic integral, parameter convention of
:func:`scipy.special.ellipk`). The deformation of MODEL.md eq 2 is then
``u = -(2 / (pi E)) q``.

Units: ``G`` has the unit of the radii passed in (``G(lambda r) = lambda
G(r)``); the solvers pass nondimensional radii.

Quadrature: Gauss-Legendre on every interval; on the two intervals that
end at the target radius the logarithmic singularity
``K(m) ~ -ln|r - s| + ...`` is split off as ``c(s) (-ln|s - r|)`` with a
smooth ``c`` and integrated with a product rule exact for polynomials
against ``-ln t``. ``K`` is evaluated through ``ellipkm1(1 - m)`` with
``1 - m = ((r - s)/(r + s))^2`` formed without cancellation.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.polynomial import legendre
from scipy.special import ellipkm1

__all__ = ["influence_matrix", "interval_integrals", "log_rule", "tail_operator"]

#: Gauss points per interval; the nearest regular interval is one width away,
#: where 12 points integrate the log to ~1e-15 (Bernstein ellipse rho ~ 5.8).
N_GAUSS = 12


@functools.cache
def _gauss(n: int = N_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


@functools.cache
def log_rule(n: int = N_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Weights at the Gauss nodes on [0, 1] for ``int_0^1 f(t) (-ln t) dt``.

    Interpolatory (exact for polynomials of degree < n): expand f in shifted
    Legendre polynomials with the discrete Gauss projection and use the
    moments ``int_0^1 P_k(2t-1) (-ln t) dt = 1`` (k = 0), ``(-1)^k /
    (k (k+1))`` (k >= 1).
    """
    t, w = _gauss(n)
    k = np.arange(n)
    moments = np.where(k == 0, 1.0, (-1.0) ** k / np.maximum(k * (k + 1), 1))
    vander = legendre.legvander(2.0 * t - 1.0, n - 1)  # (n_nodes, n_k)
    return t, w * (vander * ((2 * k + 1) * moments)).sum(axis=1)


def _kernel(r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``4 s K(m) / (r + s)``, the angular integral of ``s / |r - s|``."""
    m1 = ((r - s) / (r + s)) ** 2
    return 4.0 * s * ellipkm1(m1) / (r + s)


def _log_coefficient(r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Smooth ``c(s)`` with ``4 s K/(r+s) = c(s) (-ln|r-s|) + smooth``.

    From ``K(m) = K(m1) ln(1/m1) / pi + A(m1)`` (``A`` analytic), the
    coefficient of ``-ln|r-s|`` is ``(2/pi) K(m1) = 1 + m1/4 + 9 m1^2/64 +
    ...``; the truncated series leaves an ``O(m1^3 ln m1)`` remainder.
    """
    m1 = ((r - s) / (r + s)) ** 2
    return 4.0 * s / (r + s) * (1.0 + m1 / 4.0 + 9.0 * m1**2 / 64.0)


def interval_integrals(
    r: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``int_a^b g ds`` and ``int_a^b g (s-a)/(b-a) ds`` with ``g = 4sK/(r+s)``.

    ``r``, ``a``, ``b`` broadcast together; ``r`` may coincide with ``a`` or
    ``b`` (the logarithmic singularity is integrated analytically) but must
    not lie strictly inside ``(a, b)``.
    """
    r, a, b = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (r, a, b)))
    t, w = _gauss()
    width = b - a
    i0 = np.empty(r.shape)
    i1 = np.empty(r.shape)
    at_a = (r == a) & (r > 0)
    at_b = (r == b) & (r > 0)
    regular = ~(at_a | at_b)
    if regular.any():
        rr, aa, hh = r[regular, None], a[regular, None], width[regular, None]
        g = _kernel(rr, aa + hh * t) * hh
        i0[regular] = g @ w
        i1[regular] = (g * t) @ w
    for mask, sign in ((at_a, 1.0), (at_b, -1.0)):
        if not mask.any():
            continue
        # s = r + sign * h * tau, tau in (0, 1) measures the distance to r
        rr, hh = r[mask, None], width[mask, None]
        tl, wl = log_rule()
        s_reg = rr + sign * hh * t
        s_log = rr + sign * hh * tl
        c_reg = _log_coefficient(rr, s_reg)
        smooth = _kernel(rr, s_reg) - c_reg * (-np.log(hh * t))
        # f(tau) on [0,1]; hat value (s-a)/(b-a) is tau (from a) or 1 - tau (from b)
        hat_reg = t if sign > 0 else 1.0 - t
        hat_log = tl if sign > 0 else 1.0 - tl
        f_reg = smooth + c_reg * (-np.log(hh))
        f_log = _log_coefficient(rr, s_log)
        i0[mask] = hh[:, 0] * (f_reg @ w + f_log @ wl)
        i1[mask] = hh[:, 0] * ((f_reg * hat_reg) @ w + (f_log * hat_log) @ wl)
    return i0, i1


def influence_matrix(nodes: np.ndarray, *, chunk: int = 256) -> np.ndarray:
    """Matrix ``G`` with ``q(r_i) = sum_j G_ij p_j`` for hat-function p.

    Parameters
    ----------
    nodes
        Increasing radii starting at 0 (any length unit; G has that unit).
    chunk
        Rows computed at once (bounds the memory of the vectorized pass).
    """
    nodes = np.asarray(nodes, dtype=float)
    if nodes[0] != 0.0 or np.any(np.diff(nodes) <= 0):
        raise ValueError("nodes must start at 0 and increase strictly")
    n = len(nodes)
    a, b = nodes[:-1], nodes[1:]
    G = np.zeros((n, n))
    for start in range(0, n, chunk):
        rows = np.arange(start, min(n, start + chunk))
        i0, i1 = interval_integrals(nodes[rows, None], a[None, :], b[None, :])
        G[rows, :-1] += i0 - i1  # left hat of each interval
        G[rows, 1:] += i1  # right hat
    return G


def tail_operator(
    nodes: np.ndarray, n_quad: int = 24
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature for pressure beyond the last node.

    Returns radii ``s_q > r_max``, a matrix ``T`` (n_nodes x n_quad) such
    that ``q_tail(r_i) = T[i] @ p(s_q)``, and area weights ``2 pi s ds`` for
    the tail force. The map ``s = r_max / x`` turns the ``~ s^-6`` van der
    Waals tail into a smooth integrand on (0, 1].
    """
    r_max = nodes[-1]
    x, w = _gauss(n_quad)
    s = r_max / x
    ds = r_max / x**2 * w
    T = _kernel(nodes[:, None], s[None, :]) * ds[None, :]
    return s, T, 2.0 * np.pi * s * ds
