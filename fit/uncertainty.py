"""Uncertainties of a least-squares fit and whether the data identify each parameter.

``cov = s^2 (J^T J)^-1`` at the optimum with ``s^2 = sum r^2 / (m - n)``
(the residual scales the covariance, so the weights need only be right
relatively), computed through the SVD of J: directions with singular
values below :data:`SINGULAR_CUTOFF` of the largest (J with unit
columns, so that the units of the parameters do not decide) are not
determined by the data at all and give sigma = inf to every parameter with weight in
them. A parameter is *identified* when its relative sigma is below
:data:`IDENTIFIED_REL_SIGMA` (ln-parameters; nuisance parameters: sigma
below z0 for the contact offset, 5 % of the force range for the baseline)
and it did not end at a bound.
"""

from __future__ import annotations

import math

import numpy as np

from fit.params import Free

__all__ = ["IDENTIFIED_REL_SIGMA", "SINGULAR_CUTOFF", "identify", "scaled_svd", "uncertainty"]

#: relative sigma (of ln-parameters) above which a parameter counts as not identified
IDENTIFIED_REL_SIGMA = 0.3
#: singular values of J below this fraction of the largest are undetermined directions
SINGULAR_CUTOFF = 1e-6


def scaled_svd(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """SVD of ``jac`` with unit columns: ``(u, sv, vt, scale, good)``.

    ``jac = u diag(sv) vt diag(scale)`` (``scale``: the column norms, 1 for a
    zero column); ``good``: the singular values above
    :data:`SINGULAR_CUTOFF` of the largest. The columns are scaled first so
    that the cutoff judges the data, not the parameters' units: the force
    offset's column (scale: the force range) is ~1e4 times a log-modulus's,
    and against it the contact offset's direction fell below the cutoff
    although the data determine it well (a real cell curve: every sigma
    infinite). A zero column (no sensitivity) stays an undetermined
    direction.
    """
    norms = np.linalg.norm(jac, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    u, sv, vt = np.linalg.svd(jac / scale, full_matrices=False)
    good = sv > SINGULAR_CUTOFF * sv[0] if sv.size and sv[0] > 0 else np.zeros_like(sv, bool)
    return u, sv, vt, scale, good


def uncertainty(jac: np.ndarray, res: np.ndarray, n_free: int) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviations and correlation of the fit variables (module docstring)."""
    dof = max(len(res) - n_free, 1)
    s2 = float(res @ res) / dof
    _, sv, vt, scale, good = scaled_svd(jac)
    inv = np.where(good, 1.0 / np.where(good, sv, 1.0) ** 2, 0.0)
    cov = (vt.T * inv) @ vt * s2 / np.outer(scale, scale)
    var = np.diag(cov).copy()
    # a parameter with any weight in an undetermined direction has no finite sigma
    null = (np.abs(vt[~good]) > 1e-3).any(axis=0) if (~good).any() else np.zeros(n_free, bool)
    null |= ~jac.any(axis=0)  # a zero column: no sensitivity at all
    var[null] = np.inf
    sd = np.sqrt(np.maximum(var, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr[null, :] = np.nan
    corr[:, null] = np.nan
    np.fill_diagonal(corr, 1.0)
    return sd, corr


def identify(params: list[Free], x: np.ndarray, sd_x: np.ndarray, value: np.ndarray, sigma: np.ndarray,
             *, z0: float, force_range: float, h0_range: float) -> tuple[list[bool], list[str]]:
    """``identified`` per parameter and a plain warning for each one that is not."""
    identified, warnings = [], []
    for f, xi, s, v, sx in zip(params, x, sigma, value, sd_x, strict=True):
        at_bound = min(xi - f.x_bounds[0], f.x_bounds[1] - xi) < 1e-3
        if f.log:
            ok = sx < IDENTIFIED_REL_SIGMA
            what = f"relative sigma {sx:.3g}" if math.isfinite(sx) else "sigma infinite"
        elif f.base_key == "data.h0_offset":
            ok, what = s < z0, f"sigma {s:.3g} m vs z0 = {z0:g} m"
        elif f.base_key == "data.force_offset":
            ok, what = s < 0.05 * force_range, f"sigma {s:.3g} N vs the force range {force_range:.3g} N"
        else:
            ok, what = s * h0_range < 0.05 * force_range, f"sigma {s:.3g} N/m"
        if at_bound:
            warnings.append(f"{f.key} ended at its bound ({v:.4g}): not identified")
        elif not ok:
            warnings.append(f"{f.key} is not identified by the data ({what})")
        identified.append(bool(ok and not at_bound))
    return identified, warnings
