"""Benchmark: the full thickness study (docs/compare.md) with its FEM points, timed.

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_thickness.py [--no-fem] [--out DIR]``.
Case 3 (the default case) on bonded nu = 0.3 layers at the default chi
(13 half-space layer runs, one half-space run, the FEM layer body at
chi = 0.25 and 1). Prints the table, the error laws and the time (budget:
10 minutes on the 2 shared cores); writes thickness.csv/.json/.png.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from compare.runner import RunCache, load_solver
from compare.studies import thickness, write_study

BUDGET_S = 600.0
SHOWN = ("apparent_E", "dimitriadis_apparent_E", "pull_off", "dissipation", "max_contact_radius",
         "fem_apparent_E", "fem_pull_off", "fem_dissipation", "fem_max_contact_radius")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--no-fem", action="store_true", help="the half-space runs only")
    parser.add_argument("--out", help="output folder (default: a temporary one)")
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="bench-thickness-")
    solvers = {"halfspace": load_solver("halfspace")}
    if not args.no_fem:
        solvers["fem"] = load_solver("fem")
    cache = RunCache(solvers)
    started, cpu = time.perf_counter(), time.process_time()
    study = thickness(cache=cache, **({"fem_chis": ()} if args.no_fem else {}))
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    write_study(study, out)
    print("| t (nm) | chi | a/t | " + " | ".join(SHOWN) + " |")
    print("|---" * (3 + len(SHOWN)) + "|")
    for r in study.rows:
        cells = ["-" if r.get(k) is None else f"{100 * r[k]:+.3g} %" for k in SHOWN]
        print(f"| {r['thickness_m'] * 1e9:.0f} | {r['chi']:.3g} | {r['a_over_t']:.3g} | "
              + " | ".join(cells) + " |")
    for note in study.notes + [f"failed: {f}" for f in study.failures]:
        print(f"  {note}")
    print(f"total: {wall:.1f} s wall, {cpu:.1f} s CPU ({cache.n_runs} runs; budget "
          f"{BUDGET_S:.0f} s: {'ok' if wall < BUDGET_S else 'OVER'})")
    print(f"output: {out}")


if __name__ == "__main__":
    main()
