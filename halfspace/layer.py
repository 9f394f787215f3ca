r"""The surface Green's function of an elastic layer on a rigid base (docs/model.md §3).

A layer of thickness ``t`` on a rigid base, bonded (``u = 0`` at the base)
or frictionless (``u_z = 0``, free to slide), loaded by a normal surface
pressure without shear. In the Hankel transform
``p~(k) = int_0^inf p(s) J0(k s) s ds`` the surface displacement is that
of the half space times the layer's transfer function (Burmister 1945;
Chen and Engel 1972):

.. math::

    u_z(k) = \frac{2}{E^*}\,L(k t)\,\frac{\tilde p(k)}{k},\qquad
    L_\mathrm{bonded}(x) = \frac{2\kappa\sinh 2x - 4x}
                                {2\kappa\cosh 2x + 1 + \kappa^2 + 4x^2},\qquad
    L_\mathrm{frictionless}(x) = \frac{\cosh 2x - 1}{\sinh 2x + 2x}

with ``kappa = 3 - 4 nu``; ``L -> 1`` as ``kt -> inf`` (the half space)
and, for a thin layer, ``L ~ x (1 - 2 nu) / (2 (1 - nu)^2)`` (bonded: the
oedometric stiffness ``p t (1+nu)(1-2nu) / (E_s (1-nu))``), ``2 x^3 / 3``
(bonded, incompressible: the lubrication limit ``u = -(t^3/E_s)
Lap p``), ``x / 2`` (frictionless, any nu). The frictionless ``L`` does not
depend on nu once the contact modulus ``E* = E_s / (1 - nu^2)`` is
factored out. (Derived from Navier's equations for one Fourier mode,
which in axisymmetry is the Hankel mode; checked symbolically.)

The kernel of docs/model.md eq 2, ``q(r) = int p(s) g(r, s) ds`` with
``g = 2 pi s int_0^inf J0(k r) J0(k s) dk`` for the half space, becomes
``g + dg`` for the layer with the correction

.. math:: dg(r, s) = 2\pi s \int_0^\infty (L(k t) - 1)\, J_0(k r) J_0(k s)\, dk.

``L - 1`` is bounded (-1 at k = 0) and decays like ``x^2 e^{-2x}``, so
``dg`` is smooth and integrates well numerically, while the singular
half-space part keeps its analytic product integration
(:mod:`halfspace.kernel`). With the nodal basis ``phi_j``,
``dG = 2 pi J diag(w (L - 1)) P`` with ``J_ik = J0(k r_i)`` and the
basis transforms ``P_kj = int phi_j(s) J0(k s) s ds`` (Gauss on every
interval); the k integral is Gauss-Legendre on panels short against the
oscillation of ``J0(k r) J0(k s)``, up to ``kt = K_MAX``: for the node
columns the phases reach ``2 k r_max``, for the near tail's columns
``k (r_max + s)``, several times more, so each has its own panels.

Tail pressure beyond the grid: the layer's response to a ring load
decays exponentially beyond a few ``t`` (``L(x)/x`` is analytic and even
in x), so tail points farther than ``FAR t`` beyond the last node carry
the correction ``-g`` (no layer response at all); nearer ones are
integrated like the nodes.

Scaling: ``G(lambda r; t) = lambda G(r; t / lambda)``. Written in
``kappa = k lambda`` the Bessel factors of a reference grid do not
depend on ``lambda``; only the diagonal ``L(kappa t / lambda) - 1`` does,
so a stretched grid (:meth:`halfspace.model.Model.scaled`) costs one
product, not a new quadrature.

Stretches: that product would be paid at every step of a moving grid.
The weighted Bessel factors have low numerical rank (the band's fine
nodes are close on the scale ``1/k``): ``J W^1/2 ~ A_l A_r`` and ``W^1/2 P
~ B_l B_r``, ranks ~50-55 of ~400 (``W = diag(2 pi w)``; for each block
of columns). Then
``dG = A_l (A_r diag(L - 1) B_l) B_r`` is exact in the stretch (no
interpolation in ``lambda``) and costs ``r_A K r_B`` plus two small
products, ~8x less. The factors come from a randomized range finder
(fixed seed, range grown until the residual is at rounding level), truncated
so that, with ``|L - 1| <= 1``, the bound ``e_A |B| + |A| e_B + e_A e_B``
on the spectral norm of the error holds for every stretch and is at most
``FACTOR_TOLERANCE / 2 |G|_2`` for each block (``e`` the measured
residuals, ``|G|_2`` a power-iteration lower bound); where it cannot be
met the exact product is kept. A fixed grid (one stretch) keeps the exact product.

Viscoelasticity: the layer kernel is taken to scale with the creep
compliance exactly as the half space does, i.e. the Poisson ratio is
constant in time (E_s(t) and the shear modulus relax in proportion).
Then ``L`` depends on nu only and the correspondence principle maps the
elastic layer onto the viscoelastic one exactly, as for the FEM's
``relaxation = "proportional"``.

Units: radii and ``t`` in the unit of the nodes (the solvers: ell); the
matrices have that unit, like :func:`halfspace.kernel.influence_matrix`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre
from scipy.sparse import csr_matrix
from scipy.special import j0

from halfspace.kernel import element_basis

__all__ = ["FACTOR_TOLERANCE", "FAR", "K_MAX", "LayerOperator", "transfer_minus_one"]

#: upper end of the k integral in k t: |L - 1| < 1e-20 beyond (x^2 e^{-2x} / kappa)
K_MAX = 28.0
#: tail points beyond the last node by more than FAR t feel no layer response
#: (the ring-load response decays at least like exp(-2 d / t): e^-60 here)
FAR = 30.0
#: Gauss points per k panel, and the panel width against the fastest phase
#: (rad of k (r + s)); measured: 6 to 14 give the same operator to 1e-15
N_K_GAUSS = 16
PANEL_PHASE = 12.0
#: Gauss points per piece of a grid interval for the basis transforms, and the
#: largest phase k_max h of a piece (wide far-field intervals are cut)
N_S_GAUSS = 6
PIECE_PHASE = 3.0
#: quadrature points per block of the Bessel evaluation
CHUNK = 2048
#: bound on the factored correction's error, relative to the half-space
#: ``|G|_2``, at every stretch (0: the exact product)
FACTOR_TOLERANCE = 1e-10
#: first width of the randomized range finder (doubled until the residual is
#: below RANGE_FLOOR of the largest singular value), its seed, and the power
#: iterations of the ``|G|_2`` estimate
RANGE_START = 96
RANGE_FLOOR = 1e-13
RANGE_SEED = 0
NORM_ITERATIONS = 8


def transfer_minus_one(x: np.ndarray, base: str, poisson: float) -> np.ndarray:
    """``L(x) - 1`` of the module docstring, x = k t >= 0, without overflow or cancellation."""
    x = np.asarray(x, dtype=float)
    e2 = np.exp(-2.0 * x)
    if base == "bonded":
        kappa = 3.0 - 4.0 * poisson
        poly = 1.0 + kappa**2 + 4.0 * x + 4.0 * x * x
        return -(2.0 * kappa * e2 * e2 + poly * e2) / (kappa * (1.0 + e2 * e2)
                                                        + (1.0 + kappa**2 + 4.0 * x * x) * e2)
    if base == "frictionless":
        num = 2.0 * e2 * (np.expm1(-2.0 * x) - 2.0 * x)
        den = -np.expm1(-4.0 * x) + 4.0 * x * e2
        small = x < 1e-8
        return np.where(small, -1.0, num / np.where(small, 1.0, den))
    raise ValueError(f"unknown base {base!r}")


def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _basis_points(nodes: np.ndarray, order: int, quadratic_from: int | None,
                  k_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature points s, weights ``phi_b(s) s ds`` (pts, 3) and node indices (pts, 3).

    Gauss on pieces of every interval short enough that ``J0(k s)`` is a
    low polynomial on them up to ``k_max``.
    """
    index, coef = element_basis(nodes, order, quadratic_from)
    tg, wg = _gauss(N_S_GAUSS)
    h = np.diff(nodes)
    pieces = np.maximum(1, np.ceil(k_max * h / PIECE_PHASE).astype(int))
    interval = np.repeat(np.arange(len(h)), pieces)
    start = np.concatenate(([0], np.cumsum(pieces)[:-1]))
    j = np.arange(len(interval)) - np.repeat(start, pieces)
    m = pieces[interval]
    tau = ((j[:, None] + tg[None, :]) / m[:, None]).ravel()  # (pts,)
    interval = np.repeat(interval, N_S_GAUSS)
    ds = (h[interval] / np.repeat(m, N_S_GAUSS)) * np.tile(wg, len(j))
    s = nodes[interval] + h[interval] * tau
    basis = np.einsum("pbk,pk->pb", coef[interval], tau[:, None] ** np.arange(3)[None, :])
    return s, basis * (s * ds)[:, None], index[interval]


