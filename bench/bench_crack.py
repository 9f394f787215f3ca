"""The crack limit of viscoelastic adhesion: relaxed contact, fast retract (not a test).

Run: ``python bench/bench_crack.py [--set stiff|soft] [--full-protocol]``

Protocol (docs/halfspace.md, "The crack limit"): a contact relaxed at a
preload h0_p (the static E_inf equilibrium there, with the Kelvin-Voigt
variables at their relaxed values ``v_k = c_k q``: exactly the state that
a slow approach and a hold of 50 tau reach) is retracted at constant speed
V. The pull-off over the relaxed (static E_inf) pull-off is the
enhancement; the Greenwood-Johnson / Persson-Brener crack limit of it is
E_0/E_inf (the tip is glassy, the far field relaxed).

The sweep starts each run from the relaxed static state (computed on the
same edge-following grid, halfspace.static) instead of an approach and a
hold: those cost most of the steps and are the same for every speed.
``--full-protocol`` checks that shortcut once: an approach, a hold of
50 tau and the same retract, through ``halfspace.solve`` (drive kind
``path``).

Material: a standard linear solid with E_0 = 3 E_inf, tau = 1 ms, and
docs/model.md §8 geometry and force law (R = 10 um, A = 1e-19 J, z0 =
0.5 nm); ``SETS`` gives E_inf (1e9 Pa: Tabor mu 2.7 relaxed and 1.3 at
E_0, on the fixed graded grid; 1e8 Pa: mu 12.7 and 6.1, on the edge grid),
the preloads and the speeds. Prints one row per run:
preload, speed, pull-off (nN and / relaxed), contact radius at the hold
and at the pull-off, steps and wall time. All runs one after the other.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import halfspace
from halfspace.creep import CreepState
from halfspace.equilibrium import StepProblem
from halfspace.grids import build_grid
from halfspace.static import static_path
from halfspace.viscoelastic import ViscoelasticStepper
from vecontact.case import Case, default_case
from vecontact.observables import contact_radius, pull_off_force

E_INF, RATIO, TAU = 1e8, 3.0, 1e-3
#: start of the approach (m) and end of every retract (m): past the jump out
START, H_END = 10e-9, 40e-9


def crack_case(preload: float, speed: float, ratio: float = RATIO, e_inf: float = E_INF,
               hold: bool = False, grid: str = "edge") -> Case:
    """The case of one run (SI): retract from ``preload`` (m) at ``speed`` (m/s).

    ``hold``: the full protocol (approach at 10 um/s from START, hold 50 tau,
    retract); otherwise the drive starts at the preload (relaxed start).
    """
    t_out = (H_END - preload) / speed
    if hold:
        t_in = (START - preload) / 1e-5
        points = [[0.0, START], [t_in, preload], [t_in + 50 * TAU, preload],
                  [t_in + 50 * TAU + t_out, H_END]]
    else:
        points = [[0.0, preload], [t_out, H_END]]
    return default_case().with_overrides({
        "material.E_inf": e_inf, "material.E_0": ratio * e_inf, "material.tau": TAU,
        "drive.points": points, "numerics.grid": grid})


class StepUnderflow(RuntimeError):
    """The stepper's step shrank to nothing (see ``RelaxedStart.solve_step``)."""


class RelaxedStart(ViscoelasticStepper):
    """The stepper started from the relaxed static state at the first h0.

    ``relaxed(h0)`` of the base class is Newton at fixed h0 from an
    undeformed guess, which cannot reach a deep contact; here the static
    E_inf path (halfspace.static, on the stepper's own edge grid) is
    traced from START down to h0, and its state there carries the relaxed
    history ``v_k = c_k q``. Accepted states are kept in ``accepted`` (the
    relaxed start, then each step's through ``run(on_step=...)``).

    A guard for a stepper defect on the edge grid (halfspace.viscoelastic):
    the step-error rejection has no lower bound on
    dt, so where the error estimate does not vanish with dt the step
    shrinks to zero and the run never ends. A step below ``1e-12`` of the
    drive raises :class:`StepUnderflow` instead; the states so far remain.
    """

    def relaxed(self, h0: float) -> CreepState:
        model, num = self.grid.model, self.model.case.numerics
        problem = StepProblem(model, self.c_inf, np.zeros(model.n))
        path = static_path(problem, START / self.model.z0, h0, tol=self.newton_tol,
                           max_iter=self.max_iter, dh0_max=num.max_drive_step / self.model.z0,
                           grid=self.grid if self.grid.kind == "edge" else None)
        ev = path.approach[-1]
        self.accepted = [ev]
        return self.history.relaxed(ev)

    def solve_step(self, state, dt, h0, guess, cache=None, retry=False):
        if dt < 1e-12 * self.t_end:
            raise StepUnderflow(f"step underflow at h0 = {state.ev.h0 * self.model.z0:.4g} m")
        return super().solve_step(state, dt, h0, guess, cache, retry)


