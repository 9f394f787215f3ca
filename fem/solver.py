"""``fem.solve``: drive a case through the FEM model and return a Result.

The drive (triangle, path or static) is cut at its corners, at the h0
values where profiles are saved and at requested VTK instants
("landmarks"). Between landmarks the step size is adaptive on a binary
ladder ``dt0 / 2^k`` (so the few step sizes reuse their factorizations):
a step is rejected and halved when Newton fails or a surface gap changes
by more than ``gap_tol`` of itself (gaps below z0 count as z0), and the
step is doubled again after a small change. The start is the fully
relaxed (E_inf) equilibrium at the first h0.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

import numpy as np

from fem.adapt import EdgeMesher, band_for_case, profile_radii, transfer_surface
from fem.model import build_model
from fem.newton import NewtonFailure
from fem.settings import resolve
from fem.stepping import State, StepSystem
from fem.traction import sphere_sag
from vecontact.case import Case
from vecontact.errors import SolverError
from vecontact.observables import contact_radius, detect_jumps
from vecontact.result import Profiles, Result

__all__ = ["solve", "landmarks"]

log = logging.getLogger(__name__)
MAX_LEVEL = 40
JUMP_LEVEL = 12


def landmarks(case: Case, extra_h0: tuple[float, ...] = ()) -> np.ndarray:
    """Corner times plus the times where h0 crosses profile (and extra) levels."""
    tk, hk = case.drive.knots()
    spacing = case.numerics.profile_spacing
    out = list(tk)
    for i in range(len(tk) - 1):
        ha, hb = hk[i], hk[i + 1]
        if ha == hb:
            continue
        lo, hi = min(ha, hb), max(ha, hb)
        levels = np.arange(math.ceil(lo / spacing - 1e-9), math.floor(hi / spacing + 1e-9) + 1) * spacing
        levels = np.concatenate((levels, [h for h in extra_h0 if lo <= h <= hi]))
        out += list(tk[i] + (levels - ha) / (hb - ha) * (tk[i + 1] - tk[i]))
    t = np.unique(np.round(np.array(out), 15))
    return t[(t >= tk[0]) & (t <= tk[-1])]


class _Recorder:
    def __init__(self, case, model, system, z0):
        self.case, self.model, self.system, self.z0 = case, model, system, z0
        self.rows, self.prof = [], []
        tk, hk = case.drive.knots()
        spacing = case.numerics.profile_spacing
        self.profile_levels = spacing
        self.profile_r = None  # fixed output radii when the mesh changes (fem/adapt.py)

    def nodal(self, state: State):
        m = self.model
        s = self.system.surface(state)
        gap = state.h0 + m.mirror * (m.surface_sag + s)
        return s, gap

    def record(self, state: State, info, dt, profile: bool):
        m = self.model
        s, gap = self.nodal(state)
        force = m.traction.total_force(s, state.h0)
        a = contact_radius(m.surface_r, gap, self.z0)[0]
        self.rows.append((state.t, state.h0, force, -m.mirror * s[0], gap[0], a,
                          info.iterations if info else 0, info.shifted if info else 0, dt,
                          info.residual if info else 0.0, info.active if info else 0,
                          info.passes if info else 0, info.far_error if info else 0.0,
                          info.contraction if info else 0.0))
        if profile:
            if self.profile_r is not None:
                s = transfer_surface(s, m.surface_r, self.profile_r, m.sphere_radius)
                gap = state.h0 + m.mirror * (sphere_sag(self.profile_r, m.sphere_radius) + s)
            p, _ = m.traction.forces.traction(gap)
            self.prof.append((state.t, state.h0, gap, -m.mirror * s, p))


def solve(case: Case, *, progress: Callable[[float], None] | None = None,
          on_step: Callable | None = None, extra_h0: tuple[float, ...] = ()) -> Result:
    """Run ``case`` with the finite-element model (see the package docstring).

    Parameters
    ----------
    case
        The validated case; ``case.fem`` holds the FEM settings.
    progress
        Called with the completed fraction of the drive.
    on_step
        Called as ``on_step(system, state, index)`` after every accepted
        step (VTK export).
    extra_h0
        Nominal separations (m) that steps must land on.
    """
    with _single_threaded_blas():
        return _solve(case, progress=progress, on_step=on_step, extra_h0=extra_h0)


def _single_threaded_blas():
    """Dense surface algebra is small: BLAS threads only contend on a shared box."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _solve(case, *, progress, on_step, extra_h0) -> Result:
    # issue 10 hook: a cantilever or load control wraps the step solve (fem/constraint.py)
    from fem.constraint import solve_constrained

    band = band_for_case(case)  # fem.mesh = "edge": a fine band follows the edge (fem/adapt.py)
    if case.is_constrained:
        return solve_constrained(case, progress=progress, on_step=on_step)
    wall = time.perf_counter()
    res = resolve(case)
    fem, z0 = case.fem, case.forces.z0

    def make_system(spec):
        model = build_model(spec, case.forces, mirror=res.mirror, intorder=fem.surface_order)
        return StepSystem(model, res.law, fem.method, tol=fem.newton_tol * z0,
                          max_iterations=fem.max_iterations, local_gap=fem.local_gap,
                          far_tol=fem.far_tol * z0)

    drive = case.drive
    mesher = band and EdgeMesher(band, res.spec, make_system, z0, static=drive.is_static)
    system = mesher.system_for(0.0) if mesher else make_system(res.spec)
    model = system.model
    marks = landmarks(case, extra_h0)
    T = marks[-1] - marks[0]
    rec = _Recorder(case, model, system, z0)
    if mesher:
        rec.profile_r = profile_radii(res.spec, model.surface_r)
    spacing = case.numerics.profile_spacing

    def is_profile(h0):
        return abs(h0 / spacing - round(h0 / spacing)) < 1e-6

    try:
        state, info = system.relaxed(system.zero_state(float(marks[0]), float(drive.h0(marks[0]))),
                                     float(drive.h0(marks[0])))
    except NewtonFailure as exc:
        raise SolverError(f"fem: initial relaxed equilibrium failed: {exc}", t=float(marks[0]),
                          h0=float(drive.h0(marks[0]))) from None
    rec.record(state, info, 0.0, is_profile(state.h0))
    if on_step:
        on_step(system, state, 0)
    n_rejected = 0
    prony_rates = system.law.prony.rates
    tau_min = 1.0 / prony_rates.max() if len(prony_rates) else math.inf
    for ta, tb in zip(marks[:-1], marks[1:], strict=True):
        dh = abs(float(drive.h0(tb) - drive.h0(ta)))
        n_base = max(1, math.ceil(dh / fem.max_drive_step - 1e-9))
        if dh == 0.0 and not drive.is_static:
            n_base = max(1, math.ceil((tb - ta) / (2.0 * tau_min))) if math.isfinite(tau_min) else 1
        dt0 = (tb - ta) / n_base
        level, pos = 0, 0  # pos counts steps of size dt0 / 2^level
        while True:
            total = n_base * 2**level
            if pos >= total:
                break
            t_new = tb if pos + 1 == total else ta + (pos + 1) * dt0 / 2**level
            h0_new = float(drive.h0(t_new))
            try:
                if drive.is_static:
                    new, info = system.relaxed(state, h0_new, t=t_new)
                else:
                    new, info = system.advance(state, t_new, h0_new)
                _, g_old = rec.nodal(state)
                _, g_new = rec.nodal(new)
                change = np.max(np.abs(g_new - g_old) / np.maximum(np.minimum(g_new, g_old), z0))
                # a converged state that still moved far is a jump once the step is
                # small: the globalized Newton has passed a fold of the instantaneous
                # response (indefinite Hessian on the way) and landed on the next
                # stable branch, so take it; locating the jump to 2^-12 of a base step
                # (0.03 pm of h0 at the default step) instead of 2^-20 changed a loop
                # area by 1e-6 relative
                ok = (change <= fem.gap_tol or level >= MAX_LEVEL
                      or (level >= JUMP_LEVEL and info.shifted > 0))
            except NewtonFailure as exc:
                ok, change = False, math.inf
                log.debug("step to t=%g rejected: %s", t_new, exc)
            if not ok:
                n_rejected += 1
                if level >= MAX_LEVEL:
                    raise SolverError(
                        "fem: Newton did not converge even for the smallest step",
                        t=t_new, h0=h0_new)
                level, pos = level + 1, 2 * pos
                continue
            if mesher:
                system, new, redo = mesher.follow(system, state, new)
                rec.model, rec.system = system.model, system
                if redo:  # the step is solved again on the mesh of its new edge
                    state = new
                    continue
            state = new
            pos += 1
            rec.record(state, info, t_new - rec.rows[-1][0], pos == total and is_profile(h0_new))
            if on_step:
                on_step(system, state, len(rec.rows) - 1)
            if progress:
                progress((t_new - marks[0]) / T)
            # grow the step while the (roughly proportional) change allows: several
            # levels at once, so the tiny steps of a resolved jump end quickly
            while change < fem.gap_tol / 3 and level > 0 and pos % 2 == 0:
                level, pos, change = level - 1, pos // 2, 2.0 * change
    return _result(case, res, system.model, system, rec, n_rejected, time.perf_counter() - wall,
                   mesher)


