"""The fine surface zone covers the contact edge the drive will reach (JKR estimate)."""

from __future__ import annotations

import math

import pytest

from fem.settings import edge_zone_width, fine_radius_estimate, jkr_contact_radius, resolve
from vecontact.case import default_case


@pytest.mark.parametrize("work", [1e-6, 8e-3, 0.1])
def test_jkr_radius_solves_the_jkr_relation(work):
    radius, penetration, modulus = 10e-6, 10e-9, 1e9
    a = jkr_contact_radius(radius, penetration, modulus, work)
    delta = a**2 / radius - math.sqrt(2 * math.pi * work * a / (0.5 * modulus))
    assert delta == pytest.approx(penetration, rel=1e-9)
    # adhesion enlarges the contact beyond Hertz, and vanishes with the work
    assert a > math.sqrt(radius * penetration)
    if work < 1e-5:
        assert a == pytest.approx(math.sqrt(radius * penetration), rel=2e-2)


def test_case3_keeps_its_fine_zone_and_soft_contacts_get_a_wider_one():
    """Case 3 (E_inf = 1 GPa): the padded Hertz radius (the former estimate)
    exceeds JKR at every R_s, so the mesh and the results are unchanged.
    E_inf = 1e8 Pa: JKR (590 nm) exceeds it and covers the largest contact
    the half-space solver finds there (495 nm, measured)."""
    for radius in (10e-6, 20e-6, 100e-6):
        case = default_case().with_overrides({"geometry.radius": radius})
        hertz = 1.35 * math.sqrt(radius * (10e-9 + 6 * case.forces.z0))
        assert fine_radius_estimate(case, radius) == pytest.approx(hertz, rel=1e-12)
    soft = default_case().with_overrides({"material.E_inf": 1e8, "material.E_0": 1e9})
    assert fine_radius_estimate(soft, 10e-6) > 1.15 * 495e-9


def test_under_resolved_edge_zone_is_reported(caplog):
    soft = default_case().with_overrides({"material.E_inf": 1e8, "material.E_0": 1e9})
    zone = edge_zone_width(1e8, soft.forces.z0, soft.forces.work_of_adhesion)
    assert zone == pytest.approx(0.154e-9, rel=1e-2)
    with caplog.at_level("WARNING"):
        resolve(soft)
    assert "under-resolved" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING"):
        resolve(soft.with_overrides({"fem.pole_element_size": 0.5e-9}))
        resolve(default_case())
    assert "under-resolved" not in caplog.text
