"""vecontact.plots: the profiles plot spans where the profiles are, not the whole grid."""

from __future__ import annotations

import numpy as np
import pytest
from foundation_helpers import NM

from vecontact.plots import profile_view_radius

RADIUS = 10e-6


def _sphere_profiles(r, centre_gaps):
    return np.array([h + r**2 / (2 * RADIUS) for h in centre_gaps])


def test_the_view_ends_where_the_last_profile_leaves_the_plotted_gap_range():
    r = np.linspace(0.0, 1700 * NM, 1701)  # 1 nm grid, like the half-space's far grid
    gap = _sphere_profiles(r, [0.5 * NM, 2 * NM, 10 * NM])
    limit = 12 * NM
    # the flattest (lowest) profile leaves at sqrt(2 R (limit - 0.5 nm)) = 479.6 nm
    leaves = np.sqrt(2 * RADIUS * (limit - 0.5 * NM))
    assert profile_view_radius(r, gap, limit) == pytest.approx(1.1 * leaves, abs=1.1 * NM)
    assert profile_view_radius(r, gap, limit) < 0.35 * r[-1]


def test_the_whole_grid_is_kept_when_a_profile_is_still_inside_at_its_end():
    r = np.linspace(0.0, 300 * NM, 301)
    gap = _sphere_profiles(r, [0.5 * NM])
    assert profile_view_radius(r, gap, 30 * NM) == r[-1]
    assert profile_view_radius(r, gap + 40 * NM, 30 * NM) == r[-1]  # nothing inside: all of it
