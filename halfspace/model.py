r"""Nondimensional half-space model of one case: scales, grid, operators.

Unit system (all solvers in :mod:`halfspace` work in it):

- normal lengths (gap h, deformation u, drive h0) in ``z0``;
- radii in ``ell = sqrt(R z0)``, so that the undeformed gap is
  ``h0 + r^2/2``;
- pressure in ``P = A / (6 pi z0^3)``, so that ``p(h) = (h^-9 - h^-3)``;
- compliances in ``1 / Lambda`` with ``Lambda = 2 P ell / (pi z0)``, so
  that eq 2 reads ``u = -c q`` with ``c = Lambda / E`` and ``q = G p``;
- forces in ``P ell^2`` and time in the shortest creep time (or 1 s for
  an elastic body).

Nodal pressures are interpolated piecewise quadratically on node pairs
(``pressure_order = 2``, error O(dr^4) for smooth pressure) or linearly
(order 1, O(dr^2)); :func:`discretization` picks order and spacing.
The grid is uniform (published algorithm) or graded: uniform spacing
``dr`` up to ``r_fine`` (beyond the largest expected contact radius),
then geometrically growing spacing up to ``r_max`` where the undeformed
gap exceeds 200 z0. Pressure beyond ``r_max`` is integrated analytically
by the tail quadrature of :func:`halfspace.kernel.tail_operator`, with
the far-field decay ``u(s) = u(r_max) r_max / s`` of the deformation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from halfspace.kernel import area_weights, influence_matrix, tail_operator
from vecontact.case import Case
from vecontact.errors import CaseError

__all__ = [
    "Model",
    "build_grid",
    "build_model",
    "check_grid",
    "check_cost",
    "cost_estimate",
    "edge_grid_spec",
    "discretization",
    "edge_zone_width",
    "jkr_contact_radius",
    "profile_radii",
    "radial_grid",
    "uses_edge_grid",
]

#: undeformed gap (in z0) at the grid edge at the closest approach
EDGE_GAP = 200.0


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
def _operators(nodes_bytes: bytes, order: int, quadratic_tail: bool = True
               ) -> tuple[np.ndarray, ...]:
    nodes = np.frombuffer(nodes_bytes)
    # linear pressure only where the contact edge can sweep; the smooth far field
    # (growing spacing) of a fixed graded grid is quadratic
    k = fine_zone_end(nodes) if order == 1 and quadratic_tail else None
    G = influence_matrix(nodes, order=order, quadratic_from=k)
    s_tail, T, w_tail = tail_operator(nodes)
    return G, area_weights(nodes, order, k), s_tail, T, w_tail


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
                           0.5 * np.concatenate((self.r**2, self.s_tail**2)))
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
        """Undeformed gap minus h0 at the nodes: ``r^2 / 2`` (in z0)."""
        return 0.5 * self.r**2

    def scaled(self, factor: float) -> Model:
        """The same grid stretched by ``factor`` (radii x factor), operators shared."""
        return Model(
            case=self.case, z0=self.z0, ell=self.ell, pressure_unit=self.pressure_unit,
            compliance_unit=self.compliance_unit, time_unit=self.time_unit,
            r=self.r * factor, G=self.G, weights=self.weights * factor**2,
            s_tail=self.s_tail * factor, T_tail=self.T_tail, w_tail=self.w_tail * factor**2,
            order=self.order, kernel_scale=self.kernel_scale * factor, GT=self.GT,
            band_centre=self.band_centre * factor,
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


def _default_extent(case: Case) -> tuple[float, float]:
    """Fine-zone and grid extents (m) for the drive's closest approach."""
    R, z0 = case.radius, case.forces.z0
    ell = math.sqrt(R * z0)
    h0_min = case.drive.h0_min
    a_max = jkr_contact_radius(max(0.0, -h0_min), R, case.work_of_adhesion, case.material.E_inf)
    r_fine = max(1.3 * a_max + 3 * ell, 5 * ell)
    r_max = math.sqrt(2 * R * (EDGE_GAP * z0 + max(0.0, -h0_min)))
    return r_fine, max(r_max, 1.2 * r_fine)


def edge_zone_width(modulus: float, z0: float, work: float) -> float:
    """Width (m) of the adhesive zone at a contact edge of modulus E (Pa).

    Where the crack-tip opening ``sqrt(32 gamma x / (pi E*))`` (E* = E/2)
    reaches z0: ``x = (pi / 64) E z0^2 / gamma``. The radial grid must
    resolve it, or the contact edge sticks at grid nodes ("lattice
    trapping": spurious small jumps of the static curve).
    """
    return math.pi / 64 * modulus * z0**2 / work


