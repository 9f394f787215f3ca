"""Creep of an axisymmetric cylinder under a step uniaxial stress.

Proportional form: ``eps_zz(t) = sigma C(t) / kappa`` (the case's creep
compliance, converted to the sphere's Young's modulus). Shear-only
relaxation: ``eps_zz(t) = sigma / (9 K) + sigma E_0 C(t) / (3 G_0)``.
Both are reproduced by the internal-variable update of ``fem.stepping``
with second-order accuracy in the step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from skfem import Basis, ElementTriP2, ElementVector, FacetBasis, LinearForm, MeshTri, asm, condense, solve

from fem.forms import StrainOperator, unit_stiffness
from fem.material import sphere_law, sphere_modulus_factor
from fem.stepping import State, step_load, step_update
from vecontact.case import CreepTerm, Material

SIGMA, NU = 1e6, 0.3
MATERIAL = Material(E_0=1e10, terms=(CreepTerm(1.0 / (1 / 1e9 - 1 / 1e10), 1e-3),))


def _creep(relaxation: str, material: Material, dt: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    m = MeshTri.init_tensor(np.linspace(0, 1, 3), np.linspace(0, 1, 3)).with_defaults()
    ib = Basis(m, ElementVector(ElementTriP2()), intorder=4)
    law = sphere_law(material, NU, "flat", relaxation)
    K_lam, K_mu = unit_stiffness(ib)
    strain = StrainOperator(ib)

    @LinearForm
    def top(v, w):
        return -SIGMA * v[1] * 2 * math.pi * w.x[0]

    f = asm(top, FacetBasis(m, ib.elem, facets=m.boundaries["top"]))
    D = np.concatenate((ib.get_dofs("left").all("u^1"), ib.get_dofs("bottom").all("u^2")))
    nel, nqp = strain.shape
    state = State(0.0, 0.0, np.zeros(ib.N), np.zeros((4, nel, nqp)),
                  np.zeros((len(law.prony.moduli), 4, nel, nqp)))
    times, eps_zz = [], []
    for t in np.concatenate(([0.0], np.arange(1, round(t_end / dt) + 1) * dt)):
        step = t - state.t
        modulus, b = step_load(law, strain, state, step)
        A = K_lam * law.lame(modulus)[0] + K_mu * law.lame(modulus)[1]
        u = solve(*condense(A, b + f, D=D))
        eps, hist = step_update(law, strain, state, step, u)
        state = State(t, 0.0, u, eps, hist)
        times.append(t)
        eps_zz.append(-eps[1].mean())
    return np.array(times), np.array(eps_zz)


def _exact(relaxation: str, material: Material, t: np.ndarray) -> np.ndarray:
    kappa = sphere_modulus_factor(NU, "flat")
    if relaxation == "proportional":
        return SIGMA * material.compliance(t) / kappa
    bulk = kappa * material.E_0 / (3 * (1 - 2 * NU))
    g0 = kappa * material.E_0 / (2 * (1 + NU))
    return SIGMA / (9 * bulk) + SIGMA * material.E_0 * material.compliance(t) / (3 * g0)


@pytest.mark.parametrize("relaxation", ["proportional", "shear"])
def test_creep_follows_compliance(relaxation):
    t, e = _creep(relaxation, MATERIAL, 2e-5, 3e-3)
    ex = _exact(relaxation, MATERIAL, t)
    assert e[0] == pytest.approx(ex[0], rel=1e-10)  # instantaneous response: E_0
    assert np.max(np.abs(e - ex)) / ex[-1] < 2e-3


@pytest.mark.parametrize("relaxation", ["proportional", "shear"])
def test_creep_second_order_in_time(relaxation):
    errs = []
    dts = (1e-4, 5e-5, 2.5e-5)
    for dt in dts:
        t, e = _creep(relaxation, MATERIAL, dt, 1e-3)
        errs.append(abs(e[-1] - _exact(relaxation, MATERIAL, t[-1])))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(slope - 2.0) < 0.2, (errs, slope)


def test_several_creep_times():
    mat = Material(E_0=1e10, terms=(CreepTerm(4e9, 2e-4), CreepTerm(2e9, 2e-3)))
    t, e = _creep("proportional", mat, 1e-5, 4e-3)
    ex = _exact("proportional", mat, t)
    assert np.max(np.abs(e - ex)) / ex[-1] < 2e-3
