"""Graded sphere meshes: geometry, grading, quality, determinism, meshio round trip."""

from __future__ import annotations

import numpy as np
import pytest

from meshes import MeshSpec, build_sphere_mesh, load_mesh, mesh_quality, save_mesh

SPEC = MeshSpec(10e-6, 1e-9, 300e-9, 0.3)


@pytest.fixture(scope="module")
def mesh():
    return build_sphere_mesh(SPEC)


def test_geometry_and_area(mesh):
    R = SPEC.sphere_radius
    d = mesh.dofs.get_facet_dofs(mesh.boundaries["surface"]).flatten()
    x = mesh.doflocs[:, d]
    assert np.max(np.abs(np.hypot(x[0], x[1] - R) - R)) < 1e-12 * R  # P2 nodes on the circle
    from skfem import Basis, ElementTriP1

    area = Basis(mesh, ElementTriP1(), intorder=4).dx.sum()
    assert area == pytest.approx(np.pi * R**2 / 4, rel=1e-9)


def test_grading_and_quality(mesh):
    q = mesh_quality(mesh)
    assert q["min_angle_deg"] > 25
    assert 0.5 * SPEC.pole_size < q["min_surface_edge_m"] <= SPEC.pole_size
    assert q["max_edge_m"] <= np.sqrt(2) * SPEC.largest
    f = mesh.facets[:, mesh.boundaries["surface"]]
    r = mesh.p[0, f].mean(axis=0)
    edge = np.hypot(*(mesh.p[:, f[0]] - mesh.p[:, f[1]]))
    assert edge[r < SPEC.fine_radius].max() <= np.sqrt(2) * SPEC.pole_size


def test_deterministic(mesh):
    again = build_sphere_mesh(SPEC)
    np.testing.assert_array_equal(again.p, mesh.p)
    np.testing.assert_array_equal(again.t, mesh.t)


@pytest.mark.parametrize("suffix", [".vtu", ".msh"])
def test_meshio_round_trip(mesh, tmp_path, suffix):
    path = save_mesh(mesh, tmp_path / f"m{suffix}", radius=SPEC.sphere_radius)
    back, radius = load_mesh(path)
    assert radius == SPEC.sphere_radius
    np.testing.assert_allclose(back.p, mesh.p, rtol=0, atol=1e-15)
    assert {k: len(v) for k, v in back.boundaries.items()} == {
        k: len(v) for k, v in mesh.boundaries.items()}
