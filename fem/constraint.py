r"""Cantilever and load control for the FEM sphere (independent of halfspace).

The FEM step (:class:`fem.stepping.StepSystem`) solves the sphere at a
prescribed h0. Under a cantilever of stiffness k with its base at Z(t),
or under a prescribed load P(t), the step must also satisfy (SI)

.. math:: g(h_0) = k\,(h_0 - Z) + P - F(h_0) = 0

(k = 0 under load control, P = 0 with a cantilever). Each step is a
scalar Newton on h0 around the fixed-h0 step solve, with the slope
``g' = k - dF/dh0``: the surface equilibrium ``(S - T) ds = df/dh0``
(S the condensed bulk stiffness of the step, T the traction tangent,
``df/dh0`` the traction change at fixed displacement) gives ``ds/dh0``,
and ``dF/dh0 = int p'(h) (1 + c ds/dh0) dA``. ``g' <= 0`` at a
converged state is a fold: the probe jumps at the same Z. This module
finds the other side by *marching* h0 away from the fold (down on
approach, up on retraction) with fixed-h0 solves, whose globalized
Newton itself lands on the next stable branch, until g changes sign, and
then the constrained Newton from the bracket. Under load control the
fold is the pull-off: it is recorded and the run ends. A load drive
starts with a contact made at t = 0 at the first load: instantaneous
modulus, unstressed history.

Shared with the half-space solver: only the force law, the case, the
drive and the Result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.linalg as sla

from fem.model import build_model
from fem.newton import newton_condensed
from fem.separation import let_go
from fem.settings import resolve
from fem.step_control import gap_change
from fem.stepping import State, StepSystem, step_load, step_update
from vecontact.case import Case
from vecontact.errors import NewtonFailure, SolverError
from vecontact.observables import contact_radius, no_stable_lever_start, retract_cap_reached
from vecontact.result import Jump, Profiles, Result

__all__ = ["solve_constrained"]

#: outer Newton iterations on h0
MAX_OUTER = 30
#: a step this short (share of the drive) that still fails is a fold
FOLD_DT = 1e-9


class _Row(NamedTuple):
    """One accepted state of the trajectory (SI)."""

    t: float  #: s (static drive: m of base travel)
    h0: float  #: m
    force: float  #: N, > 0 repulsive
    u0: float  #: m, central deformation
    h_center: float  #: m, central gap
    contact_radius: float  #: m


@dataclass
class _Trajectory:
    """The accepted states of a constrained run and what happened along it."""

    rows: list[_Row]
    states: list[State]
    jumps: list[Jump] = field(default_factory=list)
    n_rejected: int = 0  #: steps cut
    broke_off: bool = False  #: the run ended at the pull-off (load control)


class _Fold(NewtonFailure):
    """g' <= 0 at a converged state."""


