"""``vecontact fit``: case parameters from measured force curves (docs/interface.md)."""

from __future__ import annotations

import argparse
import signal
import sys

from fit.map_cli import add_map_arguments
from vecontact.case import load_case
from vecontact.cli import add_command, add_output_argument, add_report_arguments
from vecontact.errors import CaseError

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from fit.data import approach_only, crop, read_curve
    from fit.engine import FitSettings, fit_curves
    from fit.map_cli import check_map_arguments, run_map_command
    from fit.output import write_fit
    from fit.params import NUISANCE_KEYS, parse_free

    case = load_case(args.case, optional=("drive",))  # each curve is the drive
    free = parse_free(args.free, case)
    fix = tuple(k.strip() for spec in args.fix for k in spec.split(",") if k.strip())
    for key in fix:
        if key not in NUISANCE_KEYS:
            raise CaseError("--fix", f"{key!r} is not a nuisance key; allowed: {', '.join(NUISANCE_KEYS)}")
    for name, value, lo in (("--starts", args.starts, 1), ("--workers", args.workers, 1),
                            ("--bins", args.bins, 4), ("--max-nfev", args.max_nfev, 1)):
        if value is not None and value < lo:
            raise CaseError(name, f"must be an integer >= {lo}; got {value}")
    for name, value in (("--spring-constant", args.spring_constant), ("--speed", args.speed),
                        ("--max-time", args.max_time), ("--run-time-limit", args.run_time_limit)):
        if value is not None and not value > 0:
            raise CaseError(name, f"must be > 0; got {value}")
    check_map_arguments(args)
    if args.map:
        return run_map_command(args, case, free, fix)
    curves = [read_curve(p, spring_constant=args.spring_constant, speed=args.speed) for p in args.data]
    if args.approach_only:
        curves = [approach_only(c) for c in curves]
    if args.window is not None:
        curves = [crop(c, args.window) for c in curves]
    settings = FitSettings(
        n_bins=args.bins, n_starts=args.starts, workers=args.workers, max_nfev=args.max_nfev,
        coarse=not args.full_numerics, per_curve=args.per_curve, fix=fix,
        run_time_limit=args.run_time_limit, max_time=args.max_time, drive=args.drive,
        residual=args.residual, loss=args.loss, contact=args.contact_point,
    )
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(desc="fit: forward runs", unit="run", file=sys.stderr, delay=1.0, leave=False)

    def progress(n: int) -> None:
        if bar is not None:
            bar.update(n - bar.n)

    previous = signal.signal(signal.SIGTERM, _terminate)  # SIGTERM as SIGINT: the fit stops
    try:
        result = fit_curves(case, curves, free, settings, progress=progress)
    finally:
        signal.signal(signal.SIGTERM, previous)
        if bar is not None:
            bar.close()
    header = (f"fitted by vecontact fit from {args.case} and {len(curves)} curve(s):\n"
              + "\n".join(f"  {c.file}" for c in curves)
              + "\nthe [drive] is the case file's; the fit used each curve's measured trajectory")
    record = {**settings.__dict__, "data": args.data, "window_m": args.window}
    out = write_fit(result, args.out, settings=record, header=header, plots=not args.no_plots)
    if not args.quiet:
        for key, p in result.parameters().items():
            flag = "" if p["identified"] else "   NOT IDENTIFIED"
            print(f"  {key:24s} {p['value']:.5g} +- {p['sigma']:.2g}{flag}")
        print(f"  residual rms        {result.residual_rms:.4g} N over {len(curves)} curve(s)")
        print(f"  forward runs        {result.n_forward_runs} in {result.wall_time:.1f} s")
        print(f"  status              {result.status}; optimizer converged: "
              f"{result.optimizer.get('converged')}")
        for w in result.warnings:
            print(f"  warning: {w}")
        print(f"  output              {out}/")
    return 130 if result.status == "interrupted" else 0


def _terminate(signum, frame):
    raise KeyboardInterrupt


def register(subparsers) -> None:
    p = add_command(
        subparsers, "fit", _run,
        help="fit case parameters to measured force curves",
        description="Fit material and surface-force parameters of a case to measured "
        "approach-retract curves (CSV t_s,h0_m|base_m,force_N,segment or AFM files read by "
        "afmformats), jointly over all curves, with the half-space solver driven by each "
        "curve's measured trajectory.",
    )
    p.add_argument("case", help="case file (TOML): fixed parameters and starting values")
    p.add_argument("data", nargs="+",
                   help="measured curves (CSV or AFM instrument files; map files with --map)")
    p.add_argument("--free", action="append", default=[], metavar="KEY[=LO:HI],...",
                   help="free case keys (default: the material and forces.hamaker); "
                   "data.force_offset and data.h0_offset are always free unless --fix")
    p.add_argument("--fix", action="append", default=[], metavar="KEY,...",
                   help="hold nuisance keys (data.force_offset, data.h0_offset) at their estimate; "
                   "data.force_slope and data.drag are free only when given to --free")
    add_output_argument(p, default="vecontact-out")
    p.add_argument("--starts", type=int, default=3, help="starting points (default: %(default)s)")
    p.add_argument("--workers", type=int, help="forward-run processes (default: min(2, CPUs)); with --map: "
                   "curves fitted at once (default: CPU count)")
    p.add_argument("--bins", type=int, default=40, help="resampled points per segment (default: 40)")
    p.add_argument("--max-nfev", type=int, default=30, help="residual evaluations per least-squares run "
                   "(the final fit restarts at most 4 times)")
    p.add_argument("--max-time", type=float, metavar="S",
                   help="wall time for the whole fit, s: then the best point so far is written "
                   "with status 'time limit' (default: none)")
    p.add_argument("--run-time-limit", type=float, default=120.0, metavar="S",
                   help="CPU time per forward run, s: a longer run is a rejected trial point "
                   "(default: %(default)s)")
    p.add_argument("--spring-constant", type=float, help="N/m, for files that do not give it")
    p.add_argument("--speed", type=float, help="drive speed, m/s, for files without time or speed")
    p.add_argument("--window", type=float, metavar="M",
                   help="fit only the samples within M (m) of each curve's deepest h0 (default: all)")
    p.add_argument("--drive", choices=("auto", "base", "h0"), default="h0",
                   help="the forward model's drive: the measured separation h0 = Z + F/k as a "
                   "rigid path (h0, default), the measured base through the cantilever (base), or "
                   "base where the curve has a base position and a spring constant (auto)")
    p.add_argument("--residual", choices=("bins", "samples"), default="bins",
                   help="compare model and data as bin averages with their effective variance "
                   "(bins) or at every measured sample (samples); the quality block judges every "
                   "sample either way (default: %(default)s)")
    p.add_argument("--loss", choices=("soft_l1", "huber", "linear"), default="linear",
                   help="least-squares loss on the residuals; soft_l1 or huber bound what a "
                   "displaced jump costs (default: %(default)s)")
    p.add_argument("--contact-point", choices=("auto", "snap", "onset"), default="auto",
                   help="estimator of the contact point's start: the approach's force minimum "
                   "(snap), the onset of repulsion (onset), or snap where there is a clear "
                   "attractive dip, else onset (auto, default)")
    p.add_argument("--approach-only", action="store_true",
                   help="fit the approach segment alone (as Hertz-type AFM fits do)")
    p.add_argument("--per-curve", action="store_true", help="one baseline and contact offset per curve")
    p.add_argument("--full-numerics", action="store_true",
                   help="run the solver at the case's numerics (default: coarse-but-converged)")
    add_report_arguments(p, plots="skip the overlay PNGs (with --map: the map PNGs)")
    add_map_arguments(p)
