"""The layer correction on a moving grid: low-rank factors against the exact product."""

import dataclasses
import functools

import numpy as np
import pytest

from halfspace import layer
from halfspace.edge_grid import STRETCHES
from halfspace.kernel import influence_matrix, tail_operator
from halfspace.layer import LayerOperator, transfer_minus_one
from halfspace.model import radial_grid


@functools.lru_cache(maxsize=2)
def _bonded(scales):
    # a fine zone then growing spacing, like an edge-following grid's outer part
    nodes = radial_grid(dr=0.01, r_fine=0.6, r_max=10, growth=1.15)
    G = influence_matrix(nodes, order=2)
    s, T, w = tail_operator(nodes)
    return LayerOperator.build(nodes, 2, None, s, w / (2 * np.pi * s), G, T, thickness=1.0,
                               base="bonded", poisson=0.3, scales=scales)


def _operator(base, poisson, scales):
    # the Bessel factors and their low-rank factors do not depend on the base or nu
    return dataclasses.replace(_bonded(scales), base=base, poisson=poisson)


@pytest.mark.parametrize("base, poisson", [("bonded", 0.3), ("bonded", 0.5),
                                           ("frictionless", 0.3)])
def test_factored_operator_is_the_exact_one_at_every_stretch(base, poisson):
    """``|[dG, dT]_factored - exact|_2`` within the stated bound, itself within the tolerance."""
    op = _operator(base, poisson, STRETCHES)
    A_l, A_r, _, B_r = op.nodes_block.factors
    assert A_l.shape[1] < A_l.shape[0] and B_r.shape[0] < B_r.shape[1]  # a true compression
    assert op.tail_block.factors[1].shape[0] < op.tail_block.J.shape[0]
    assert 0 < op.factor_bound <= layer.FACTOR_TOLERANCE
    norm_G = np.linalg.norm(op.G, 2)
    lo, hi = STRETCHES
    for scale in np.exp(np.linspace(np.log(lo), np.log(hi), 6)):
        G, T = op.operators(scale)
        G_exact, T_exact = op.operators(scale, exact=True)
        error = np.linalg.norm(np.hstack((G - G_exact, T - T_exact)), 2) / norm_G
        assert error <= op.factor_bound
        # the correction itself is resolved: it is not below the error level
        assert np.linalg.norm(G_exact - op.G, 2) / norm_G > 1e3 * layer.FACTOR_TOLERANCE
    with pytest.raises(ValueError, match="outside"):
        op.operators(1.1 * hi)


def test_fixed_grid_keeps_the_exact_product():
    """One stretch: no factors, the operator of the full product bit for bit."""
    op = _operator("bonded", 0.3, (1.0, 1.0))
    assert op.nodes_block.factors is None and op.tail_block.factors is None
    assert op.factor_bound == 0.0
    for a, b in zip(op.operators(1.0), op.operators(1.0, exact=True), strict=True):
        assert np.array_equal(a, b)


def test_transfer_function_within_the_bound_premise():
    """``-1 <= L - 1 <= 0`` (a layer on a rigid base is stiffer than the half space): the
    error bound of the factors takes ``|L - 1| <= 1``."""
    x = np.linspace(0.0, 60.0, 6001)
    for base, poisson in (("bonded", 0.0), ("bonded", 0.3), ("bonded", 0.5),
                          ("frictionless", 0.3)):
        d = transfer_minus_one(x, base, poisson)
        assert np.all(d >= -1.0) and np.all(d <= 0.0)
