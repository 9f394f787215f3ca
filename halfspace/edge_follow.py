"""How the time stepper follows the contact edge (model units).

On the edge-following grid (:mod:`halfspace.edge_grid`) every step in
contact puts the band centre at the edge it predicts from the last
steps, compares states in a frame that moves with the measured edge,
and redoes a step whose edge left the band; a jump into contact spreads
the contact by the contact-radius trace with the edge pinned
(:mod:`halfspace.edge_path`), and a drive that starts in contact starts
from the relaxed JKR-like contact. :class:`EdgeFollower` holds these
rules and the edges of the last steps; on a fixed grid it keeps every
state on its grid.
"""

from __future__ import annotations

import math

import numpy as np

from halfspace.edge_grid import (
    DRIFT,
    EDGE_HISTORY,
    FixedGrid,
    MovingGrid,
    contact_edge,
    jkr_like_guess,
    predict_edge,
)
from halfspace.edge_path import PinnedLU, land_pinned, pinned_at_h0, trace_in_radius
from halfspace.equilibrium import Evaluation, StepProblem, newton
from halfspace.model import Model, jkr_contact_radius
from halfspace.transfer import transfer
from vecontact.errors import NewtonFailure

__all__ = ["MAX_BAND_MISSES", "EdgeFollower"]

#: retries of one step on a grid re-centred at the new edge, before it is
#: taken wherever the edge is
MAX_BAND_MISSES = 3


