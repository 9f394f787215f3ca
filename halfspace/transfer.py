"""Nodal fields moved between radial grids (cubic spline, far-field decay).

The edge-following grid (:mod:`halfspace.edge_grid`) moves with the
contact edge, and states of one path then live on different grids:
their deformations, Kelvin-Voigt histories and profiles move between
grids by :func:`transfer`, accurate on fields both grids resolve. Radii
in any one unit (the solvers: ``ell``, :mod:`halfspace.model`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import get_lapack_funcs

__all__ = ["transfer"]

#: LAPACK's tridiagonal solver: the spline's slopes; called directly, because a transfer
#: runs several times per time step and scipy's CubicSpline spent most of its ~0.3 ms
#: checking and wrapping its input
_gtsv = get_lapack_funcs("gtsv", dtype=np.float64)


def transfer(values: np.ndarray, r_old: np.ndarray, r_new: np.ndarray) -> np.ndarray:
    """Nodal fields ``(..., n_old)`` on ``r_old`` interpolated onto ``r_new``.

    Cubic spline with zero slope on the axis (the fields are even in r) and
    not-a-knot at the last node (scipy's ``CubicSpline(bc_type=((1, 0),
    "not-a-knot"))``, the same equations); beyond the old grid the far-field
    decay ``f(r) = f_N r_N / r`` that the tail quadrature assumes.
    """
    if r_old is r_new or (len(r_old) == len(r_new) and np.array_equal(r_old, r_new)):
        return np.array(values, copy=True)
    values = np.asarray(values, dtype=float)
    if values.size == 0:  # no fields (an elastic body's Kelvin-Voigt history)
        return np.empty(values.shape[:-1] + (len(r_new),))
    x = np.asarray(r_old, dtype=float)
    r_new = np.asarray(r_new, dtype=float)
    # one field as a vector, several as the columns of a matrix (nodes first)
    y = values if values.ndim == 1 else values.reshape(-1, len(x)).T
    inside = r_new <= x[-1]
    out = np.empty((len(r_new),) + y.shape[1:])
    out[inside] = _spline(x, y, r_new[inside])
    decay = x[-1] / r_new[~inside]
    out[~inside] = y[-1] * (decay if y.ndim == 1 else decay[:, None])
    return out if values.ndim == 1 else out.T.reshape(values.shape[:-1] + (len(r_new),))


def _spline(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The clamped (zero slope at ``x[0]``), not-a-knot (end) cubic spline through ``y``
    (``(n,)`` or ``(n, fields)``) on the knots ``x`` (n >= 3), evaluated at ``at``
    (inside, or below ``x[0]``: the first piece continued)."""
    n = len(x)
    dx = np.diff(x)
    h = dx if y.ndim == 1 else dx[:, None]  # broadcast over the fields
    slope = np.diff(y, axis=0) / h
    # the slopes s_i at the knots: C2 continuity at the interior knots (a tridiagonal
    # system), s_0 = 0, and the third derivative continuous at x[-2] (not-a-knot)
    diag = np.empty(n)
    upper = np.empty(n - 1)
    lower = np.empty(n - 1)
    rhs = np.empty_like(y)
    diag[1:-1] = 2.0 * (dx[:-1] + dx[1:])
    upper[1:] = dx[:-1]
    lower[:-1] = dx[1:]
    rhs[1:-1] = 3.0 * (h[1:] * slope[:-1] + h[:-1] * slope[1:])
    diag[0], upper[0], rhs[0] = 1.0, 0.0, 0.0
    span = x[-1] - x[-3]
    diag[-1], lower[-1] = dx[-2], span
    rhs[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * span + dx[-1]) * dx[-2] * slope[-1]) / span
    *_, s, info = _gtsv(lower, diag, upper, rhs, overwrite_dl=True, overwrite_d=True,
                        overwrite_du=True, overwrite_b=True)
    if info != 0:  # pragma: no cover - a singular system: knots not increasing
        raise ValueError(f"spline transfer: LAPACK gtsv failed (info = {info})")
    # the piece of each point and its polynomial in (r - x_k), as scipy's PPoly
    k = np.searchsorted(x[1:-1], at, side="right")  # 0 .. n - 2: the end pieces continued
    hk, sk, mk = h[k], s[k], slope[k]
    t = (sk + s[k + 1] - 2.0 * mk) / hk
    d = at - x[k]
    if y.ndim > 1:
        d = d[:, None]
    return ((t / hk * d + (mk - sk) / hk - t) * d + sk) * d + y[k]
