"""Axisymmetric P2 elasticity against the Lame hollow sphere; Prony conversion."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from skfem import (
    Basis,
    ElementTriP2,
    ElementVector,
    FacetBasis,
    LinearForm,
    MeshTri,
    MeshTri2,
    asm,
    condense,
    solve,
)
from skfem.helpers import dot

from fem.forms import StrainOperator, stress, unit_stiffness
from fem.material import prony_from_creep, sphere_modulus_factor
from vecontact.case import CreepTerm, Material

A_IN, B_OUT, P_IN, E, NU = 1.0, 2.0, 1.0, 1.0, 0.3


def _quarter_annulus(n: int) -> MeshTri2:
    """Quarter annulus a <= rho <= b in the (r, z) half-plane, curved P2."""
    rho = np.linspace(A_IN, B_OUT, n + 1)
    th = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 4 * n + 1)  # half annulus touching the axis
    m = MeshTri.init_tensor(rho, th)
    x = np.vstack((m.p[0] * np.cos(m.p[1]), m.p[0] * np.sin(m.p[1])))
    m = replace(m, doflocs=np.ascontiguousarray(x))
    q = MeshTri2.from_mesh(m)
    bf = q.boundary_facets()
    v = q.p[:, q.facets[:, bf]]
    rr = np.hypot(v[0], v[1])
    inner = bf[np.all(np.abs(rr - A_IN) < 1e-9, axis=0)]
    outer = bf[np.all(np.abs(rr - B_OUT) < 1e-9, axis=0)]
    axis = bf[np.all(np.abs(v[0]) < 1e-12, axis=0)]
    x = q.doflocs.copy()
    for facets, radius in ((inner, A_IN), (outer, B_OUT)):
        d = q.dofs.get_facet_dofs(facets).flatten()
        x[:, d] *= radius / np.linalg.norm(x[:, d], axis=0)
    q = replace(q, doflocs=x)
    return q.with_boundaries({"inner": inner, "outer": outer, "axis": axis})


def _lame_error(n: int) -> tuple[float, float]:
    m = _quarter_annulus(n)
    ib = Basis(m, ElementVector(ElementTriP2()), intorder=6)
    lam = E * NU / ((1 + NU) * (1 - 2 * NU))
    mu = E / (2 * (1 + NU))
    K_lam, K_mu = unit_stiffness(ib)
    K = lam * K_lam + mu * K_mu

    @LinearForm
    def pressure(v, w):
        return -P_IN * dot(w.n, v) * 2 * math.pi * w.x[0]

    f = asm(pressure, FacetBasis(m, ib.elem, facets=m.boundaries["inner"], intorder=6))
    D = ib.get_dofs("axis").all("u^1")
    # one rigid z translation remains: pin u_z at one axis node
    D = np.concatenate((D, ib.get_dofs("axis").all("u^2")[:1]))
    u = solve(*condense(K, f, D=D))
    # Lame: u_rho = A rho + B / rho^2
    Ac = P_IN * A_IN**3 / (B_OUT**3 - A_IN**3) * (1 - 2 * NU) / E
    Bc = P_IN * A_IN**3 * B_OUT**3 / (B_OUT**3 - A_IN**3) * (1 + NU) / (2 * E)
    uh = ib.interpolate(u)
    x = np.asarray(ib.global_coordinates())
    rho = np.hypot(x[0], x[1])
    ur = Ac * rho + Bc / rho**2
    ex = np.stack((ur * x[0] / rho, ur * x[1] / rho))
    # remove the rigid translation fixed by the pin (zero for the exact field on the axis)
    w = ib.dx * 2 * math.pi * x[0]
    shift = np.sum((uh[1] - ex[1]) * w) / np.sum(w)
    err = np.sqrt(np.sum(((uh[0] - ex[0]) ** 2 + (uh[1] - shift - ex[1]) ** 2) * w))
    norm = np.sqrt(np.sum((ex[0] ** 2 + ex[1] ** 2) * w))
    return err / norm, B_OUT / n


def test_lame_hollow_sphere_third_order():
    errs, hs = zip(*(_lame_error(n) for n in (2, 4, 8)), strict=True)
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert errs[-1] < 3e-4
    assert abs(slope - 3.0) < 0.3, (errs, slope)


def test_strain_operator_matches_stiffness():
    m = _quarter_annulus(2)
    ib = Basis(m, ElementVector(ElementTriP2()), intorder=4)
    K_lam, K_mu = unit_stiffness(ib)
    B = StrainOperator(ib)
    u = np.random.default_rng(0).standard_normal(ib.N)
    f = B.force(stress(0.7, 1.3, B.strain(u)))
    np.testing.assert_allclose(f, (0.7 * K_lam + 1.3 * K_mu) @ u, rtol=0, atol=1e-12 * np.abs(f).max())


def test_prony_round_trip_sls():
    p = prony_from_creep(Material.standard_linear_solid(1e9, 1e10, 1e-3))
    assert p.rates[0] == pytest.approx(1.0 / (1e-3 * 1e9 / 1e10), rel=1e-12)
    assert p.moduli[0] == pytest.approx(9e9, rel=1e-12)


def test_prony_round_trip_three_terms():
    mat = Material(E_0=1e10, terms=(CreepTerm(2e9, 1e-4), CreepTerm(3e9, 1e-2), CreepTerm(5e9, 1e-3)))
    p = prony_from_creep(mat)
    s = np.logspace(-3, 7, 21)
    sC = 1 / mat.E_0 + sum((1 / t.modulus) / (1 + s * t.tau) for t in mat.terms)
    sY = p.long_term + np.sum(p.moduli[:, None] * s / (s + p.rates[:, None]), axis=0)
    np.testing.assert_allclose(sC * sY, 1.0, atol=1e-13)
    assert p.instantaneous == pytest.approx(mat.E_0, rel=1e-12)
    # time domain: int Y(t - t') dC(t') = 1 (trapezoid on a fine grid)
    t = np.linspace(0, 0.05, 200001)
    dC = np.diff(mat.compliance(t))
    tm = 0.5 * (t[1:] + t[:-1])
    conv = p.modulus(t[-1]) / mat.E_0 + np.sum(p.modulus(t[-1] - tm) * dC)
    assert conv == pytest.approx(1.0, abs=1e-4)


def test_modulus_conversion():
    assert sphere_modulus_factor(0.3, "flat") == pytest.approx(0.5 * 0.91)
    assert sphere_modulus_factor(0.3, "sphere") == pytest.approx(0.91)
