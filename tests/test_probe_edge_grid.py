"""Probe shapes other than the sphere on the edge-following grid (large Tabor parameter).

The edge grid follows the contact edge with a band of fixed length in the
adhesive-zone width x_edge; nothing in it assumes the sphere's profile. Two
checks that it keeps its accuracy for other profiles, at E = 1e8 Pa (A =
1e-19 J, z0 = 0.5 nm: x_edge = 0.15 nm, JKR-like):

- a table probe sampled from the sphere's paraboloid converges to the
  sphere's static path as its points get denser (PCHIP through the points);
- a rounded cone whose contact spreads from the cap onto the face: the
  largest force and contact radius, set on the face, converge under grid
  refinement at the sphere's second order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import halfspace
from vecontact.case import default_case
from vecontact.observables import pull_off_force

E = 1e8  # Pa
Z0, A = 0.5e-9, 1e-19
GAMMA = A / (16 * math.pi * Z0**2)
R = 10e-6  # the default sphere


def _static(geometry: dict, **numerics):
    over = {**geometry, "material.E": E, "drive.kind": "static", "numerics.grid": "edge"}
    over.update({f"numerics.{k}": v for k, v in numerics.items()})
    return halfspace.solve(default_case().with_overrides(over))


def _paraboloid_table(spacing: float) -> list[list[float]]:
    r = np.arange(0.0, 4e-6 + spacing / 2, spacing)
    return [[float(x), float(x * x / (2 * R))] for x in r]


def test_a_table_of_the_paraboloid_converges_to_the_sphere():
    """Pull-off and jump-out of a table probe sampled every 50 and 25 nm against the
    sphere's (same edge grid, 12 nm -> -10 nm): measured pull-off differences -6.2e-4 and
    +5.0e-5 relative (12x per halving: the interpolant's error, not the grid's; at 12.5 nm
    the difference, 0.7-1.4e-5, is at the level of the static trace's own pull-off
    tolerance), the jump-out h0 within 9 and 0.7 pm."""
    drive = {"drive.start": 12e-9, "drive.turn": -10e-9}
    sphere = _static(drive)
    tables = [_static({**drive, "geometry.probe": "table",
                       "geometry.profile": _paraboloid_table(s)}) for s in (50e-9, 25e-9)]
    errors = [abs(pull_off_force(t) / pull_off_force(sphere) - 1) for t in tables]
    assert errors[0] < 1e-3 and errors[1] < 1e-4
    assert errors[0] > 4 * errors[1]  # at least second order in the spacing
    out = [j.h0 for j in sphere.jumps if j.kind == "out"]
    assert [j.h0 for j in tables[1].jumps if j.kind == "out"] == pytest.approx(out, abs=2e-12)


def test_a_rounded_cone_converges_at_second_order_on_its_face():
    """Cone of half angle 80 deg with a 0.5 um cap (cap to r = 87 nm), 10 nm -> -40 nm: the
    contact ends at 228 nm, on the face. Levels halve dr and growth - 1 as the sphere's
    refinement (tests/test_halfspace_tabor.py); measured orders of the largest force and
    contact radius 1.78 and 1.76 on these three levels (1.89 and 1.87 on the next triple),
    the sphere's at this modulus 1.87 and 1.59.

    The pull-off, on the cap with the cap-face junction 27 nm outside the contact edge,
    converges at first order only (measured 0.80 and 0.93; 1.9 when the junction is far
    from the edge, with a 2 um cap): the kink of the profile's curvature is not a node of
    the grid. Its default-grid error is still small, 2.8e-4 relative (Richardson), and is
    asserted below 5e-4.
    """
    cone = {"geometry.probe": "cone", "geometry.half_angle": math.radians(80),
            "geometry.tip_radius": 0.5e-6, "drive.start": 10e-9, "drive.turn": -40e-9}
    fine = math.pi / 64 * E * Z0**2 / GAMMA / 4  # the default edge spacing, x_edge / 4
    runs = [_static(cone, dr=fine * f, growth=1 + 0.1 * f) for f in (4.0, 2.0)] + [_static(cone)]
    assert runs[-1].contact_radius.max() > 2.5 * 0.5e-6 * math.cos(math.radians(80))
    for values, measured in (([r.force.max() for r in runs], 1.78),
                             ([r.contact_radius.max() for r in runs], 1.76)):
        d1, d2 = values[1] - values[0], values[2] - values[1]
        assert d1 * d2 > 0  # monotone (the force from below, the radius from above)
        assert math.log2(d1 / d2) == pytest.approx(measured, abs=0.3)
    pull = [pull_off_force(r) for r in runs]
    d1, d2 = pull[0] - pull[1], pull[1] - pull[2]
    order = math.log2(d1 / d2)
    assert 0.5 < order < 1.3
    assert d2 / (2**order - 1) / pull[2] < 5e-4
