r"""Nondimensional half-space model of one case: scales, nodes, operators.

Unit system (all solvers in :mod:`halfspace` work in it):

- normal lengths (gap h, deformation u, drive h0) in ``z0``;
- radii in ``ell = sqrt(R z0)``, so that the undeformed gap is
  ``h0 + r^2/2`` for the sphere (any probe: ``h0 + f(r ell) / z0``,
  :meth:`Model.profile`);
- pressure in ``P = A / (6 pi z0^3)``, so that ``p(h) = (h^-9 - h^-3)``;
- compliances in ``1 / Lambda`` with ``Lambda = 2 P ell / (pi z0)``, so
  that eq 2 reads ``u = -c q`` with ``c = Lambda / E`` and ``q = G p``;
- forces in ``P ell^2`` and time in the shortest creep time (or 1 s for
  an elastic body).

Nodal pressures are interpolated piecewise quadratically on node pairs
(``pressure_order = 2``, error O(dr^4) for smooth pressure) or linearly
(order 1, O(dr^2)). Pressure beyond the last node is integrated
analytically by the tail quadrature of
:func:`halfspace.kernel.tail_operator`, with the far-field decay
``u(s) = u(r_max) r_max / s`` of the deformation (a half space's; a
layer's deformation decays faster, which only moves the tiny tail
pressure beyond a gap of 200 z0). A ``[sample]`` layer adds the smooth
correction of :mod:`halfspace.layer` to the operators; without it the
operators are the half space's, unchanged. Which nodes a case gets
(uniform, graded, edge-following) is the grid policy of
:mod:`halfspace.grids`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from halfspace.kernel import area_weights, influence_matrix, tail_operator
from halfspace.layer import LayerOperator
from vecontact.case import Case

__all__ = [
    "Model",
    "edge_zone_width",
    "fine_zone_end",
    "jkr_contact_radius",
    "model_on",
    "radial_grid",
]

def jkr_contact_radius(penetration: float, radius: float, work: float, modulus: float) -> float:
    """JKR contact radius (m) at ``penetration`` (m); E = 2 E* (Pa).

    Largest root of ``delta = a^2/R - sqrt(2 pi w a / E*)``.
    """
    e_star = modulus / 2.0

    def f(a: float) -> float:
        return a * a / radius - math.sqrt(2 * math.pi * work * a / e_star) - penetration

    a_min = (math.pi * work * radius**2 / (2 * e_star)) ** (1 / 3)  # where d delta/da = 0
    hi = max(2 * a_min, math.sqrt(radius * abs(penetration)) * 2 + a_min)
    while f(hi) < 0:
        hi *= 2
    return brentq(f, a_min, hi) if f(a_min) < 0 else a_min


def radial_grid(
    *, dr: float, r_fine: float, r_max: float, growth: float, uniform: bool = False,
    n_points: int | None = None,
) -> np.ndarray:
    """Radial nodes from 0 (same unit as the inputs).

    Uniform: ``n_points`` nodes at spacing ``dr``. Graded: spacing ``dr``
    up to ``r_fine``, then multiplied by ``growth`` per node up to ``r_max``.
    """
    if uniform:
        return dr * np.arange(n_points)
    n_fine = 2 * max(1, int(math.ceil(r_fine / dr / 2)))  # even: whole quadratic pairs
    nodes = list(dr * np.arange(n_fine + 1))
    h = dr
    while nodes[-1] < r_max or len(nodes) % 2 == 0:  # odd count for quadratic elements
        h *= growth
        nodes.append(nodes[-1] + h)
    return np.array(nodes)


def fine_zone_end(nodes: np.ndarray) -> int:
    """First node of the growing spacing, so that an even number of intervals follow."""
    h = np.diff(nodes)
    growing = np.flatnonzero(h > h[0] * (1 + 1e-9))
    k = int(growing[0]) if len(growing) else len(h)
    return k + (len(h) - k) % 2


@functools.lru_cache(maxsize=8)
def _operators(nodes_bytes: bytes, order: int, quadratic_tail: bool = True,
               layer: tuple | None = None) -> tuple:
    """Operators of the nodes; ``layer = (t (ell), base, poisson, scales)`` adds a layer."""
    nodes = np.frombuffer(nodes_bytes)
    # linear pressure only where the contact edge can sweep; the smooth far field
    # (growing spacing) of a fixed graded grid is quadratic
    k = fine_zone_end(nodes) if order == 1 and quadratic_tail else None
    G = influence_matrix(nodes, order=order, quadratic_from=k)
    s_tail, T, w_tail = tail_operator(nodes)
    weights = area_weights(nodes, order, k)
    if layer is None:
        return G, weights, s_tail, T, w_tail, None
    thickness, base, poisson, scales = layer
    op = LayerOperator.build(nodes, order, k, s_tail, w_tail / (2 * np.pi * s_tail), G, T,
                             thickness=thickness, base=base, poisson=poisson, scales=scales)
    G, T = op.operators(1.0)
    return G, weights, s_tail, T, w_tail, op


@dataclass(frozen=True)
class Model:
    """The case in nondimensional form, with its grid and operators."""

    case: Case
    z0: float  #: m
    ell: float  #: m, radial unit sqrt(R z0)
    pressure_unit: float  #: Pa
    compliance_unit: float  #: Pa (Lambda); c = Lambda / E
    time_unit: float  #: s
    r: np.ndarray  # nodes (in ell)
    G: np.ndarray  # influence matrix (in ell)
    weights: np.ndarray  # area weights (in ell^2)
    s_tail: np.ndarray  # tail quadrature radii (in ell)
    T_tail: np.ndarray  # tail operator
    w_tail: np.ndarray  # tail area weights 2 pi s ds (in ell^2)
    order: int = 2  # pressure interpolation order
    #: the operators G and T_tail are those of the nodes ``r / kernel_scale``:
    #: the kernel is homogeneous (``G(lambda r) = lambda G(r)``), so a scaled
    #: grid shares them and multiplies by ``kernel_scale`` (no rebuild)
    kernel_scale: float = 1.0
    #: fused ``[G, T_tail]`` (unscaled); computed when not given
    GT: np.ndarray | None = None
    #: edge-following grids: radius (ell) of the band-centre node (rho = 1)
    band_centre: float = 0.0
    #: a ``[sample]`` layer's operators of the reference nodes (None: the half
    #: space); its kernel is not homogeneous, so a stretched grid gets its own
    #: G and T_tail from it (:meth:`scaled`)
    layer: LayerOperator | None = None
    # derived in __post_init__ (declared, not given): the inner loop's fused arrays
    #: area weights of the nodes then the tail quadrature points (in ell^2)
    weights_all: np.ndarray = field(init=False, repr=False, compare=False)
    #: undeformed gap minus h0, ``r^2 / 2``, at the nodes then the tail points (in z0)
    undeformed_all: np.ndarray = field(init=False, repr=False, compare=False)
    #: far-field decay ``u(s) = u_N r_N / s`` of the deformation beyond the grid
    tail_decay: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # fused operators for the inner loop: nodes then tail quadrature points
        if self.GT is None:
            object.__setattr__(self, "GT", np.hstack((self.G, self.T_tail)))
        object.__setattr__(self, "weights_all", np.concatenate((self.weights, self.w_tail)))
        object.__setattr__(self, "undeformed_all",
                           self.profile(np.concatenate((self.r, self.s_tail))))
        object.__setattr__(self, "tail_decay", self.r[-1] / self.s_tail)

    @property
    def n(self) -> int:
        return len(self.r)

    @property
    def force_unit(self) -> float:
        """N per unit of nondimensional force."""
        return self.pressure_unit * self.ell**2

    def compliance(self, modulus: float) -> float:
        """Nondimensional compliance ``Lambda / E`` of a modulus E (Pa)."""
        return self.compliance_unit / modulus

    def geometry(self) -> np.ndarray:
        """Undeformed gap minus h0 at the nodes (in z0): :meth:`profile` of ``r``."""
        return self.profile(self.r)

    def profile(self, r: np.ndarray) -> np.ndarray:
        """The probe's undeformed gap minus h0 at radii ``r`` (ell), in z0.

        ``r^2 / 2`` for the sphere and paraboloid (docs/model.md §1), else
        ``f(r ell) / z0`` of :class:`vecontact.probe.Probe` (inf beyond a
        punch's rim: no pressure there).
        """
        probe = self.case.geometry.probe
        if probe.is_paraboloid:
            return 0.5 * r**2
        return probe.profile(r * self.ell) / self.z0

    @property
    def operator_family(self) -> object:
        """Shared by every stretch of one reference grid (their states interpolate node by node)."""
        return self.layer if self.layer is not None else self.GT

    def scaled(self, factor: float) -> Model:
        """The same grid stretched by ``factor`` (radii x factor), operators shared.

        A layer's operators depend on ``t / kernel_scale``: they are
        recomputed from the reference Bessel factors (on a moving grid from
        their low-rank factors, :mod:`halfspace.layer`).
        """
        scale = self.kernel_scale * factor
        G, T, GT = self.G, self.T_tail, self.GT
        if self.layer is not None:
            G, T = self.layer.operators(scale)
            GT = None
        return Model(
            case=self.case, z0=self.z0, ell=self.ell, pressure_unit=self.pressure_unit,
            compliance_unit=self.compliance_unit, time_unit=self.time_unit,
            r=self.r * factor, G=G, weights=self.weights * factor**2,
            s_tail=self.s_tail * factor, T_tail=T, w_tail=self.w_tail * factor**2,
            order=self.order, kernel_scale=scale, GT=GT,
            band_centre=self.band_centre * factor, layer=self.layer,
        )

    def settings(self) -> dict:
        dr = np.diff(self.r)
        return {
            "n_points": self.n,
            "dr_min_m": float(dr.min() * self.ell),
            "dr_max_m": float(dr.max() * self.ell),
            "r_max_m": float(self.r[-1] * self.ell),
            "pressure_order": self.order,
        }


def edge_zone_width(modulus: float, z0: float, work: float) -> float:
    """Width (m) of the adhesive zone at a contact edge of modulus E (Pa).

    Where the crack-tip opening ``sqrt(32 gamma x / (pi E*))`` (E* = E/2)
    reaches z0: ``x = (pi / 64) E z0^2 / gamma``. The radial grid must
    resolve it, or the contact edge sticks at grid nodes ("lattice
    trapping": spurious small jumps of the static curve).
    """
    return math.pi / 64 * modulus * z0**2 / work


def model_on(case: Case, nodes: np.ndarray, order: int, quadratic_tail: bool = True,
             scales: tuple[float, float] = (1.0, 1.0)) -> Model:
    """The nondimensional model of ``case`` on radial ``nodes`` (ell).

    ``scales``: the stretches (:meth:`Model.scaled`) a layer's operators
    must serve (the edge-following grid's range of a rung).
    """
    R, z0, A = case.radius, case.forces.z0, case.forces.hamaker
    ell = math.sqrt(R * z0)
    P = A / (6 * math.pi * z0**3)
    sample = case.sample
    layer = None
    if sample is not None and not sample.is_half_space:
        layer = (sample.thickness / ell, sample.base, sample.poisson, tuple(scales))
    G, weights, s_tail, T, w_tail, op = _operators(np.ascontiguousarray(nodes).tobytes(), order,
                                                   quadratic_tail, layer)
    taus = case.material.taus
    return Model(
        case=case, z0=z0, ell=ell, pressure_unit=P,
        compliance_unit=2 * P * ell / (math.pi * z0),
        time_unit=float(taus.min()) if len(taus) else 1.0,
        r=nodes, G=G, weights=weights, s_tail=s_tail, T_tail=T, w_tail=w_tail, order=order,
        layer=op,
    )