def _result(case, res, model, system, rec, n_rejected, wall, mesher=None) -> Result:
    rows = np.array(rec.rows)
    t, h0, force, u0, hc, a = (rows[:, i] for i in range(6))
    iters = rows[:, 6].astype(int)
    profiles = None
    if rec.prof:
        profiles = Profiles(
            r=model.surface_r if rec.profile_r is None else rec.profile_r,
            t=np.array([p[0] for p in rec.prof]),
            h0=np.array([p[1] for p in rec.prof]),
            branch=case.drive.branches(np.array([p[0] for p in rec.prof])),
            gap=np.array([p[2] for p in rec.prof]), deformation=np.array([p[3] for p in rec.prof]),
            pressure=np.array([p[4] for p in rec.prof]))
    q = _mesh_quality(model)
    settings = dict(res.to_dict(), method=case.fem.method, relaxation=case.fem.relaxation,
                    counterface=case.fem.counterface, holder=case.fem.holder,
                    poisson=case.fem.poisson, n_dofs=int(model.basis.N),
                    n_surface_dofs=int(len(model.surface)), **q)
    diagnostics = {
        "n_newton": int(iters.sum()),
        "n_rejected": int(n_rejected),
        "n_factorizations": int(system.n_factorizations),
        "factor_seconds": float(system.factor_seconds),
        "max_residual": float(rows[:, 9].max()),
        "n_shifted": int(rows[:, 7].sum()),
        "mesh_seconds": float(model.seconds["mesh"]),
        "assembly_seconds": float(model.seconds["assembly"]),
        "newton_iterations": iters,
        "dt_s": rows[:, 8],
        # size of the nonlinear block per step (the whole surface for "condensed")
        "block_size": rows[:, 10].astype(int),
        "max_block_size": int(rows[:, 10].max()),
        # contact-local block: far-field passes, the last far-field change (m) that
        # bounds its lag error, and the largest measured contraction
        "far_passes": int(rows[:, 11].sum()),
        "max_far_error_m": float(rows[:, 12].max()),
        "max_far_contraction": float(rows[:, 13].max()),
    }
    if mesher:
        diagnostics.update(mesher.diagnostics())
    return Result(case=case, solver="fem", method=case.fem.method, t=t, h0=h0, force=force, u0=u0,
                  h_center=hc, contact_radius=a, branch=case.drive.branches(t), profiles=profiles,
                  jumps=detect_jumps(t, h0, hc, force, case.forces.z0), diagnostics=diagnostics,
                  settings=settings, wall_time=wall)


def _mesh_quality(model) -> dict:
    from meshes.quality import mesh_quality

    return {f"mesh_{k}": v for k, v in mesh_quality(model.mesh).items()}
