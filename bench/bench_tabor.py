"""Benchmark of the half-space solver at large Tabor parameter (not a test).

Run: ``python bench/bench_tabor.py [--quick] [--viscoelastic]``

1. Static elastic pull-off / (1.5 pi R gamma) against the Tabor parameter
   (docs/model.md §8 case 3 geometry, A = 1e-19 J, the modulus varied), with the
   Maugis-Dugdale value at lambda = 1.16 mu, the jumps, the grid (fixed or
   edge-following), node count, continuation points, wall time and peak
   memory.
2. With ``--viscoelastic``: case 3 with E_0 = 10 E_inf at 1 um/s for
   E_inf = 1e9, 1e8 (and 1e7 unless --quick): time, steps, time per step,
   nodes, grid moves and pull-off.

All runs happen one after the other in this process.
"""

from __future__ import annotations

import argparse
import math
import resource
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
    print(f"{mu:>6.2f} {E:>9.3g} {value:>9.5f} {md:>9.5f} {res.settings.get('grid', 'fixed'):>6} "
          f"{res.settings['n_points']:>5} {d.get('n_continuation_points', 0):>6} "
          f"{d.get('n_kernel_builds', 1):>6} {wall:>7.1f} {rss_mb():>7.0f}  {jumps}", flush=True)


def viscoelastic_row(E_inf: float) -> None:
    case = default_case().with_overrides({"material.E_inf": E_inf, "material.E_0": 10 * E_inf})
    w = time.perf_counter()
    res = halfspace.solve(case)
    wall = time.perf_counter() - w
    d = res.diagnostics
    print(f"{tabor(E_inf):>6.1f} {E_inf:>9.3g} {res.settings.get('grid', 'fixed'):>6} "
          f"{res.settings['n_points']:>5} {len(res):>6} {1e3 * wall / len(res):>8.2f} "
          f"{d.get('n_grid_moves', 0):>6} {wall:>7.1f} {rss_mb():>7.0f} "
          f"{pull_off_force(res) * 1e9:>10.2f} "
          f"{pull_off_force(res) / (1.5 * math.pi * R * GAMMA):>8.4f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="mu <= 60 only")
    parser.add_argument("--viscoelastic", action="store_true", help="also the case 3 loops")
    args = parser.parse_args()
    print("static elastic pull-off vs Tabor mu (R = 10 um, A = 1e-19 J):")
    print(f"{'mu':>6} {'E Pa':>9} {'F/JKR':>9} {'MD':>9} {'grid':>6} {'N':>5} {'points':>6} "
          f"{'builds':>6} {'wall s':>7} {'RSS MB':>7}  jumps (h0 nm)")
    mus = (0.1, 0.3, 1.0, 2.7, 12.7, 59.0) if args.quick else (
        0.1, 0.3, 1.0, 2.7, 5.0, 12.7, 30.0, 59.0, 120.0, 270.0)
    for mu in mus:
        static_row(mu)
    if args.viscoelastic:
        print("\ncase 3, E_0 = 10 E_inf, 1 um/s:")
        print(f"{'mu':>6} {'E_inf':>9} {'grid':>6} {'N':>5} {'steps':>6} {'ms/step':>8} "
              f"{'moves':>6} {'wall s':>7} {'RSS MB':>7} {'pull nN':>10} {'F/JKR':>8}")
        for E_inf in (1e9, 1e8) if args.quick else (1e9, 1e8, 1e7):
            viscoelastic_row(E_inf)


if __name__ == "__main__":
    main()
