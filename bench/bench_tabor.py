"""Benchmark of the half-space solver at large Tabor parameter (not a test).

Run: ``python bench/bench_tabor.py [--quick] [--viscoelastic]``

1. Static elastic pull-off / (1.5 pi R gamma) against the Tabor parameter
   (docs/model.md §8 case 3 geometry, A = 1e-19 J, the modulus varied), with the
   Maugis-Dugdale value at lambda = 1.16 mu, the jumps, the grid (fixed or
   edge-following), node count, continuation points, wall time and peak
   memory.
2. With ``--viscoelastic`` (or ``--viscoelastic-only``): case 3 with
   E_0 = 10 E_inf at 1 um/s for Tabor mu 0.6 to 270 (E_inf = 1e10 to 1e6)
   and for R = 1 mm at E_inf = 1e9: nodes, steps, rejected steps, time per
   step, grid moves, remeshes, kernel builds, wall time, peak memory (each
   row in its own process), pull-off and pull-off / static JKR.

All runs happen one after the other.
"""

from __future__ import annotations

import argparse
import math
import resource
import subprocess
import sys
import time

import halfspace
from forces.maugis_dugdale import MAUGIS_PER_TABOR, md_pull_off_ratio
from vecontact.case import default_case
from vecontact.observables import pull_off_force

R, Z0, A = 10e-6, 0.5e-9, 1e-19
GAMMA = A / (16 * math.pi * Z0**2)


def tabor(modulus: float) -> float:
    return (R * GAMMA**2 / ((modulus / 2) ** 2 * Z0**3)) ** (1 / 3)


def modulus_at(mu: float) -> float:
    return 2 * math.sqrt(R * GAMMA**2 / (mu**3 * Z0**3))


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def static_row(mu: float) -> None:
    E = modulus_at(mu)
    scale = (math.pi**2 * GAMMA**2 * R / (E / 2) ** 2) ** (1 / 3)
    case = default_case().with_overrides({
        "material.E": E, "drive.kind": "static", "drive.turn": -4e-9,
        "drive.start": max(10e-9, 1.5 * scale + 4e-9)})
    w = time.perf_counter()
    res = halfspace.solve(case)
    wall = time.perf_counter() - w
    value = pull_off_force(res) / (1.5 * math.pi * R * GAMMA)
    md = md_pull_off_ratio(MAUGIS_PER_TABOR * mu)
    jumps = " ".join(f"{j.kind}@{j.h0 * 1e9:.2f}" for j in res.jumps)
    d = res.diagnostics
    print(f"{mu:>6.2f} {E:>9.3g} {value:>10.7f} {md:>9.5f} {res.settings.get('grid', 'fixed'):>6} "
          f"{res.settings['n_points']:>5} {d.get('n_continuation_points', 0):>6} "
          f"{d.get('n_kernel_builds', 1):>6} {wall:>7.1f} {rss_mb():>7.0f}  {jumps}", flush=True)


#: viscoelastic rows: (E_inf Pa, R m); E_0 = 10 E_inf; Tabor mu (relaxed) 0.6 to 270
VISCOELASTIC = ((1e10, R), (1e9, R), (1e8, R), (3e7, R), (1e7, R), (3e6, R), (1e6, R),
                (1e9, 1e-3))
VISCOELASTIC_QUICK = ((1e9, R), (1e8, R), (1e9, 1e-3))
VISCOELASTIC_HEADER = (f"{'mu':>6} {'E_inf':>9} {'R m':>7} {'grid':>6} {'N':>5} {'steps':>6} "
                       f"{'rej':>5} {'ms/step':>8} {'moves':>6} {'remesh':>6} {'builds':>6} "
                       f"{'wall s':>7} {'RSS MB':>7} {'pull nN':>11} {'F/JKR':>7}")


def viscoelastic_row(E_inf: float, radius: float) -> None:
    """One loop of case 3 with E_0 = 10 E_inf (run in a fresh process: its own peak RSS).

    ``F/JKR`` is the pull-off (the least force of the loop; at mu >~ 100
    the 10 nm triangle never leaves contact) over the static JKR value
    1.5 pi R gamma.
    """
    case = default_case().with_overrides({"material.E_inf": E_inf, "material.E_0": 10 * E_inf,
                                          "geometry.radius": radius})
    w = time.perf_counter()
    res = halfspace.solve(case)
    wall = time.perf_counter() - w
    d = res.diagnostics
    mu = (radius * GAMMA**2 / ((E_inf / 2) ** 2 * Z0**3)) ** (1 / 3)
    pull = pull_off_force(res)
    print(f"{mu:>6.1f} {E_inf:>9.3g} {radius:>7.0e} {res.settings.get('grid', 'fixed'):>6} "
          f"{res.settings['n_points']:>5} {len(res):>6} {d.get('n_rejected', 0):>5} "
          f"{1e3 * wall / len(res):>8.2f} {d.get('n_grid_moves', 0):>6} "
          f"{d.get('n_remeshes', 0):>6} {d.get('n_kernel_builds', 1):>6} {wall:>7.1f} "
          f"{rss_mb():>7.0f} {pull * 1e9:>11.2f} {pull / (1.5 * math.pi * radius * GAMMA):>7.4f}",
          flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="mu <= 60 only")
    parser.add_argument("--viscoelastic", action="store_true", help="also the case 3 loops")
    parser.add_argument("--viscoelastic-only", action="store_true", help="only the case 3 loops")
    parser.add_argument("--row", nargs=2, type=float, metavar=("E_INF", "R"),
                        help=argparse.SUPPRESS)  # one viscoelastic row (child process)
    args = parser.parse_args()
    if args.row:
        viscoelastic_row(*args.row)
        return
    if not args.viscoelastic_only:
        print("static elastic pull-off vs Tabor mu (R = 10 um, A = 1e-19 J):")
        print(f"{'mu':>6} {'E Pa':>9} {'F/JKR':>10} {'MD':>9} {'grid':>6} {'N':>5} "
              f"{'points':>6} {'builds':>6} {'wall s':>7} {'RSS MB':>7}  jumps (h0 nm)")
        mus = (0.1, 0.3, 1.0, 2.7, 12.7, 59.0) if args.quick else (
            0.1, 0.3, 1.0, 2.7, 5.0, 12.7, 30.0, 59.0, 120.0, 270.0, 300.0)
        for mu in mus:
            static_row(mu)
    if args.viscoelastic or args.viscoelastic_only:
        print("\ncase 3, E_0 = 10 E_inf, 1 um/s, triangle 10 -> -10 -> 10 nm "
              "(one process per row):")
        print(VISCOELASTIC_HEADER, flush=True)
        for E_inf, radius in VISCOELASTIC_QUICK if args.quick else VISCOELASTIC:
            subprocess.run([sys.executable, __file__, "--row", repr(E_inf), repr(radius)],
                           check=True)


if __name__ == "__main__":
    main()
