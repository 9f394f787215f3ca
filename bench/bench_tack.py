"""The tack (crack-limit) protocol at several Tabor parameters (not a test).

Run: ``python bench/bench_tack.py [--mu 2.7 12.7 59 273] [--phase full|approach]
[--tol-factor F] [--max-cpu S]``

Protocol: docs/model.md §8 case 3 geometry and force law (R = 10 um,
A = 1e-19 J, z0 = 0.5 nm), a standard linear solid with E_0 = 10 E_inf and
tau = 1 ms; E_inf sets the relaxed Tabor parameter (1e9, 1e8, 1e7, 1e6 Pa:
mu 2.7, 12.7, 59, 273). The drive (``drive.kind = "path"``): a slow
approach from 10 nm to -160 nm in 17 s (10 nm/s, the contact forms at the
relaxed modulus), a hold of 50 tau, and a fast retract to 1.84 um in 2 ms
(about 1 mm/s, V tau = 1 um: the tip answers with E_0). ``--phase
approach`` stops after the hold. The crack limit of the pull-off over the
relaxed JKR value ``1.5 pi R w`` is E_0/E_inf = 10.

Each row runs in its own process (peak memory per row) through
``halfspace.solve`` and ``vecontact.io.write_outputs`` (summary,
trajectory, profiles and plots into a temporary folder), with one BLAS
thread (as ``vecontact run``). Printed per row: steps (rejected), Newton
iterations, solve CPU and wall time, output CPU time, peak RSS (of the row,
and at the end of the solve), contact radius at the end of the hold and
pull-off / JKR. ``--tol-factor F``
divides ``step_tol`` and ``max_drive_step`` by F (the step-convergence
check). ``--max-cpu S`` ends a row after S s of CPU (reported as not
finished): the high-mu rows do not finish today.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time

#: relaxed Tabor parameter -> E_inf (Pa), case 3 geometry
E_INF = {2.7: 1e9, 12.7: 1e8, 59.0: 1e7, 273.0: 1e6}
RATIO, TAU = 10.0, 1e-3
#: (t s, h0 m): approach at 10 nm/s, hold 50 tau, retract at ~1 mm/s
APPROACH = [[0.0, 10e-9], [17.0, -160e-9], [17.05, -160e-9]]
RETRACT = [[17.052, 1.84e-6]]
T_HOLD_END = APPROACH[-1][0]


def run_row(mu: float, phase: str, tol_factor: float) -> dict:
    """One protocol run in this process; the numbers of its row."""
    from threadpoolctl import threadpool_limits

    import halfspace
    from forces import jkr_pull_off
    from vecontact.case import default_case
    from vecontact.io import write_outputs
    from vecontact.observables import pull_off_force

    e_inf = E_INF[mu]
    base = default_case()
    points = APPROACH + (RETRACT if phase == "full" else [])
    case = base.with_overrides({
        "material.E_inf": e_inf, "material.E_0": RATIO * e_inf, "material.tau": TAU,
        "drive.kind": "path", "drive.points": points,
        "numerics.step_tol": base.numerics.step_tol / tol_factor,
        "numerics.max_drive_step": base.numerics.max_drive_step / tol_factor})
    cpu, wall = time.process_time(), time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        res = halfspace.solve(case)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    solve_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out_cpu = time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        write_outputs(res, folder)
    out_cpu = time.process_time() - out_cpu
    i_hold = int(abs(res.t - T_HOLD_END).argmin())
    pull = pull_off_force(res)
    jkr = jkr_pull_off(case.radius, case.work_of_adhesion)
    d = res.diagnostics
    return {"mu": mu, "steps": len(res), "rejected": d.get("n_rejected"),
            "newton": d.get("n_newton"), "solve_cpu": cpu, "solve_wall": wall,
            "output_cpu": out_cpu, "a_hold": float(res.contact_radius[i_hold]),
            "pull_over_jkr": None if pull is None else pull / jkr,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "solve_rss_mb": solve_rss}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mu", type=float, nargs="+", default=sorted(E_INF),
                        choices=sorted(E_INF))
    parser.add_argument("--phase", choices=("full", "approach"), default="full")
    parser.add_argument("--tol-factor", type=float, default=1.0)
    parser.add_argument("--max-cpu", type=float, default=600.0)
    parser.add_argument("--row", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.row:  # the child process of one row
        print(json.dumps(run_row(args.mu[0], args.phase, args.tol_factor)))
        return
    print(f"tack protocol, phase {args.phase}, E_0/E_inf = {RATIO:g}, tau = {TAU:g} s, step "
          f"tolerances / {args.tol_factor:g}; CPU limit {args.max_cpu:g} s per row")
    print(f"{'mu':>6} {'steps':>7} {'rej':>5} {'newton':>8} {'solve cpu s':>11} "
          f"{'wall s':>7} {'output s':>8} {'RSS MB':>7} {'solve':>6} {'a_hold um':>10} {'pull/JKR':>9}")
    for mu in args.mu:
        limit = int(math.ceil(args.max_cpu))

        def cap(limit=limit) -> None:
            resource.setrlimit(resource.RLIMIT_CPU, (limit, limit + 5))

        cmd = [sys.executable, __file__, "--row", "--mu", str(mu), "--phase", args.phase,
               "--tol-factor", str(args.tol_factor)]
        done = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=cap)
        if done.returncode != 0:
            why = (f"not finished within {limit} s CPU" if done.returncode < 0
                   else done.stderr.strip().splitlines()[-1])
            print(f"{mu:>6g}  {why}", flush=True)
            continue
        r = json.loads(done.stdout.strip().splitlines()[-1])
        pull = "-" if r["pull_over_jkr"] is None else f"{r['pull_over_jkr']:.4f}"
        print(f"{mu:>6g} {r['steps']:>7} {r['rejected']:>5} {r['newton']:>8} "
              f"{r['solve_cpu']:>11.1f} {r['solve_wall']:>7.1f} {r['output_cpu']:>8.2f} "
              f"{r['rss_mb']:>7.0f} {r['solve_rss_mb']:>6.0f} {r['a_hold'] * 1e6:>10.6f} {pull:>9}",
              flush=True)


if __name__ == "__main__":
    main()