def _k_rule(k_max: float, phase: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, k_max], panels of phase <= PANEL_PHASE."""
    n_panels = max(4, int(math.ceil(k_max * phase / PANEL_PHASE)))
    t, w = _gauss(N_K_GAUSS)
    width = k_max / n_panels
    k = (np.arange(n_panels)[:, None] + t[None, :]) * width
    return k.ravel(), np.broadcast_to(w * width, k.shape).ravel()


def _range(A: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray, float]:
    """``A = U diag(S) Vt + E``: orthonormal U, Vt, and ``|E|_F`` (a bound on ``|E|_2``).

    Randomized range finder (Halko, Martinsson and Tropp 2011): the range
    of ``A`` times a Gaussian block, widened until the measured residual
    is at rounding level, then the SVD of the small projection.
    """
    width = min(RANGE_START, *A.shape)
    while True:
        Q = np.linalg.qr(A @ rng.standard_normal((A.shape[1], width)))[0]
        Z = Q.T @ A
        residual = float(np.linalg.norm(A - Q @ Z))
        U, S, Vt = np.linalg.svd(Z, full_matrices=False)
        if residual <= RANGE_FLOOR * S[0] or width == min(A.shape):
            return Q @ U, S, Vt, residual
        width = min(2 * width, *A.shape)


def _truncation(S: np.ndarray, residual: float, budget: float) -> tuple[int, float]:
    """Smallest rank whose error ``residual + S[rank]`` is within ``budget`` (else all)."""
    errors = residual + np.append(S[1:], 0.0)  # error of keeping 1, 2, ... values
    rank = int(np.argmax(errors <= budget)) + 1 if errors[-1] <= budget else len(S)
    return rank, float(errors[rank - 1])


def _spectral_norm_floor(G: np.ndarray) -> float:
    """A lower bound on ``|G|_2`` (power iteration on ``G^T G`` from the ones vector)."""
    x = np.ones(G.shape[1])
    for _ in range(NORM_ITERATIONS):
        x = G.T @ (G @ x)
        x /= np.linalg.norm(x)
    return float(np.linalg.norm(G @ x))


def _factors(J: np.ndarray, P: np.ndarray, dw: np.ndarray, G: np.ndarray,
             tolerance: float) -> tuple[tuple | None, float]:
    """Low-rank factors of ``J W^1/2`` and ``W^1/2 P`` (module docstring) and the error bound.

    Returns ``((A_l, A_r, B_l, B_r), bound)`` with ``bound`` the spectral
    norm bound on the correction's error relative to ``|G|_2``, or
    ``(None, bound)`` when the tolerance cannot be met.
    """
    rng = np.random.default_rng(RANGE_SEED)
    root = np.sqrt(dw)
    UA, SA, VA, resA = _range(J * root[None, :], rng)
    UB, SB, VB, resB = _range(P * root[:, None], rng)
    norm_G = _spectral_norm_floor(G)
    norm_A, norm_B = SA[0] + resA, SB[0] + resB  # |A|_2 <= |A_r|_2 + |E|_2
    budget = 0.5 * tolerance * norm_G
    rA, eA = _truncation(SA, resA, budget / norm_B)
    rB, eB = _truncation(SB, resB, budget / norm_A)
    bound = (eA * norm_B + norm_A * eB + eA * eB) / norm_G
    if not bound <= tolerance:
        return None, bound
    return (UA[:, :rA] * SA[:rA], VA[:rA], UB[:, :rB], SB[:rB, None] * VB[:rB]), bound


@dataclass(frozen=True)
class _Block:
    """One block of columns of the correction: ``J diag(dw (L - 1)) P`` on its own k rule."""

    k: np.ndarray  #: k rule (reference units, ascending)
    dw: np.ndarray  #: its weights, times 2 pi
    J: np.ndarray  #: J0(k r_i), (n, K)
    P: np.ndarray  #: transforms of the block's columns, (K, m)
    #: low-rank factors ``(A_l, A_r, B_l, B_r)`` of ``J W^1/2`` and ``W^1/2 P``
    #: (module docstring; None: the exact product at every stretch)
    factors: tuple | None = None
    bound: float = 0.0  #: bound on the factored block's error over ``|G|_2``

    @classmethod
    def of(cls, k: np.ndarray, w: np.ndarray, nodes: np.ndarray, P: np.ndarray, G: np.ndarray,
           tolerance: float) -> _Block:
        """The block, with factors when ``tolerance > 0`` and they meet it."""
        dw, J = 2.0 * math.pi * w, j0(k[None, :] * nodes[:, None])
        factors, bound = _factors(J, P, dw, G, tolerance) if tolerance > 0 else (None, 0.0)
        return cls(k=k, dw=dw, J=J, P=P, factors=factors,
                   bound=bound if factors is not None else 0.0)

    def correction(self, t: float, base: str, poisson: float, exact: bool) -> np.ndarray:
        """The block of the correction for the layer thickness ``t`` (reference units)."""
        x = self.k * t
        minus_one = transfer_minus_one(x, base, poisson)
        if self.factors is None or exact:
            return (self.J * (self.dw * minus_one)[None, :]) @ self.P
        A_l, A_r, B_l, B_r = self.factors
        # k beyond K_MAX / t (|L - 1| < 1e-20) contributes nothing
        m = int(np.searchsorted(x, K_MAX, side="right"))
        return A_l @ (((A_r[:, :m] * minus_one[None, :m]) @ B_l[:m]) @ B_r)


@dataclass(frozen=True)
class LayerOperator:
    """The layer correction of one reference grid, for any stretch of it.

    Built from the reference nodes, their pressure basis (order,
    ``quadratic_from`` as :func:`halfspace.kernel.influence_matrix`), the
    tail points and weights (:func:`halfspace.kernel.tail_operator`), and
    the half-space operators ``G``, ``T`` on them. :meth:`operators` gives
    the layer's ``G``, ``T`` for the grid stretched by ``scale`` (in the
    reference units, to be multiplied by ``scale`` as the half-space ones
    are), for stretches within ``scales`` (the k rule and the far tail are
    sized for them). The node columns and the near-tail columns have each
    their k rule: the phases ``k (r + s)`` of the nodes reach ``2 k r_max``,
    those of the near tail ``k (r_max + s)``, several times more.
    """

    thickness: float  #: t, in the unit of the reference nodes
    base: str
    poisson: float
    G: np.ndarray  #: half-space operators of the reference nodes
    T: np.ndarray
    nodes_block: _Block  #: the correction of G
    tail_block: _Block | None  #: of the near tail's columns of T (None: no near tail)
    far: np.ndarray  #: tail points with no layer response (bool, n_tail)
    scales: tuple[float, float] = (1.0, 1.0)  #: stretches covered

    @property
    def factor_bound(self) -> float:
        """Bound on the factored correction's spectral-norm error over ``|G|_2`` (0: exact)."""
        return sum(b.bound for b in (self.nodes_block, self.tail_block) if b is not None)

    @classmethod
    def build(cls, nodes: np.ndarray, order: int, quadratic_from: int | None,
              s_tail: np.ndarray, ds_tail: np.ndarray, G: np.ndarray, T: np.ndarray, *,
              thickness: float, base: str, poisson: float,
              scales: tuple[float, float] = (1.0, 1.0)) -> LayerOperator:
        """The operator of the reference grid (module docstring).

        ``ds_tail`` are the tail quadrature's ``ds`` (without ``2 pi s``);
        ``scales``: the smallest and largest stretch the grid will be used
        at (the thinnest relative layer ``t / scale`` sets the k range, the
        thickest the far tail). A moving grid (``scales`` a range) gets
        low-rank factors, each block within half of ``FACTOR_TOLERANCE``.
        """
        r_max = nodes[-1]
        far = s_tail > r_max + FAR * thickness / scales[0]
        near_s = s_tail[~far]
        k_max = K_MAX * scales[1] / thickness
        tolerance = 0.5 * FACTOR_TOLERANCE if scales[0] < scales[1] else 0.0
        k, w = _k_rule(k_max, 2.0 * r_max)
        s, local, index = _basis_points(nodes, order, quadratic_from, float(k[-1]))
        n = len(nodes)
        # the basis as a sparse (points, nodes) matrix: P = J0(k s) @ basis
        basis = csr_matrix((local.ravel(), (np.repeat(np.arange(len(s)), 3), index.ravel())),
                           shape=(len(s), n))
        P = np.zeros((len(k), n))
        for i0 in range(0, len(s), CHUNK):  # chunks bound the (K, chunk) Bessel block
            sl = slice(i0, i0 + CHUNK)
            P += (basis[sl].T @ j0(k[:, None] * s[None, sl]).T).T
        nodes_block = _Block.of(k, w, nodes, P, G, tolerance)
        tail_block = None
        if len(near_s):
            k, w = _k_rule(k_max, r_max + max(r_max, float(near_s.max())))
            P = j0(k[:, None] * near_s[None, :]) * (near_s * ds_tail[~far])[None, :]
            tail_block = _Block.of(k, w, nodes, P, G, tolerance)
        return cls(thickness=thickness, base=base, poisson=poisson, G=G, T=T,
                   nodes_block=nodes_block, tail_block=tail_block, far=far, scales=scales)

    def operators(self, scale: float = 1.0, exact: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The layer's ``(G, T)`` on the reference grid stretched by ``scale``.

        In the reference units (unscaled), like the half-space ``G``, ``T``:
        ``G_layer(scale r; t) = scale G(r; t / scale)``. From the low-rank
        factors where built (error within ``factor_bound |G|_2``), else, or
        with ``exact``, the full products.
        """
        lo, hi = self.scales
        if not lo * (1 - 1e-12) <= scale <= hi * (1 + 1e-12):
            raise ValueError(f"stretch {scale:g} outside the layer operator's [{lo:g}, {hi:g}]")
        t = self.thickness / scale
        G = self.G + self.nodes_block.correction(t, self.base, self.poisson, exact)
        T = self.T.copy()
        if self.tail_block is not None:
            T[:, ~self.far] += self.tail_block.correction(t, self.base, self.poisson, exact)
        T[:, self.far] = 0.0  # far tail: the correction is -g, no response left
        return G, T
