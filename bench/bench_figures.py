"""Benchmark: time `vecontact figures` (all seven, full resolution).

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_figures.py [--reduced] [--out DIR]``.
Prints the time per figure and in total (budget: 120 s for the full set).
"""

from __future__ import annotations

import argparse
import tempfile
import time

from compare.figures import make_figures
from compare.runner import RunCache, load_solver

BUDGET_S = 120.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--reduced", action="store_true", help="the CI-sized figures")
    parser.add_argument("--out", help="output folder (default: a temporary one)")
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="bench-figures-")
    cache = RunCache({"halfspace": load_solver("halfspace")})
    started = time.perf_counter()
    done = make_figures(out, reduced=args.reduced, cache=cache)
    total = time.perf_counter() - started
    for n, (data, seconds) in done.items():
        print(f"figure {n}: {seconds:6.1f} s  {len(data.series):3d} series  "
              f"{'; '.join(data.notes) if data.notes else ''}")
    print(f"total   : {total:6.1f} s  ({cache.n_runs} runs, {cache.wall_time:.1f} s in the solver; "
          f"budget {BUDGET_S:.0f} s{'' if args.reduced else ': ' + ('ok' if total < BUDGET_S else 'OVER')})")
    print(f"output  : {out}")


if __name__ == "__main__":
    main()