#: dimensionless drive speed ``speed * tau_max / x_edge(E_inf)`` above which
#: the contact edge moves too fast to relax (so it is resolved like E_0)
FAST_EDGE = 0.5


def discretization(case: Case) -> tuple[int, float]:
    """Pressure order and finest spacing dr (m) for the case (auto rules).

    Fast drives (the edge cannot relax; judged on the slowest segment, a
    hold counting as speed 0): quadratic pressure with ``dr =
    min(sqrt(R z0)/12, 0.4 x_edge(E_0))``. Slow, static or elastic
    (relaxed edge, which quadratic interpolation of the steep edge
    pressure traps at nodes): linear pressure with ``dr = min(sqrt(R
    z0)/25, 1.8 x_edge(E_inf))``. Measured on docs/model.md §8 case 3 (pull-off vs
    a 4x finer grid): 0.07 % at 1 um/s, 0.02 % static, 0.24 % at 0.1 um/s.
    """
    num, mat = case.numerics, case.material
    z0, gamma = case.forces.z0, case.work_of_adhesion
    ell = math.sqrt(case.radius * z0)
    x_relaxed = edge_zone_width(mat.E_inf, z0, gamma)
    speed = 0.0  # the slowest motion of the drive; a hold longer than tau/10 is speed 0
    tau = float(mat.taus.max()) if len(mat.taus) else 0.0
    if not (case.drive.is_static or mat.is_elastic):
        tk, hk = case.drive.knots()
        dt, dh = np.diff(tk), np.abs(np.diff(hk))
        long_hold = (dh == 0) & (dt >= 0.1 * tau)
        speed = 0.0 if long_hold.any() else float(np.min((dh / dt)[dh > 0]))
    fast = speed * tau >= FAST_EDGE * x_relaxed
    if num.grid == "uniform":
        order = num.pressure_order or 1
        return order, num.dr if num.dr is not None else 6e-9
    order = num.pressure_order or (2 if fast else 1)
    if num.dr is not None:
        return order, num.dr
    if fast:
        return order, min(ell / 12, 0.4 * edge_zone_width(mat.E_0, z0, gamma))
    return order, min(ell / 25, 1.8 * x_relaxed)


#: bytes per matrix entry times the dense N x N arrays a run holds at once
#: (G, [G T], Jacobian, its LU, the bordered continuation matrix and its LU)
_BYTES_PER_ENTRY = 8 * 6
#: a fixed grid whose dense arrays would exceed this is refused (bytes)
MEMORY_LIMIT = 4e9
#: sustained dense LU rate on one core of a small machine (flop/s), for the estimate
LU_RATE = 2e9
#: factorizations of a typical run (case 3 loop: ~170; static paths more)
TYPICAL_FACTORIZATIONS = 500
#: a fixed grid whose estimated run time exceeds this is refused (s)
TIME_LIMIT = 3600.0
#: the automatic graded grid switches to the edge-following grid above this size
EDGE_SWITCH = 600


def cost_estimate(n: int) -> tuple[float, float]:
    """Memory (bytes) and time (s) of a run on a dense grid of ``n`` nodes.

    Dense arrays: ``_BYTES_PER_ENTRY n^2``; time: ``TYPICAL_FACTORIZATIONS``
    LU factorizations of ``2 n^3 / 3`` flop at ``LU_RATE``.
    """
    return _BYTES_PER_ENTRY * n * n, TYPICAL_FACTORIZATIONS * (2 * n**3 / 3) / LU_RATE


def check_cost(n: int, key: str) -> None:
    """Refuse, before any work, a grid out of reach in memory or time."""
    memory, seconds = cost_estimate(n)
    if memory > MEMORY_LIMIT or seconds > TIME_LIMIT:
        raise CaseError(key, f"gives {n} grid points: about {memory / 1e9:.1f} GB of dense "
                        f"operators and {seconds / 3600:.1f} h of LU factorizations (limits "
                        f"{MEMORY_LIMIT / 1e9:g} GB, {TIME_LIMIT / 3600:g} h); increase it, or "
                        "use numerics.grid = 'edge' (a grid that follows the contact edge)")


def _model_on(case: Case, nodes: np.ndarray, order: int, quadratic_tail: bool = True) -> Model:
    """The nondimensional model of ``case`` on radial ``nodes`` (ell)."""
    R, z0, A = case.radius, case.forces.z0, case.forces.hamaker
    ell = math.sqrt(R * z0)
    P = A / (6 * math.pi * z0**3)
    G, weights, s_tail, T, w_tail = _operators(np.ascontiguousarray(nodes).tobytes(), order,
                                               quadratic_tail)
    taus = case.material.taus
    return Model(
        case=case, z0=z0, ell=ell, pressure_unit=P,
        compliance_unit=2 * P * ell / (math.pi * z0),
        time_unit=float(taus.min()) if len(taus) else 1.0,
        r=nodes, G=G, weights=weights, s_tail=s_tail, T_tail=T, w_tail=w_tail, order=order,
    )