class _Constrained:
    """The FEM step system of a case under a cantilever or load control (module docstring)."""

    def __init__(self, case: Case):
        self.case = case
        self.res = res = resolve(case)
        fem, z0 = case.fem, case.forces.z0
        self.z0 = z0
        self.model = build_model(res.spec, case.forces, mirror=res.mirror,
                                 intorder=fem.surface_order, probe=res.probe, base=res.base)
        self.system = StepSystem(self.model, res.law, fem.method, tol=fem.newton_tol * z0,
                                 max_iterations=fem.max_iterations)
        self.load = case.drive.is_load
        self.static = case.drive.is_static
        lever = case.cantilever
        self.k = 0.0 if (lever is None or self.load) else lever.spring_constant
        self.drive = case.drive.curve()  # s (static: m of travel) and Z (m) or P (N)
        self.tk, self.vk = self.drive.t, self.drive.value
        self.n_outer = 0

    def control(self, t: float) -> tuple[float, float]:
        """(Z, P) at time t."""
        v = float(self.drive.at(t))
        return (0.0, v) if self.load else (v, 0.0)

    # -- one constrained step -----------------------------------------------
    def slope(self, modulus: float, s: np.ndarray, h0: float):
        """(F, dF/dh0, ds/dh0) at a converged fixed-h0 surface state s (N, N/m, 1)."""
        tr = self.model.traction
        factor, scale = self.system.factor(modulus)
        H = scale * factor.schur - tr.tangent(s, h0).toarray()
        p, dp = tr.forces.traction(tr.gap(s, h0))
        df_dh0 = tr.Phi.T @ (tr.weights * dp)  # traction change at fixed s
        try:
            ds = sla.cho_solve(sla.cho_factor(H, check_finite=False), df_dh0, check_finite=False)
        except np.linalg.LinAlgError:
            raise NewtonFailure("surface Hessian not positive definite") from None
        return (float(tr.weights @ p), float(tr.weights @ (dp * (1.0 + tr.mirror * (tr.Phi @ ds)))),
                ds)

    def solve(self, modulus, b, h0, u, t):
        """Constrained step to time t from the guess (h0, u): (h0, u, info, F).

        The outer iteration works on the condensed surface block (the bulk
        response to the history load, ``u_b``, is computed once per step)
        and recovers the full field at the end; ``fem.method = "full"``
        solves the full problem at every outer iteration instead.
        """
        Z, P = self.control(t)
        m, sys_ = self.model, self.system
        condensed = sys_.method == "condensed"
        if condensed:
            factor, scale = sys_.factor(modulus)
            u_b = factor.solve(b) / scale if np.any(b) else np.zeros(m.basis.N)
            s = u[m.surface]
        for _ in range(MAX_OUTER):
            self.n_outer += 1
            if condensed:
                s, info = newton_condensed(scale * factor.schur, u_b[m.surface], m.traction, h0,
                                           s, tol=sys_.tol, max_iterations=sys_.max_iterations)
            else:
                u, info = self.system.solve(modulus, b, h0, u)
                s = u[m.surface]
            F, dF, ds = self.slope(modulus, s, h0)
            gp = self.k - dF
            if gp <= 0:
                raise _Fold(f"g' = {gp:.3g} N/m <= 0 at h0 = {h0:.6g} m")
            dh = -(self.k * (h0 - Z) + P - F) / gp
            if abs(dh) < sys_.tol:
                break
            # predictor along the solution curve; no predicted gap may halve
            gap = m.traction.gap(s, h0)
            dh = min(dh, max(4 * float(gap.min()), self.z0 + abs(h0)))
            while np.any(m.traction.gap(s + ds * dh, h0 + dh) < 0.5 * gap):
                dh *= 0.5
            s, h0 = s + ds * dh, h0 + dh
            if not condensed:
                u = u.copy()
                u[m.surface] = s
        else:
            raise NewtonFailure("constraint Newton did not converge")
        if condensed:
            f, _ = m.traction.force_vector(s, h0)
            load = np.zeros(m.basis.N)
            load[m.surface] = f
            u = u_b + factor.solve(load) / scale
            u[m.surface] = s
        return h0, u, info, F

    def g_at(self, modulus, b, h0, u, t):
        """The constraint residual g (N) of the fixed-h0 solve at h0 from the guess u: (g, u)."""
        Z, P = self.control(t)
        u, _ = self.system.solve(modulus, b, h0, u)
        F = self.model.traction.total_force(u[self.model.surface], h0)
        return self.k * (h0 - Z) + P - F, u

    def jump(self, modulus, b, state: State, t):
        """March h0 from the fold until g changes sign, then land (module doc)."""
        Z_new = self.control(t)[0]
        sense = -1.0 if Z_new < self.control(state.t)[0] else 1.0
        g0, _ = self.g_at(modulus, b, state.h0, state.u, t)
        h_a, u_a = state.h0, state.u
        step = 0.25 * self.z0
        for _ in range(200):
            if sense < 0:  # toward the counterface: never close more than half the gap
                gmin = float(np.min(self.model.traction.gap(u_a[self.model.surface], h_a)))
                step = min(step, max(0.25 * self.z0, 0.5 * gmin))
            h_b = h_a + sense * step
            try:
                g_b, u_b = self.g_at(modulus, b, h_b, u_a, t)
            except NewtonFailure:
                step *= 0.5
                if step < 1e-3 * self.z0:
                    break
                continue
            if np.sign(g_b) != np.sign(g0):
                # land from the far side of the bracket: the march reached that branch
                w = g0 / (g0 - g_b) if g_b != g0 else 1.0
                for h_guess, u_guess in ((h_b, u_b), (h_a + w * (h_b - h_a), u_b)):
                    try:
                        return self.solve(modulus, b, h_guess, u_guess, t)
                    except NewtonFailure:
                        continue  # an unstable root: march on
                g0 = g_b
            h_a, u_a = h_b, u_b
            step *= 1.5
        raise NewtonFailure("no stable state found at the same base position")

    # -- the run --------------------------------------------------------------
    def start(self) -> tuple[State, float]:
        """The first state and its force (N): relaxed under a displacement drive, made at
        the first load with the instantaneous modulus under load control."""
        sys_ = self.system
        t0 = float(self.tk[0])
        if not self.load:
            zero = sys_.zero_state(t0, float(self.vk[0]))
            try:
                h0, u, _, F = self.solve(sys_.law.prony.long_term, np.zeros(self.model.basis.N),
                                         float(self.vk[0]), zero.u, t0)
            except NewtonFailure as exc:  # the fold test included: an unstable start
                raise no_stable_lever_start(self.case, "fem", float(self.vk[0]), str(exc)) from None
            return State(t0, h0, u, sys_.model.strain.strain(u), zero.hist), F
        # contact made at t = 0: instantaneous modulus, no history; walk in until
        # the state carries the first load stably
        inst = sys_.law.prony.instantaneous
        b = np.zeros(self.model.basis.N)
        zero = sys_.zero_state(t0, 5 * self.z0)
        u, h0, F_prev, last = zero.u, 5.0 * self.z0, -np.inf, None
        for _ in range(400):
            try:
                u, _ = self.system.solve(inst, b, h0, u)
            except NewtonFailure as exc:  # e.g. at the jump in: try a little deeper
                last, h0 = exc, h0 - 0.2 * self.z0
                continue
            F = self.model.traction.total_force(u[self.model.surface], h0)
            # in contact on the rising branch: the constrained Newton goes the rest
            if F > F_prev and (F >= float(self.vk[0]) or F > 0):
                try:
                    h, uu, _, F = self.solve(inst, b, h0, u, t0)
                    eps, hist = step_update(sys_.law, self.model.strain, zero, 0.0, uu)
                    return State(t0, h, uu, eps, hist), F
                except NewtonFailure as exc:
                    last = exc
            F_prev = F
            h0 -= 0.2 * self.z0
        raise SolverError(f"fem: no stable contact at the first load ({last})", t=t0)

    def run(self, progress=None, on_step=None) -> _Trajectory:
        """Step through the drive: propose a step, solve it, accept or cut it, record.

        A step that Newton cannot solve, or that changes a gap by more than
        ``fem.gap_tol`` (or h0 by more than the drive-step cap), is cut
        until it is a vanishing share of the drive (``FOLD_DT``); there the
        probe has met a fold and jumps (module docstring), or under load
        control pulls off and the run ends. A retract until separated ends
        at the first state that has let go past ``drive.start``
        (:func:`fem.separation.let_go`), and fails at the cap in contact.
        """
        state, F = self.start()
        path = _Trajectory([self._row(state, F)], [state])
        if on_step:
            on_step(self.system, state, 0)
        t_end = float(self.tk[-1])
        dt = (t_end - self.tk[0]) * 1e-3
        while state.t < t_end * (1 - 1e-14):
            t_corner = self._next_corner(state.t)
            dt = min(dt, t_corner - state.t)
            t_new = state.t + dt
            can_cut = dt > FOLD_DT * t_end
            modulus, b = self._step_problem(state, dt)
            try:
                h0, u, _, F = self.solve(modulus, b, state.h0, state.u, t_new)
                jumped = False
            except NewtonFailure as exc:
                if can_cut:
                    dt *= 0.25
                    path.n_rejected += 1
                    continue
                if self.load:  # the fold under load control is the pull-off
                    path.jumps.append(self._jump(state, state, path.rows[-1], path.rows[-1], "out"))
                    path.broke_off = True
                    break
                h0, u, F = self._land(modulus, b, state, t_new, exc)
                jumped = True
            change, cap = self._gap_change(state, h0, u)
            if (change > self.case.fem.gap_tol or abs(h0 - state.h0) > cap) and not jumped:
                if can_cut:
                    dt *= 0.5
                    path.n_rejected += 1
                    continue
                jumped = True  # crossed a fold within a vanishing step
            new = self._next_state(state, t_new, dt, h0, u)
            self._record(path, state, new, F, jumped)
            if on_step:
                on_step(self.system, new, len(path.rows) - 1)
            if progress:
                progress(new.t / t_end)
            row = path.rows[-1]
            if let_go(self.case, t_new, row.contact_radius, row.force, row.h_center):
                return path
            at_corner = abs(t_corner - t_new) <= 1e-12 * t_end
            dt = self._next_dt(dt, at_corner or jumped, change, abs(h0 - state.h0), cap)
            state = new
        if self.case.drive.until_separated and not path.broke_off:
            raise retract_cap_reached(self.case, "fem", t=state.t, h0=state.h0)
        return path

    def _next_corner(self, t: float) -> float:
        """The first drive corner after time t (s)."""
        corners = self.tk[1:]
        return float(corners[np.searchsorted(corners, t * (1 + 1e-14), side="right")])

    def _step_problem(self, state: State, dt: float) -> tuple[float, np.ndarray]:
        """Algorithmic modulus (Pa) and history load (N) of a step dt (s) from ``state``.

        A static drive is elastic at the relaxed modulus, with no history.
        """
        sys_ = self.system
        if self.static:
            return sys_.law.prony.long_term, np.zeros(self.model.basis.N)
        return step_load(sys_.law, self.model.strain, state, dt)

    def _land(self, modulus, b, state: State, t_new: float, failure: NewtonFailure):
        """The state across the fold that stopped the step from ``state``: (h0, u, F).

        ``failure`` is why the plain step failed; a SolverError names both
        when no stable state is found either.
        """
        try:
            h0, u, _, F = self.jump(modulus, b, state, t_new)
        except NewtonFailure as exc:
            raise SolverError(f"fem: the probe lost stability ({failure}) and landed "
                              f"nowhere ({exc})", t=state.t, h0=state.h0) from None
        return h0, u, F

    def _gap_change(self, state: State, h0: float, u: np.ndarray) -> tuple[float, float]:
        """Step-size measures of a step from ``state`` to (h0, u): ``(change, cap)``.

        ``change`` is the largest change of a surface gap relative to itself
        (gaps below z0 count as z0); ``cap`` (m) the largest h0 change allowed.
        """
        m, fem = self.model, self.case.fem
        g_old = m.traction.gap(state.u[m.surface], state.h0)
        g_new = m.traction.gap(u[m.surface], h0)
        change = gap_change(g_old, g_new, self.z0)
        # far from contact the gap criterion alone is the step control: the base of
        # a soft cantilever travels microns there
        cap = max(fem.max_drive_step, fem.gap_tol * float(np.min(g_old)))
        return change, cap

    def _next_state(self, state: State, t_new: float, dt: float, h0: float,
                    u: np.ndarray) -> State:
        """The accepted state at (t_new, h0) with displacement u: strains and history updated."""
        m = self.model
        if self.static:
            return State(t_new, h0, u, m.strain.strain(u), state.hist)
        eps, hist = step_update(self.system.law, m.strain, state, dt, u)
        return State(t_new, h0, u, eps, hist)

    def _record(self, path: _Trajectory, before: State, new: State, F: float,
                jumped: bool) -> None:
        """Append the accepted state ``new`` (force F, N) and, if it jumped, the jump."""
        row = self._row(new, F)
        if jumped:
            kind = "in" if row.h_center < path.rows[-1].h_center else "out"
            path.jumps.append(self._jump(before, new, path.rows[-1], row, kind))
        path.rows.append(row)
        path.states.append(new)

    def _next_dt(self, dt: float, slow: bool, change: float, dh0: float, cap: float) -> float:
        """The next step (s): halved after a corner or a jump (``slow``), grown by half
        after a small gap change and h0 change ``dh0`` (m)."""
        gap_tol = self.case.fem.gap_tol
        if slow:
            return dt * 0.5
        if change < gap_tol / 3 and dh0 < cap / 3:
            return dt * 1.5
        return dt

    def _row(self, state: State, F: float):
        m = self.model
        s = state.u[m.surface]
        gap = state.h0 + m.mirror * (m.surface_sag + s)
        a = contact_radius(m.surface_r, gap, self.z0)[0]
        return _Row(state.t, state.h0, F, -m.mirror * s[0], gap[0], a)

    def _jump(self, before: State, after: State, row_b: _Row, row_a: _Row, kind: str) -> Jump:
        lever = self.case.cantilever
        base = None if lever is None else float(lever.base(row_b.h0, row_b.force))
        return Jump(kind=kind, t=after.t, h0=row_b.h0, h0_end=row_a.h0, force_before=row_b.force,
                    force_after=row_a.force, h_center_before=row_b.h_center,
                    h_center_after=row_a.h_center, base=base)


