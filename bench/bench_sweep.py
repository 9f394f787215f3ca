r"""Benchmark of ``vecontact sweep``: the docs/model.md §8 case 7 sweep on 1 and 2 workers.

Runs the 36-case grid of case 7 (A = 1, 5, 10 x 1e-20 J x 12 speeds from
0.01 to 100 um/s, triangle 10 nm -> -10 nm -> 10 nm) into fresh folders
with the process pool and with a Dask LocalCluster, on 1 and 2 workers,
and prints the wall time, the speed-up from 1 to 2 workers and the
overhead per case::

    overhead per case = (wall time x workers - sum of case times) / cases

which counts start-up, scheduling, result transfer, writing the records
and the idle tail; it is split into the start-up (pool or cluster) and
the steady per-case cost after the first case of every worker. A
second, tiny sweep (cases of ~10 ms) isolates the per-case cost of each
path. ``--accuracy`` compares a few cases of the
``--set`` settings against the default numerics.

Usage::

    python bench/bench_sweep.py                      # default numerics
    python bench/bench_sweep.py --set numerics.step_tol=1e-11 --accuracy
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import tempfile
import time
from pathlib import Path

from sweep.execute import DaskExecutor, ProcessExecutor, SerialExecutor
from sweep.runner import run_sweep
from sweep.spec import parse_sweep
from vecontact.cli import parse_assignment

CASE7_GRID = {"forces.hamaker": [1e-20, 5e-20, 1e-19], "drive.speed": {"logspace": [1e-8, 1e-4, 12]}}
#: cases of ~10 ms: a short precontact triangle on a coarse grid
TINY = {"drive.turn": 9e-9, "numerics.dr": 2e-8}


def case7(common: dict, *, static: bool = False):
    """The case 7 spec: the 36-point grid (and the 3 static references)."""
    cases = [{"forces.hamaker": a, "drive.kind": "static"} for a in CASE7_GRID["forces.hamaker"]]
    return parse_sweep({"set": common, "grid": CASE7_GRID, "cases": cases if static else []})


def measure(spec, executor, label: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0, epoch0 = time.perf_counter(), time.time()
        report = run_sweep(spec, Path(tmp) / "out", executor=executor)
        wall = time.perf_counter() - t0
        import json

        records = [json.loads(p.read_text()) for p in (Path(tmp) / "out" / "records").glob("*.json")]
    finished = sorted(records, key=lambda r: r["finished_at"])
    stamps = [datetime.datetime.fromisoformat(r["finished_at"]).timestamp() for r in finished]
    w = executor.workers
    startup = stamps[0] - epoch0 - finished[0]["elapsed_s"]  # pool / cluster start
    later = sum(r["elapsed_s"] for r in finished[w:])
    steady = ((stamps[-1] - stamps[w - 1]) * w - later) / max(1, len(finished) - w)
    busy = sum(r["elapsed_s"] or 0.0 for r in records)
    cpu = sum(r.get("cpu_s") or 0.0 for r in records)
    n = len(records)
    overhead = (wall * executor.workers - busy) / n
    row = {"label": label, "workers": executor.workers, "cases": n, "ok": report.n_ok,
           "failed": report.n_failed, "wall_s": wall, "busy_s": busy, "cpu_s": cpu, "overhead_s": overhead,
           "startup_s": startup, "steady_overhead_s": steady}
    print(f"  {label:<22} {executor.workers:>2} workers  {n:>3} cases ({report.n_failed} failed)  "
          f"wall {wall:7.2f} s  case times {busy:7.2f} s (CPU {cpu:7.2f} s)  "
          f"overhead/case {overhead * 1e3:6.1f} ms (start-up {startup:.2f} s, then "
          f"{steady * 1e3:.1f} ms/case)  [load {os.getloadavg()[0]:.1f}]",
          flush=True)
    return row


def executors(kinds: list[str], workers: int):
    for kind in kinds:
        if kind == "serial":
            if workers == 1:
                yield "serial", SerialExecutor()
        elif kind == "processes":
            yield "process pool", ProcessExecutor(workers)
        elif kind == "dask":
            yield "dask LocalCluster", DaskExecutor(workers)


def accuracy(common: dict, n: int = 6) -> None:
    """Relative difference of a few cases at ``common`` vs the default numerics."""
    from vecontact.observables import summary
    from vecontact.run import run_case

    spec = case7({})
    fast = case7(common)
    picks = list(range(0, 36, max(1, 36 // n)))[:n]
    print(f"\naccuracy of {common} vs default numerics ({len(picks)} cases):")
    for i in picks:
        try:
            ref, got = (summary(run_case(s.points[i].case)) for s in (spec, fast))
        except Exception as exc:  # a failing case is reported, not fatal
            print(f"  {spec.points[i].label:<45} failed: {exc}")
            continue
        rel = {k: abs(got[k] / ref[k] - 1) for k in ("pull_off_force_N", "dissipated_energy_J")
               if ref[k] and got[k] is not None}
        print(f"  {spec.points[i].label:<45} pull-off {rel.get('pull_off_force_N', float('nan')):.2e}"
              f"  loop area {rel.get('dissipated_energy_J', float('nan')):.2e}  "
              f"time {ref['wall_time_s']:.2f} -> {got['wall_time_s']:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--executors", default="serial,processes,dask")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--static", action="store_true", help="include the 3 static references")
    parser.add_argument("--accuracy", action="store_true")
    parser.add_argument("--no-tiny", action="store_true")
    args = parser.parse_args()
    common = dict(parse_assignment(s) for s in args.set)
    kinds = args.executors.split(",")
    workers = [int(w) for w in args.workers.split(",")]
    spec = case7(common, static=args.static)
    print(f"case 7 sweep: {len(spec.points)} cases, settings {common or 'default numerics'}")
    rows = [measure(spec, ex, label) for w in workers for label, ex in executors(kinds, w)]
    for label in {r["label"] for r in rows}:
        by_w = {r["workers"]: r["wall_s"] for r in rows if r["label"] == label}
        if 1 in by_w and 2 in by_w:
            print(f"  scaling {label}: 1 -> 2 workers speed-up {by_w[1] / by_w[2]:.2f}x")
    if not args.no_tiny:
        tiny = parse_sweep({"set": {**common, **TINY},
                            "grid": {"drive.speed": {"logspace": [1e-7, 1e-5, 40]}}})
        print(f"\ntiny sweep: {len(tiny.points)} cases of ~10 ms (per-case cost of each path)")
        tiny_rows = [measure(tiny, ex, label) for w in workers for label, ex in executors(kinds, w)]
        mean_case = statistics.mean(r["busy_s"] / r["cases"] for r in tiny_rows)
        print(f"  mean case time {mean_case * 1e3:.1f} ms")
    if args.accuracy and common:
        accuracy(common)


if __name__ == "__main__":
    main()