def build_model(case: Case) -> Model:
    """Nondimensionalize ``case`` and build its fixed grid and operators."""
    nodes, order = _fixed_nodes(case)
    return _model_on(case, nodes, order)


def _fixed_nodes(case: Case) -> tuple[np.ndarray, int]:
    """Nodes (ell) and pressure order of the uniform or graded grid."""
    num = case.numerics
    R, z0 = case.radius, case.forces.z0
    ell = math.sqrt(R * z0)
    order, dr = discretization(case)
    uniform = num.grid == "uniform"
    if uniform:
        n_points = num.n_points if num.n_points is not None else 300
        if order == 2 and n_points % 2 == 0:
            n_points += 1  # quadratic elements need an odd node count
    else:  # n_points with a graded grid is refused by Numerics
        r_fine_auto, r_max_auto = _default_extent(case)
        r_fine = num.r_fine if num.r_fine is not None else r_fine_auto
        r_max = num.r_max if num.r_max is not None else max(r_max_auto, r_fine)
        n_points = None
    if dr > 0.5 * ell:
        raise CaseError(
            "numerics.dr", f"must resolve the interaction zone: <= {0.5 * ell:.3g} m "
            f"(half of sqrt(R z0)); got {dr:.3g} m",
        )
    if uniform:
        nodes = radial_grid(dr=dr / ell, r_fine=0, r_max=0, growth=1, uniform=True,
                            n_points=n_points)
    else:
        n_est = int(r_fine / dr)  # the fine zone dominates: refuse before building it
        check_cost(n_est, "numerics.dr")
        nodes = radial_grid(dr=dr / ell, r_fine=r_fine / ell, r_max=r_max / ell,
                            growth=num.growth)
    check_cost(len(nodes), "numerics.n_points" if uniform else "numerics.dr")
    return nodes, order


def check_grid(case: Case) -> None:
    """Refuse, at load time, a grid that the solver would refuse (CaseError).

    Runs the solver's own choice of grid for the case's method (the
    proxy drive of a constrained case, the published grid of picard, no
    grid for cda, whose grid is fixed) up to the nodes, without the
    operators: cheap enough for every case that is loaded.
    """
    num = case.numerics
    if case.is_constrained:
        if num.method != "newton":
            raise CaseError("numerics.method", f"{num.method!r} drives h0 only; a "
                            "[cantilever] or a load drive needs 'newton'")
        from halfspace.constraint import grid_case

        _fixed_nodes(grid_case(case))
    elif num.method == "picard":
        from halfspace.picard import picard_case

        _fixed_nodes(picard_case(case))
    elif num.method == "newton":
        if uses_edge_grid(case):
            edge_grid_spec(case)
        else:
            _fixed_nodes(case)


def uses_edge_grid(case: Case) -> bool:
    """Whether the case runs on the edge-following grid.

    Explicitly (``grid = "edge"``), or automatically when the default
    graded grid (no ``dr``, ``r_fine``) would exceed ``EDGE_SWITCH`` nodes:
    its fine zone must resolve ``x_edge`` wherever the edge can go.
    """
    num = case.numerics
    if num.grid == "edge":
        return True
    if (num.grid != "graded" or num.dr is not None or num.r_fine is not None
            or num.pressure_order == 2 or num.method != "newton"):
        return False
    _, dr = discretization(case)
    r_fine, _ = _default_extent(case)
    return r_fine / dr > EDGE_SWITCH