def solve_constrained(case: Case, *, progress=None, on_step=None) -> Result:
    """Run a cantilever or load-controlled case with the FEM (module docstring).

    ``on_step(system, state, index)`` is called after every accepted step
    (the VTK export), as in :func:`fem.solver.solve`.
    """
    wall = time.perf_counter()
    c = _Constrained(case)
    path = c.run(progress, on_step)
    states = path.states
    t, h0, force, u0, hc, a = (np.array(column) for column in zip(*path.rows, strict=True))
    m = c.model
    spacing = case.fem.profile_spacing
    level = np.floor(h0 / spacing)
    pick = np.flatnonzero(np.r_[True, level[1:] != level[:-1]])
    gaps = np.array([states[i].h0 + m.mirror * (m.surface_sag + states[i].u[m.surface])
                     for i in pick])
    profiles = Profiles(r=m.surface_r, t=t[pick], h0=h0[pick], branch=case.drive.branches(t[pick]),
                        gap=gaps, deformation=np.array([-m.mirror * states[i].u[m.surface]
                                                        for i in pick]),
                        pressure=m.traction.forces.traction(gaps)[0])
    settings = dict(c.res.to_dict(), method=case.fem.method, relaxation=case.fem.relaxation,
                    counterface=case.fem.counterface, holder=case.fem.holder,
                    poisson=case.fem.poisson, n_dofs=int(m.basis.N),
                    n_surface_dofs=int(len(m.surface)),
                    control="load" if case.drive.is_load else "cantilever")
    diagnostics = {"n_rejected": path.n_rejected, "n_outer": c.n_outer, "broke_off": path.broke_off,
                   "n_factorizations": int(c.system.n_factorizations)}
    if progress:
        progress(1.0)
    return Result(case=case, solver="fem", method=case.fem.method, t=t, h0=h0, force=force,
                  u0=u0, h_center=hc, contact_radius=a, branch=case.drive.branches(t),
                  profiles=profiles, jumps=tuple(path.jumps), diagnostics=diagnostics,
                  settings=settings, wall_time=time.perf_counter() - wall)

