"""The ``vecontact fem`` subcommand (registered by :mod:`vecontact.cli`)."""

from __future__ import annotations

import argparse
import sys

__all__ = ["register"]


def register(subparsers) -> None:
    from vecontact.case import FemSettings
    from vecontact.cli import add_case_arguments, add_output_argument

    p = subparsers.add_parser("fem", help="finite-element model of a finite sphere (audit)")
    add_case_arguments(p, out_default="vecontact-out-fem")
    add_output_argument(p, "--vtk", metavar="DIR",
                        help="write a ParaView time series (.pvd of .vtu) here")
    p.add_argument("--vtk-every", type=int, default=10, metavar="N",
                   help="write every N-th step (default %(default)s; 0 = only --vtk-at)")
    p.add_argument("--vtk-at", type=float, action="append", default=[], metavar="H0",
                   help="also write the steps at this nominal separation, m (repeatable)")
    p.add_argument("--vtk-3d", action="store_true", help="also write 3-D revolved surfaces")
    p.add_argument("--no-png", action="store_true", help="no contact_max_load.png / contact_pull_off.png")
    p.add_argument("--method", choices=FemSettings.METHODS, help="step solver (fem.method)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from fem.solver import solve
    from vecontact.cli import case_from_args, progress_for
    from vecontact.errors import CaseError
    from vecontact.io import write_outputs
    from vecontact.table import format_summary

    extra = {"fem.method": args.method} if args.method else {}
    case = case_from_args(args, extra)
    if args.vtk_every < 0:
        raise CaseError("--vtk-every", "must be >= 0")
    series = None
    if args.vtk:
        from fem.vtk import VtkSeries

        series = VtkSeries(args.vtk, every=args.vtk_every, at_h0=tuple(args.vtk_at),
                           revolve=args.vtk_3d, png=not args.no_png, drive=case.drive)
    update, close = progress_for(args, "fem")
    try:
        result = solve(case, progress=update, on_step=series, extra_h0=tuple(args.vtk_at))
    except BaseException:
        if series is not None:
            series.abort()
        raise
    finally:
        close()
    if series is not None:
        pvd = series.close()
    out = write_outputs(result, args.out, plots=not args.no_plots)
    if not args.quiet:
        print(format_summary(result))
        print(f"  outputs             {out}")
        if series is not None:
            print(f"  vtk series          {pvd}")
    sys.stdout.flush()
    return 0