def edge_grid_spec(case: Case):
    """The :class:`~halfspace.edge_grid.EdgeGridSpec` of a case (ell units).

    Finest spacing ``x_edge(E_inf) / 4`` (or ``numerics.dr``), at most
    ``sqrt(R z0) / 25``; extent: where the undeformed gap exceeds 200 z0,
    and at least 3 JKR contact radii at the deepest h0 (or ``r_max``).
    """
    from halfspace.edge_grid import EdgeGridSpec

    num = case.numerics
    z0 = case.forces.z0
    ell = math.sqrt(case.radius * z0)
    fine = num.dr if num.dr is not None else min(
        edge_zone_width(case.material.E_inf, z0, case.work_of_adhesion) / 4, ell / 25)
    if fine > 0.5 * ell:
        raise CaseError("numerics.dr", f"must resolve the interaction zone: <= {0.5 * ell:.3g} m "
                        f"(half of sqrt(R z0)); got {fine:.3g} m")
    a_max = jkr_contact_radius(max(0.0, -case.drive.h0_min), case.radius,
                               case.work_of_adhesion, case.material.E_inf)
    _, r_max_auto = _default_extent(case)
    extent = num.r_max if num.r_max is not None else max(r_max_auto, 3 * a_max)
    spec = EdgeGridSpec(fine=fine / ell, growth=max(num.growth, 1.02), extent=extent / ell,
                        pre_scale=PRE_SCALE)
    if not case.drive.is_static:
        return spec
    x_edge = edge_zone_width(case.material.E_inf, z0, case.work_of_adhesion) / ell
    g = spec.growth - 1
    return replace(spec, inner_width=STATIC_INNER_WIDTH * x_edge,
                   outer_width=STATIC_OUTER_WIDTH * x_edge, inner_slope=STATIC_INNER_SLOPE * g,
                   outer_slope=STATIC_OUTER_SLOPE * g, crack_zone=STATIC_CRACK_ZONE)


#: Static curves resolve the crack-tip field of a JKR-like edge more finely than
#: the time stepper (whose cost per step is the dense LU, and whose accuracy is
#: set by its steps): the pull-off error of the default 24-node band with slope
#: growth - 1 on both sides was 6e-4 at mu = 270 (docs/halfspace.md), almost all
#: of it from the opening outside the edge, where the gap grows like sqrt(d) and
#: the attraction p(h(r)) decays slowly and steeply curved (d^-1.5); refining
#: the interior or the far field changed it by < 2e-6. Widths in x_edge(E)
#: (fixed lengths: refining numerics.dr keeps them, where a band of 24 nodes
#: narrowed and set the old 1e-4 floor of the refinement studies), slopes
#: relative to growth - 1. With these, 820-1060 nodes at mu = 59-300 and the
#: pull-off within 9e-6 of its Richardson limit (bench/bench_tabor.py).
STATIC_INNER_WIDTH = 6.0
STATIC_OUTER_WIDTH = 48.0
STATIC_INNER_SLOPE = 0.5
STATIC_OUTER_SLOPE = 0.25
#: contact radii from the edge over which the outer slope applies
STATIC_CRACK_ZONE = 0.03
#: the static curve resolves the crack tip on rungs (reference contact radii)
#: from this fraction of the JKR pull-off radius: smaller contacts lie on the
#: unstable branch below the jump out (JKR fixed grips: 0.48 of it), which only
#: carries the trace there, and on them the fine grading would cost one
#: operator build per rung (a factor 3 in radius) down to a few x_edge
STATIC_SPEC_FROM = 0.2


def profile_radii(case: Case) -> np.ndarray:
    """Output radii (ell) for profiles of states on different grids.

    Uniform at ``min(sqrt(R z0)/5, a_max/200)`` up to 1.5 JKR radii at the
    deepest h0 (at least 5 sqrt(R z0)), then graded by 1.1 to the extent.
    """
    spec = edge_grid_spec(case)
    ell = math.sqrt(case.radius * case.forces.z0)
    a_max = jkr_contact_radius(max(0.0, -case.drive.h0_min), case.radius,
                               case.work_of_adhesion, case.material.E_inf) / ell
    return radial_grid(dr=min(0.2, a_max / 200), r_fine=max(1.5 * a_max, 5.0),
                       r_max=spec.extent, growth=1.1)


#: scale (ell) of the edge-following grid before contact: the neck, a few sqrt(R z0)
PRE_SCALE = 3.0


def build_grid(case: Case):
    """The grid of a case: a FixedGrid (uniform, graded) or a MovingGrid (edge)."""
    from halfspace.edge_grid import FixedGrid, MovingGrid

    if not uses_edge_grid(case):
        return FixedGrid(build_model(case))
    spec = edge_grid_spec(case)
    build = functools.partial(_model_on, case, order=1, quadratic_tail=False)
    if case.drive.is_static:
        ell = math.sqrt(case.radius * case.forces.z0)
        # the approach up to the first touch (stepped and arclength states) needs
        # no crack-tip resolution: the plain band, as the time stepper has it
        search = replace(spec, inner_width=None, outer_width=None, inner_slope=None,
                         outer_slope=None, crack_zone=math.inf)
        E, w, R = case.material.E_inf, case.work_of_adhesion, case.radius
        a_pull = (9 * math.pi * w * R**2 / (4 * E)) ** (1 / 3) / ell  # JKR pull-off radius
        return MovingGrid(spec, build, search_spec=search, spec_from=STATIC_SPEC_FROM * a_pull)
    return MovingGrid(spec, build)
