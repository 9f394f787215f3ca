r"""Axisymmetric Boussinesq influence operator (docs/model.md eq 2).

For a pressure ``p(s)`` that is piecewise linear on radial nodes ``s_j``
(hat functions, zero beyond the last node), the surface integral

.. math::

    q(r) = \int d^2s \, \frac{p(s)}{|r - s|}
         = \int_0^\infty p(s)\, \frac{4 s K(m)}{r + s}\, ds,\qquad
    m = \frac{4 r s}{(r+s)^2}

is ``q = G @ p`` with the matrix ``G`` built here by product integration
(``K`` = complete elliptic integral, parameter convention of
:func:`scipy.special.ellipk`). The deformation of docs/model.md eq 2 is then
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

__all__ = [
    "area_weights",
    "element_basis",
    "influence_matrix",
    "interval_moments",
    "log_rule",
    "tail_operator",
]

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


def interval_moments(r: np.ndarray, a: np.ndarray, b: np.ndarray, degree: int = 2) -> np.ndarray:
    """Moments ``M_k = int_a^b g(s) tau^k ds``, ``tau = (s-a)/(b-a)``, k <= degree.

    ``g = 4 s K(m)/(r+s)``. ``r``, ``a``, ``b`` broadcast together; ``r`` may
    coincide with ``a`` or ``b`` (the logarithmic singularity is integrated
    analytically) but must not lie strictly inside ``(a, b)``. Returns an
    array of shape ``broadcast_shape + (degree + 1,)``.
    """
    r, a, b = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (r, a, b)))
    t, w = _gauss()
    powers = t[:, None] ** np.arange(degree + 1)[None, :]  # (n_gauss, degree+1)
    width = b - a
    out = np.empty(r.shape + (degree + 1,))
    at_a = (r == a) & (r > 0)
    at_b = (r == b) & (r > 0)
    regular = ~(at_a | at_b)
    if regular.any():
        rr, aa, hh = r[regular, None], a[regular, None], width[regular, None]
        g = _kernel(rr, aa + hh * t) * hh
        out[regular] = (g * w) @ powers
    tl, wl = log_rule()
    for mask, sign in ((at_a, 1.0), (at_b, -1.0)):
        if not mask.any():
            continue
        # s = r + sign * h * x, x in (0, 1) measures the distance to r
        rr, hh = r[mask, None], width[mask, None]
        s_reg = rr + sign * hh * t
        c_reg = _log_coefficient(rr, s_reg)
        smooth = _kernel(rr, s_reg) - c_reg * (-np.log(hh * t))
        f_reg = smooth + c_reg * (-np.log(hh))
        f_log = _log_coefficient(rr, rr + sign * hh * tl)
        # tau = (s - a)/h is x (singular end at a) or 1 - x (at b)
        tau_reg = t if sign > 0 else 1.0 - t
        tau_log = tl if sign > 0 else 1.0 - tl
        p_reg = tau_reg[:, None] ** np.arange(degree + 1)
        p_log = tau_log[:, None] ** np.arange(degree + 1)
        out[mask] = hh * ((f_reg * w) @ p_reg + (f_log * wl) @ p_log)
    return out


def _lagrange_on_interval(x: np.ndarray, a: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Coefficients in tau of the quadratic Lagrange basis of nodes ``x``.

    ``x`` (n, 3) element nodes; the interval is ``s = a + h tau``. Returns
    (n, 3 basis, 3 powers).
    """
    coef = np.empty(x.shape[:1] + (3, 3))
    for i in range(3):
        j, k = [m for m in range(3) if m != i]
        da, db = a - x[:, j], a - x[:, k]
        denom = (x[:, i] - x[:, j]) * (x[:, i] - x[:, k])
        coef[:, i, 0] = da * db / denom
        coef[:, i, 1] = h * (da + db) / denom
        coef[:, i, 2] = h * h / denom
    return coef


def element_basis(
    nodes: np.ndarray, order: int, quadratic_from: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Per interval: the global node indices and tau-polynomial coefficients.

    Order 1: hat functions. Order 2: quadratic Lagrange elements on
    consecutive interval pairs (odd node count). ``quadratic_from = k``
    with order 1 makes the intervals from node k on quadratic (an even
    number of them): linear where the contact edge sweeps, quadratic on
    the smooth far field. Returns ``(index (n_int, 3), coef (n_int, 3, 3))``
    (unused basis slots have zero coefficients).
    """
    a, b = nodes[:-1], nodes[1:]
    n_int = len(a)
    k = 0 if order == 2 else (n_int if quadratic_from is None else quadratic_from)
    if order not in (1, 2) or (n_int - k) % 2:
        raise ValueError("order must be 1 or 2, with an even number of quadratic intervals")
    j = np.arange(n_int)
    index = np.stack([j, j + 1, j + 1], axis=1)
    coef = np.zeros((n_int, 3, 3))
    coef[:, 0, :2] = [1.0, -1.0]
    coef[:, 1, 1] = 1.0
    quad = j >= k
    if quad.any():
        first = k + 2 * ((j[quad] - k) // 2)
        index[quad] = first[:, None] + np.arange(3)[None, :]
        coef[quad] = _lagrange_on_interval(nodes[index[quad]], a[quad], (b - a)[quad])
    return index, coef


def influence_matrix(
    nodes: np.ndarray, *, order: int = 2, quadratic_from: int | None = None, chunk: int = 128
) -> np.ndarray:
    """Matrix ``G`` with ``q(r_i) = sum_j G_ij p_j`` for nodal pressures.

    Parameters
    ----------
    nodes
        Increasing radii starting at 0 (any length unit; G has that unit).
    order
        Pressure interpolation: 1 (piecewise linear) or 2 (piecewise
        quadratic on node pairs; odd node count).
    quadratic_from
        With order 1: quadratic intervals from this node on (see
        :func:`element_basis`).
    chunk
        Rows computed at once (bounds the memory of the vectorized pass).
    """
    nodes = np.asarray(nodes, dtype=float)
    if nodes[0] != 0.0 or np.any(np.diff(nodes) <= 0):
        raise ValueError("nodes must start at 0 and increase strictly")
    n = len(nodes)
    index, coef = element_basis(nodes, order, quadratic_from)
    G = np.zeros((n, n))
    for start in range(0, n, chunk):
        rows = np.arange(start, min(n, start + chunk))
        mom = interval_moments(nodes[rows, None], nodes[None, :-1], nodes[None, 1:])
        contrib = np.einsum("rip,ikp->rik", mom, coef)  # (rows, interval, basis)
        block = np.zeros((len(rows), n))
        for k in range(index.shape[1]):
            np.add.at(block.T, index[:, k], contrib[:, :, k].T)
        G[rows] = block
    return G


def area_weights(
    nodes: np.ndarray, order: int = 2, quadratic_from: int | None = None
) -> np.ndarray:
    """``w_i = 2 pi int phi_i(r) r dr``: the force is ``F = w @ p``."""
    t, w = _gauss()
    index, coef = element_basis(nodes, order, quadratic_from)
    a, h = nodes[:-1], np.diff(nodes)
    s = a[:, None] + h[:, None] * t[None, :]  # (n_int, n_gauss)
    powers = t[:, None] ** np.arange(3)[None, :]
    basis = np.einsum("ikp,gp->ikg", coef, powers)  # (n_int, k, n_gauss)
    local = np.einsum("ikg,ig,g->ik", basis, s * h[:, None], w) * 2 * np.pi
    out = np.zeros(len(nodes))
    for k in range(index.shape[1]):
        np.add.at(out, index[:, k], local[:, k])
    return out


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