def run_relaxed_start(case: Case) -> dict:
    """Pull-off (N) and contact radii (m) of one relaxed-start retract.

    ``stopped``: the step underflow's message, if the run ended on it; the
    pull-off is then kept only if the force has risen again by 1 % of it
    after its minimum (the minimum is behind), else it is NaN.
    """
    grid = build_grid(case)
    model = grid.model
    mat, num, z0, T = case.material, case.numerics, model.z0, model.time_unit
    stepper = RelaxedStart(
        model=model, c0=model.compliance(mat.E_0), ck=model.compliance_unit * mat.creep_amplitudes,
        tauk=mat.taus / T, step_tol=num.step_tol / z0, max_dh0=num.max_drive_step / z0,
        newton_tol=num.newton_tol, max_iter=num.max_iterations, grid=grid)
    tk, hk = case.drive.knots()
    slope = (hk[1] - hk[0]) / (tk[1] - tk[0]) * T / z0
    stepper.t_end = t_end = tk[-1] / T
    stopped = ""
    try:
        stepper.run(lambda t: hk[0] / z0 + slope * t, lambda t: slope, np.array([t_end]),
                    np.array([]), hk[0] / z0, to_si_time=T, to_si_length=z0,
                    on_step=lambda record: stepper.accepted.append(record.ev))
    except StepUnderflow as exc:
        stopped = str(exc)
    states = stepper.accepted
    force = np.array([ev.force for ev in states]) * model.force_unit
    radius = np.array([contact_radius(ev.model.r * model.ell, ev.gap[None, :] * z0, z0)[0]
                       for ev in states])
    i = int(np.argmin(force))
    pull = -float(force[i])
    if stopped and force[-1] - force[i] < 0.01 * pull:
        pull = float("nan")
    return {"pull_off": pull, "a_hold": float(radius[0]), "a_pull": float(radius[i]),
            "h0_pull": float(states[i].h0 * z0), "steps": len(states), "stopped": stopped}


def relaxed_pull_off(e_inf: float = E_INF) -> float:
    """The static E_inf pull-off (N): the reference of the enhancement."""
    case = default_case().with_overrides({
        "material.E": e_inf, "drive.kind": "static", "drive.start": START, "drive.turn": -20e-9,
        "numerics.grid": "edge"})
    return pull_off_force(halfspace.solve(case))


#: parameter sets: (E_inf Pa, grid, preloads m, speeds m/s)
SETS = {
    # Tabor mu 2.7 relaxed, 1.3 at E_0: cheap on the fixed graded grid
    "stiff": (1e9, "graded", (0.0, -5e-9, -15e-9), (1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)),
    # mu 12.7 relaxed, 6.1 at E_0: JKR-like at both moduli, on the edge grid
    "soft": (1e8, "edge", (-4e-9, -10e-9), (1e-6, 1e-5, 1e-4, 1e-3)),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=sorted(SETS), default="stiff")
    parser.add_argument("--full-protocol", action="store_true",
                        help="also one approach + 50 tau hold + retract through halfspace.solve")
    args = parser.parse_args()
    e_inf, grid, preloads, speeds = SETS[args.set]
    ref = relaxed_pull_off(e_inf)
    jkr = 1.5 * math.pi * default_case().radius * default_case().work_of_adhesion
    print(f"E_inf = {e_inf:g} Pa, E_0 = {RATIO:g} E_inf, tau = {TAU:g} s, grid {grid}; relaxed "
          f"pull-off {ref * 1e9:.2f} nN = {ref / jkr:.4f} x 1.5 pi R gamma; crack limit "
          f"E_0/E_inf = {RATIO:g}")
    print(f"{'h0_p nm':>8} {'V m/s':>8} {'V tau nm':>9} {'pull nN':>9} {'/relaxed':>9} "
          f"{'a_hold nm':>9} {'a_pull nm':>9} {'h0_pull':>8} {'steps':>6} {'wall s':>7}")
    for preload in preloads:
        for speed in speeds:
            w = time.perf_counter()
            out = run_relaxed_start(crack_case(preload, speed, e_inf=e_inf, grid=grid))
            wall = time.perf_counter() - w
            print(f"{preload * 1e9:>8.1f} {speed:>8.0e} {speed * TAU * 1e9:>9.3g} "
                  f"{out['pull_off'] * 1e9:>9.2f} {out['pull_off'] / ref:>9.4f} "
                  f"{out['a_hold'] * 1e9:>9.1f} {out['a_pull'] * 1e9:>9.1f} "
                  f"{out['h0_pull'] * 1e9:>8.2f} {out['steps']:>6} {wall:>7.1f}  {out['stopped']}",
                  flush=True)
    if args.full_protocol:
        preload, speed = preloads[-1], 1e-4
        w = time.perf_counter()
        res = halfspace.solve(crack_case(preload, speed, e_inf=e_inf, grid=grid, hold=True))
        print(f"full protocol (approach 10 um/s, hold 50 tau) h0_p = {preload * 1e9:g} nm, "
              f"V = {speed:g} m/s: pull-off {pull_off_force(res) * 1e9:.2f} nN = "
              f"{pull_off_force(res) / ref:.4f} x relaxed, {len(res)} steps, "
              f"{time.perf_counter() - w:.1f} s")


if __name__ == "__main__":
    main()
