"""The weighted force residual of one curve on its resampled separation axis.

Each segment (approach, hold, retract) is cut into ``n_bins`` equal time
intervals; at the constant drive speed of a segment these are equal
intervals of the drive (the separation axis). Data and model are both
averaged over the samples of each bin (the model is evaluated at every
measured time first), so the comparison is exact for any curvature of
F(h0) inside a bin, and every part of the curve counts by its length of
separation axis, not by its number of samples.

Weights (effective variance). Bin i has the standard deviation

    sigma_i^2 = sigma_F^2 / n_i + (0.5 |dF_i|)^2

with sigma_F the force noise of the samples (from their first
differences, robust), n_i the samples in the bin, and dF_i the change of
the binned data force per bin (central difference). The second term is
the force error of half a bin of uncertainty on the separation axis. It
is what keeps jumps from dominating: at a jump dF_i is the jump height,
so a model jump half a bin away from the measured one costs a residual of
order one instead of (jump height / noise), and the fit is decided by the
smooth parts of the curve on which the jump positions depend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fit.data import Curve

__all__ = ["Bins", "bin_curve", "force_noise"]


def force_noise(force: np.ndarray) -> float:
    """Sample noise of a force signal, N (robust: MAD of first differences / sqrt 2)."""
    d = np.diff(force)
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2))


@dataclass(frozen=True)
class Bins:
    """Binning of one curve.

    Parameters
    ----------
    index
        Bin of every sample.
    count
        Samples per bin.
    force
        Mean measured force per bin, N.
    sigma
        Standard deviation of each bin's residual, N (module docstring).
    h0, segment
        Mean measured h0 (m) and the segment of each bin.
    """

    index: np.ndarray
    count: np.ndarray
    force: np.ndarray
    sigma: np.ndarray
    h0: np.ndarray
    segment: np.ndarray

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Bin means of per-sample ``values``."""
        return np.bincount(self.index, values, minlength=len(self.count)) / self.count


def bin_curve(curve: Curve, n_bins: int = 40) -> Bins:
    """Bins of ``curve``: ``n_bins`` per segment (fewer for short segments)."""
    index = np.empty(len(curve), dtype=int)
    seg_of_bin = []
    offset = 0
    for s in range(curve.n_segments):
        m = np.flatnonzero(curve.segment == s)
        k = min(n_bins, max(1, len(m) // 3))  # at least ~3 samples per bin
        t = curve.t[m]
        edges = np.linspace(t[0], t[-1], k + 1)
        idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, k - 1)
        used, idx = np.unique(idx, return_inverse=True)  # drop empty bins
        index[m] = offset + idx
        seg_of_bin += [s] * len(used)
        offset += len(used)
    count = np.bincount(index, minlength=offset).astype(float)
    force = np.bincount(index, curve.force, minlength=offset) / count
    h0 = np.bincount(index, curve.h0, minlength=offset) / count
    segment = np.array(seg_of_bin)
    # force change per bin along each segment (central differences, one-sided at the ends)
    change = np.zeros(offset)
    for s in range(curve.n_segments):
        b = np.flatnonzero(segment == s)
        if len(b) > 1:
            change[b] = np.gradient(force[b])
    noise = force_noise(curve.force)
    sigma = np.sqrt(noise**2 / count + (0.5 * change) ** 2)
    # a noiseless, flat stretch (synthetic data) must not get infinite weight
    floor = 1e-6 * max(float(np.ptp(curve.force)), 1e-30)
    sigma = np.maximum(sigma, floor)
    return Bins(index=index, count=count, force=force, sigma=sigma, h0=h0, segment=segment)
