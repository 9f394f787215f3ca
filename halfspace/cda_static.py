r"""The CDA equilibrium curve ``h0(h) = h - kappa S(h)`` and its folds.

Units: gaps and drive in z0, compliances ``kappa = c / z0^(7/2)`` with
``c = 2 A sqrt(R/2) / (3 pi E)`` (docs/model.md §6), so that the central
deformation of a relaxed body is ``u = -kappa S(h)`` with

.. math::

    S(h) = I_8 h^{-17/2} - I_2 h^{-5/2},\qquad
    G(h) = -S'(h) = 9 I_9 h^{-19/2} - 3 I_3 h^{-7/2}

(``S < 0`` far out: a bulge, ``u > 0``). The slope ``dh0/dh = 1 + kappa
G(h)`` has at most two positive zeros ``h_a < h_b`` (Descartes:
``h^(19/2) + kappa (9 I_9 - 3 I_3 h^6)``): ``h0(h)`` has a local maximum
at ``h_a`` and a local minimum at ``h_b``; the stable branches under
drive control are the contact branch ``h <= h_a`` and the outer branch
``h >= h_b``. Approach jumps in at ``h0(h_b)``, retraction out at
``h0(h_a)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

__all__ = ["cda_integral", "cda_static_path", "folds", "invert", "jump_target", "shape", "slope",
           "stiffness"]


def cda_integral(m: int) -> float:
    """``I_m = int_1^inf (x-1)^(-1/2) x^(-m-1) dx = (2m)! pi / (2^m m!)^2``."""
    return math.factorial(2 * m) * math.pi / (2**m * math.factorial(m)) ** 2


I2, I3, I8, I9 = (cda_integral(m) for m in (2, 3, 8, 9))


def shape(h):
    """``S(h) = I_8 h^-8.5 - I_2 h^-2.5`` (h in z0)."""
    return I8 * h**-8.5 - I2 * h**-2.5


def stiffness(h):
    """``G(h) = -dS/dh = 9 I_9 h^-9.5 - 3 I_3 h^-3.5``."""
    return 9 * I9 * h**-9.5 - 3 * I3 * h**-3.5


def slope(h, kappa: float):
    """``dh0/dh = 1 + kappa G(h)`` of the curve ``h0 = h - kappa S(h)``."""
    return 1.0 + kappa * stiffness(h)


def folds(kappa: float) -> tuple[float, float] | None:
    """Zeros ``(h_a, h_b)`` of the slope, or None when the curve is monotonic."""
    h_min = (85.5 * I9 / (10.5 * I3)) ** (1 / 6)  # where G is smallest
    if slope(h_min, kappa) >= 0:
        return None
    h_far = 2.0 * (6 * kappa * I3) ** (1 / 3.5) + h_min
    f = lambda h: slope(h, kappa)  # noqa: E731
    return brentq(f, 1e-3 * h_min, h_min, xtol=1e-14), brentq(f, h_min, h_far, xtol=1e-14)


def invert(h0: np.ndarray, kappa: float, inner: np.ndarray, fold: tuple | None) -> np.ndarray:
    """Gap h on a stable branch with ``h - kappa S(h) = h0`` (vectorized).

    ``inner`` selects the contact branch ``(0, h_a]`` per point, else the
    outer branch ``[h_b, inf)``. Bisection in ``log h`` (the curve is
    increasing on both branches), to machine precision.
    """
    h0 = np.asarray(h0, dtype=float)
    inner = np.broadcast_to(inner, h0.shape)
    lo = np.full(h0.shape, 1e-3)
    hi = np.full(h0.shape, max(10.0, float(np.max(h0, initial=0.0))) + 10.0)
    if fold is not None:
        lo = np.where(inner, lo, fold[1])
        hi = np.where(inner, fold[0], hi)
    f = lambda h: h - kappa * shape(h) - h0  # noqa: E731
    while np.any(f(lo) > 0):
        lo = np.where(f(lo) > 0, lo / 10, lo)
    while np.any(f(hi) < 0):
        hi = np.where(f(hi) < 0, hi * 2, hi)
    lo, hi = np.log(lo), np.log(hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        up = f(np.exp(mid)) > 0
        lo, hi = np.where(up, lo, mid), np.where(up, mid, hi)
    return np.exp(0.5 * (lo + hi))


def jump_target(target: float, kappa: float, into_contact: bool) -> float:
    """Gap on the far stable branch where ``h - kappa S(h) = target``."""
    fold = folds(kappa)
    return float(invert(np.array([target]), kappa, np.array([into_contact]), fold)[0])


def cda_static_path(t: np.ndarray, h0: np.ndarray, kappa: float):
    """Follow the stable branches of the curve along a sampled drive.

    Parameters
    ----------
    t, h0
        Sample times (s, or pseudo-time) and nominal separations (z0).
    kappa
        Compliance (units of the module docstring).

    Returns
    -------
    t, h0, h : arrays
        Samples with, at each jump, two extra samples at the fold
        (same time and h0: the gap before and after).
    jumps : list of (kind, index of the sample after the jump)
    """
    fold = folds(kappa)
    out_t, out_h0, inner, exact = [], [], [], []
    jumps = []
    on_inner = False
    if fold is not None:
        h0_a, h0_b = (h - kappa * shape(h) for h in fold)
        on_inner = bool(h0[0] < h0_b)
    for n in range(len(t)):
        if fold is not None and n > 0:
            cross = None
            if not on_inner and h0[n] < h0_b:
                cross, level, h_before, kind = True, h0_b, fold[1], "in"
            elif on_inner and h0[n] > h0_a:
                cross, level, h_before, kind = False, h0_a, fold[0], "out"
            if cross is not None:
                w = (level - h0[n - 1]) / (h0[n] - h0[n - 1])
                t_j = t[n - 1] + w * (t[n] - t[n - 1])
                h_after = jump_target(level, kappa, cross)
                out_t += [t_j, t_j]
                out_h0 += [level, level]
                inner += [not cross, cross]
                exact += [h_before, h_after]
                jumps.append((kind, len(out_t) - 1))
                on_inner = cross
        out_t.append(t[n])
        out_h0.append(h0[n])
        inner.append(on_inner)
        exact.append(np.nan)
    out_h0 = np.array(out_h0)
    exact = np.array(exact)
    h = invert(out_h0, kappa, np.array(inner), fold)
    h = np.where(np.isnan(exact), h, exact)
    return np.array(out_t), out_h0, h, jumps