class EdgeFollower:
    """The grid of each step, its frame, and the edge's recent history.

    ``recent``: (t, contact radius) of the last accepted steps since a
    restart; ``hint``: (t, edge) of a step redone after its edge left
    the band; ``misses``: how often the current step was redone.
    """

    def __init__(self, grid: FixedGrid | MovingGrid, *, newton_tol: float, max_iter: int) -> None:
        self.grid, self.newton_tol, self.max_iter = grid, newton_tol, max_iter
        self.reset()

    @property
    def moving(self) -> bool:
        return self.grid.kind == "edge"

    def reset(self) -> None:
        """Forget the edges of earlier steps (a new run)."""
        self.recent: list[tuple[float, float]] = []
        self.hint: list[tuple[float, float]] = []
        self.misses = 0
        #: the pinned solves' factorization, reused from step to step
        self.pinned_lu = PinnedLU()

    def frame_width(self, model: Model) -> float:
        """Width (ell) over which the step's frame follows the edge outward.

        The band centre (the contact radius): the crack-like opening outside
        the edge varies on the scale of the contact, ``u ~ sqrt(r - a)``
        out to ``r - a ~ a``, so the frame translates with the edge that far
        (``w = a / r``, the mirror of the interior's ``r / a``); a frame that
        returns to the lab within the fine band (24 fine spacings) sees that
        opening sweep past and holds the step at ~ the edge-zone width per
        step at mu ~ 59 (measured: 3513 steps instead of 883 on the
        approach of case 3 at E_inf = 1e7).
        """
        if not self.moving:
            return 1.0
        return model.band_centre

    def model_for_step(self, state_ev: Evaluation, t_new: float) -> Model:
        """The grid of the next step: the moving grid follows the predicted edge.

        In contact the band centre is put at the edge extrapolated in time
        from the last steps (:func:`halfspace.edge_grid.predict_edge`; so
        the edge stays at the same rho from step to step and the fields
        vary smoothly there); before contact the neck rule of
        :meth:`MovingGrid.model_for`.
        """
        grid = self.grid
        if not self.moving:
            return state_ev.model
        a_now = contact_edge(state_ev)
        if a_now <= 0:
            return grid.model_for(state_ev)
        edges = self.recent + self.hint
        a_pred = predict_edge(edges, t_new) if edges else a_now
        target = max(a_pred, grid.min_scale)
        if target == state_ev.model.band_centre:
            return state_ev.model
        return grid.at_edge(target)

    def missed(self, ev: Evaluation, model: Model, t_new: float, jumped: bool) -> bool:
        """Whether the step to ``ev`` on ``model`` must be redone on a grid at its edge.

        When its contact edge left the band centre by more than ``DRIFT``
        fine spacings (not after a jump, and at most ``MAX_BAND_MISSES``
        times in a row); the redo centres the band at that edge.
        """
        a_new = None if jumped or self.misses >= MAX_BAND_MISSES else self._left_band(ev, model)
        if a_new is None:
            self.misses = 0
            return False
        self.misses += 1
        self.hint = [(t_new, a_new)]
        return True

    def _left_band(self, ev: Evaluation, model: Model) -> float | None:
        """The contact radius of ``ev`` when it left the band centre of the
        edge grid ``model``, else None."""
        if not self.moving:
            return None
        a_new = contact_edge(ev)
        fine = self.grid.spec.fine * model.kernel_scale
        if a_new > 0 and abs(max(a_new, self.grid.min_scale) - model.band_centre) > DRIFT * fine:
            return a_new
        return None

    def accepted(self, t_new: float, ev: Evaluation, restart: bool) -> None:
        """Remember the edge of an accepted step (a restart forgets the earlier ones)."""
        self.recent = [] if restart else (self.recent + [(t_new, contact_edge(ev))])[-EDGE_HISTORY:]
        self.hint = []

    def in_contact(self, ev: Evaluation) -> bool:
        """Whether the last accepted step, ``ev``, is in contact."""
        return (self.recent[-1][1] if self.recent else contact_edge(ev)) > 0

    def spread(self, problem: StepProblem, touched: Evaluation, passed, h0_next: float):
        """Jump into contact, on from first touch: the contact spreading.

        On the edge-following grid the arclength trace would remesh at
        every point while the edge runs across the contact (for a soft
        body from ~0 to microns within the jump); as for the static curve
        (:mod:`halfspace.edge_path`) the rest is traced in the contact
        radius with the edge pinned on the band-centre node, landed on
        ``h0_next`` by regula falsi on pinned solves, and solved there at
        fixed h0 from that guess. Returns Newton's ``(ev, info)``.
        """
        grid, tol = self.grid, self.newton_tol
        points = trace_in_radius(problem, grid, touched, contact_edge(touched), passed,
                                 dh0_max=0.5, dforce_max=np.inf, force_scale=1.0, tol=tol,
                                 max_iter=self.max_iter)
        landed = land_pinned(problem, grid, points[-2].ev, points[-1].ev, h0_next, tol=tol,
                             max_iter=self.max_iter)
        problem = problem.moved(landed.model)
        try:
            ev, info = newton(problem, landed.u, h0_next, tol=tol, max_iter=self.max_iter)
        except NewtonFailure:
            info = None
        if info is None or info["det_sign"] < 0:
            return self.pinned(problem, landed, h0_next, contact_edge(landed))
        return ev, info

    def pinned(self, problem: StepProblem, guess: Evaluation, h0: float, a0: float,
               known: tuple[Evaluation, ...] = ()):
        """The stable equilibrium at ``h0`` of a contact on the edge grid, by
        pinned solves (:func:`halfspace.edge_path.pinned_at_h0`) from the
        contact radius ``a0`` (ell), guessed from the ``known`` pinned states
        of the last steps or else from ``guess``: where Newton at fixed h0 fails on a
        large soft contact, or lands on a state that its near-null edge
        mode calls unstable. Returns ``(ev, info)`` as Newton does, with
        ``pinned = True`` in the info (stable by the pinned test)."""
        ev = pinned_at_h0(problem, self.grid, guess, a0, h0, tol=self.newton_tol,
                          max_iter=self.max_iter, cache=self.pinned_lu, known=known)
        return ev, {"iterations": 0, "residual": float(np.abs(ev.residual).max()),
                    "det_sign": 1, "pinned": True}

    def detached(self, problem: StepProblem, h0: float) -> tuple[Evaluation, dict]:
        """The stable state out of contact at ``h0`` of a step problem: where
        the jump out of a large soft contact lands (its pinned contact curve
        has passed its fold).

        Newton at fixed h0 from the history's deformation alone (``u_hist``:
        the surface force is weak out of contact), re-solved on the grid
        the neck rule asks for until that grid stays put. Raises
        :class:`NewtonFailure` when Newton fails, or lands in contact or on
        an unstable state.
        """
        u = problem.u_hist.copy()
        for _ in range(8):
            ev, info = newton(problem, u, h0, tol=self.newton_tol, max_iter=self.max_iter)
            if info["det_sign"] < 0 or contact_edge(ev) > 0:
                raise NewtonFailure(f"no stable state out of contact at h0 = {h0:.6g} z0")
            model = self.grid.model_for(ev)
            if model is ev.model:
                return ev, info
            problem, u = problem.moved(model), transfer(ev.u, ev.model.r, model.r)
        raise NewtonFailure("the grid of the state out of contact did not settle")

    def relaxed_in_contact(self, h0: float, compliance: float) -> Evaluation:
        """The relaxed equilibrium at ``h0`` for a drive that starts in contact.

        A soft body (Tabor mu >~ 100) is in contact at its relaxed modulus
        already at the start of the drive (its bulge reaches ~ mu z0), and
        Newton from the undeformed state does not get there. From the JKR
        contact of the relaxed modulus at ``delta = -h0``, the contact
        curve is traced in the contact radius (edge pinned,
        :mod:`halfspace.edge_path`) from 0.7 of that radius (on the stable
        branch, above the fold of ``delta(a)``) until it passes ``h0``,
        landed there and solved at fixed h0. ``compliance``: the relaxed one.
        """
        grid, tol, model = self.grid, self.newton_tol, self.grid.model
        case, z0, ell = model.case, model.z0, model.ell
        R, w, E = case.radius, case.work_of_adhesion, case.material.E_inf
        a_fold = (math.pi * w * R**2 / E) ** (1 / 3)  # d delta / d a = 0 (E* = E / 2)
        a_jkr = jkr_contact_radius(-h0 * z0, R, w, E)
        if a_jkr <= 1.05 * a_fold:
            raise NewtonFailure("the JKR contact of the relaxed modulus does not reach this h0")
        a0 = max(0.7 * a_jkr, 1.05 * a_fold)
        delta0 = a0**2 / R - math.sqrt(4 * math.pi * w * a0 / E)
        a0, h0_guess = a0 / ell, -delta0 / z0
        start_model = grid.at_edge(a0)
        problem = StepProblem(start_model, compliance, np.zeros(start_model.n))
        guess = jkr_like_guess(start_model, a0, h0_guess)
        points = trace_in_radius(problem, grid, problem.evaluate(guess, h0_guess), a0,
                                 lambda point: point.stable and point.h0 <= h0, dh0_max=4.0,
                                 dforce_max=np.inf, force_scale=1.0, tol=tol,
                                 max_iter=self.max_iter)
        landed = land_pinned(problem, grid, points[-2].ev, points[-1].ev, h0, tol=tol,
                             max_iter=self.max_iter)
        ev, _ = newton(problem.moved(landed.model), landed.u, h0, tol=tol,
                       max_iter=self.max_iter)
        grid.model = ev.model
        return ev
