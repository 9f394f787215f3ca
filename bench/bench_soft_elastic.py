"""Benchmark: an elastic body on a timed drive at a large Tabor parameter, against its static curve.

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_soft_elastic.py [--moduli 1e7,1e6]``.
Case 3 geometry (R = 10 um, A = 1e-19 J, z0 = 0.5 nm) with an elastic E:
a triangle from 20 nm to -2 nm at 1 um/s retracting until separated, and
the static curve of the same drive (the baseline, traced in the contact
radius). Time plays no role for an elastic body, so the two must agree;
the timed run's large soft contact is stepped by pinned-edge solves
(docs/halfspace.md). Prints per modulus: the Tabor parameter, steps and
pinned steps, wall times and their ratio, pull-off / JKR and the jump-out
h0 of both.
"""

from __future__ import annotations

import argparse
import time

import halfspace
from forces import jkr_pull_off, tabor_parameter
from vecontact.case import Case
from vecontact.observables import pull_off_force


def soft_case(E: float, drive: dict) -> Case:
    return Case.from_dict({"geometry": {"radius": 10e-6}, "forces": {"hamaker": 1e-19, "z0": 0.5e-9},
                           "material": {"E": E}, "drive": drive})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--moduli", default="1e7,1e6", help="elastic moduli E, Pa (comma-separated)")
    args = parser.parse_args()
    drive = {"start": 20e-9, "turn": -2e-9, "retract": "until_separated"}
    print("| E (Pa) | Tabor | steps (pinned) | timed (s) | static (s) | ratio | pull-off / JKR timed,"
          " static | jump out (nm) timed, static |")
    print("|---|---|---|---|---|---|---|---|")
    for E in (float(x) for x in args.moduli.split(",")):
        runs = {}
        for kind, extra in (("timed", {"kind": "triangle", "speed": 1e-6}), ("static", {"kind": "static"})):
            case = soft_case(E, {**drive, **extra})
            started = time.perf_counter()
            result = halfspace.solve(case)
            runs[kind] = (result, time.perf_counter() - started)
        (timed, t_timed), (static, t_static) = runs["timed"], runs["static"]
        jkr = jkr_pull_off(case.radius, case.work_of_adhesion)
        out = [next((j.h0 for j in r.jumps if j.kind == "out"), float("nan")) * 1e9 for r in (timed, static)]
        mu = tabor_parameter(case.radius, case.forces.hamaker, case.forces.z0, E)
        print(f"| {E:.0e} | {mu:.0f} | {len(timed.t)} ({timed.diagnostics.get('n_pinned_steps', 0)}) | "
              f"{t_timed:.2f} | {t_static:.2f} | {t_timed / t_static:.2f} | "
              f"{pull_off_force(timed) / jkr:.5f}, {pull_off_force(static) / jkr:.5f} | "
              f"{out[0]:.3f}, {out[1]:.3f} |")


if __name__ == "__main__":
    main()
