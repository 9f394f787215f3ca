"""``vecontact fit CASE MAPFILE... --map``: the options of force maps and their run.

:func:`add_map_arguments` adds the map options to the ``fit`` command;
:func:`run_map_command` runs a map fit from the parsed arguments (the
single-curve options ``--free``, ``--fix``, ``--bins``, ``--starts``,
``--max-nfev``, ``--window``, ``--full-numerics``, ``--spring-constant``,
``--speed``, ``--workers``, ``--quiet``, ``--no-plots`` keep their
meaning). Exit status 0 when every curve was fitted, 1 when some failed
(they are rows of the table with their reason), 2 for bad input.
"""

from __future__ import annotations

import argparse
import math

from vecontact.errors import CaseError

__all__ = ["add_map_arguments", "check_map_arguments", "run_map_command"]


def add_map_arguments(p: argparse.ArgumentParser) -> None:
    """The force-map options of ``vecontact fit`` (docs/interface.md)."""
    g = p.add_argument_group("force maps (--map)")
    g.add_argument("--map", action="store_true",
                   help="DATA are force-map files (force volume, QI): fit every curve, one row each")
    g.add_argument("--shared", action="append", default=[], metavar="KEY,...",
                   help="keys fitted jointly over the map first, then held for every curve")
    g.add_argument("--shared-curves", type=int, default=8, metavar="N",
                   help="curves of the joint fit of --shared, spread over the map (default: %(default)s)")
    g.add_argument("--sensitivity", type=float, metavar="M_PER_V",
                   help="deflection sensitivity, m/V, for map files that do not record it")
    g.add_argument("--overlays", action="store_true", help="draw each curve's data-and-fit PNG")
    g.add_argument("--executor", choices=("serial", "processes", "dask"),
                   help="where the curves run (default: processes; dask with --scheduler)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler of a running cluster")
    g.add_argument("--rerun-failed", action="store_true", help="fit the failed curves again")


def check_map_arguments(args: argparse.Namespace) -> None:
    """CaseError for a map option without ``--map`` or out of its range."""
    if not args.map:
        for name in ("shared", "sensitivity", "overlays", "executor", "scheduler", "rerun_failed"):
            if getattr(args, name):
                raise CaseError(f"--{name.replace('_', '-')}", "only with --map")
    if args.sensitivity is not None and not (math.isfinite(args.sensitivity) and args.sensitivity > 0):
        raise CaseError("--sensitivity", f"must be > 0; got {args.sensitivity}")
    if args.shared_curves < 1:
        raise CaseError("--shared-curves", f"must be an integer >= 1; got {args.shared_curves}")


def run_map_command(args: argparse.Namespace, case, free: dict, fix: tuple[str, ...]) -> int:
    """Run ``vecontact fit ... --map`` (module docstring); ``case``, ``free`` and ``fix`` as
    read and parsed by the fit command."""
    from fit.map_runner import MapOptions, run_map
    from fit.maps import read_map
    from sweep.cli import executor_from_args, finish_report

    shared = tuple(k.strip() for spec in args.shared for k in spec.split(",") if k.strip())
    maps = [read_map(p, spring_constant=args.spring_constant, sensitivity=args.sensitivity,
                     speed=args.speed) for p in args.data]
    options = MapOptions(
        free=free, shared=shared, shared_curves=args.shared_curves, window=args.window,
        overlays=args.overlays,
        settings={"n_bins": args.bins, "n_starts": args.starts, "max_nfev": args.max_nfev,
                  "coarse": not args.full_numerics, "fix": fix},
    )
    executor = executor_from_args(args)
    report = run_map(maps, case, options, args.out, executor=executor, rerun_failed=args.rerun_failed,
                     progress=not args.quiet, plots=not args.no_plots)
    if not args.quiet:
        if report.shared:
            for k in shared:
                p = report.shared[k]
                print(f"  shared {k:17s} {p['value']:.5g} +- {p['sigma']:.2g}"
                      + ("" if p["identified"] else "   NOT IDENTIFIED"))
        print(f"  curves      {report.n_curves} ({report.n_skipped} already done, {report.n_ran} run)")
    return finish_report(report, report.n_curves, "curves", "fit", executor, args)
