"""``vecontact compare`` and ``vecontact figures`` (docs/interface.md).

- ``vecontact compare [CASE] [--out DIR] [--study NAME ...] [--reduced]``:
  both solvers on the case, the studies, ``report.md``/``report.html``;
  prints the verdict table. Without ``--study``: the case and the
  half-space grid/step convergence; the FEM studies (many FEM runs each)
  run by name or with ``--study all``.
- ``vecontact figures [--out DIR] [--only N ...] [--reduced] [--fem]``:
  the seven figures of docs/model.md §8 (CSV + PNG).

Exit status 1 when a needed solver is unavailable or a run failed (the
outputs that could be made are written first).
"""

from __future__ import annotations

import argparse
import time

from compare.runner import RunCache, load_solver
from vecontact.cli import (
    add_case_arguments,
    add_command,
    add_output_argument,
    add_report_arguments,
    case_from_args,
    progress_for,
)
from vecontact.errors import SolverError

__all__ = ["register"]

STUDY_NAMES = ("finite_size", "poisson_holder", "relaxation", "convergence", "thickness")


def _compare(args: argparse.Namespace) -> int:
    # the pipeline on use: every ``vecontact`` command imports this module to register
    from compare.pipeline import DEFAULT_SETTINGS, DEFAULT_STUDIES, run_compare
    from compare.report import format_verdicts

    case = case_from_args(args)
    chosen = tuple(dict.fromkeys(args.study or ()))
    settings = {}
    if not chosen:  # plain `vecontact compare`: the case and the half-space convergence
        studies, settings = DEFAULT_STUDIES, DEFAULT_SETTINGS
    elif "all" in chosen:
        studies = STUDY_NAMES
    else:
        studies = tuple(s for s in chosen if s != "none")
    started = time.perf_counter()
    update, close = progress_for(args, "compare")
    done = {"n": 0}

    def on_run(solver, case, result):
        done["n"] += 1
        if update is not None:
            update(min(0.95, done["n"] / 40))

    try:
        run = run_compare(case, args.out, studies=studies, include_case=not args.no_case,
                          cache=RunCache(on_run=on_run), reduced=args.reduced,
                          plots=not args.no_plots, settings=settings)
    finally:
        close()
    if not args.quiet:
        print(format_verdicts(run.verdicts))
        for note in run.notes:
            print(f"  note: {note}")
        for f in run.failures:
            print(f"  failed: {f}")
        print(f"  report    {args.out}/report.md, {args.out}/report.html "
              f"({time.perf_counter() - started:.1f} s)")
    if run.fem_missing:
        raise SolverError(f"{run.fem_missing}; the report has the half-space parts only")
    if run.failures:
        raise SolverError(f"{len(run.failures)} run(s) failed, the report lists them: "
                          + "; ".join(run.failures))
    return 0


def _figures(args: argparse.Namespace) -> int:
    from compare.figures import make_figures  # on use, as in _compare

    started = time.perf_counter()
    update, close = progress_for(args, "figures")
    cache = RunCache() if args.fem else RunCache({"halfspace": load_solver("halfspace")})
    try:
        done = make_figures(args.out, only=args.only, reduced=args.reduced, cache=cache,
                            fem=args.fem, plots=not args.no_plots, progress=update)
    finally:
        close()
    notes = [f"figure {n}: {note}" for n, (data, _) in done.items() for note in data.notes]
    if not args.quiet:
        for n, (data, seconds) in done.items():
            print(f"  figure {n}  {seconds:6.1f} s  {len(data.series):3d} series  "
                  f"{args.out}/figure_{n}.png, .csv")
        for note in notes:
            print(f"  note: {note}")
        print(f"  total     {time.perf_counter() - started:6.1f} s ({cache.n_runs} runs)")
    failed = [n for n in notes if "failed" in n]
    if failed:
        raise SolverError(f"{len(failed)} run(s) failed, their curves are missing: " + "; ".join(failed))
    return 0


def register(subparsers) -> None:
    p = add_command(
        subparsers, "compare", _compare,
        help="half-space vs FEM: errors, studies, report",
        description="Run both solvers on a case (default: docs/model.md §8 case 3 at 1 um/s) and the "
        "studies of the half-space error; write report.md/report.html and print the verdicts.",
    )
    add_case_arguments(p, out_default="vecontact-out/compare")
    p.add_argument("--study", action="append", choices=(*STUDY_NAMES, "all", "none"),
                   help="run this study with its defaults (repeatable; 'all': every study; "
                   "'none': the case only). Default: the case and the half-space convergence")
    p.add_argument("--no-case", action="store_true", help="skip the comparison on the case itself")
    p.add_argument("--reduced", action="store_true", help="fewer variants per study (quick look)")

    f = add_command(
        subparsers, "figures", _figures,
        help="the seven published figures (docs/model.md §8)",
        description="Compute the seven figures of docs/model.md §8 with the half-space solver "
        "and write figure_N.png and figure_N.csv.",
    )
    add_output_argument(f, default="vecontact-out/figures")
    f.add_argument("--only", type=int, action="append", choices=range(1, 8), metavar="N",
                   help="only figure N (repeatable)")
    f.add_argument("--reduced", action="store_true", help="fewer speeds, looser tolerance (quick look)")
    f.add_argument("--fem", action="store_true", help="add the cheap FEM points (needs the FEM)")
    add_report_arguments(f, plots="CSV only")
