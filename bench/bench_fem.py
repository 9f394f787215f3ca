"""Benchmark of the FEM audit model (prints times and ratios; not a test).

1. Mesh generation for R_s = 10 um with 1 nm pole elements.
2. The default case (docs/model.md §8 case 3, 1 um/s, R_s = 10 um) on the
   default mesh and on one uniform refinement: pull-off change.
3. Fast (condensed) vs plain full-Newton step solver on a short drive.
4. Optionally (``--halfspace``) the half-space solver on the same case.

Run one at a time on a shared machine: ``python bench/bench_fem.py``.
"""

from __future__ import annotations

import argparse
import resource
import time

from fem.settings import resolve
from fem.solver import solve
from meshes import build_sphere_mesh, format_quality, mesh_quality
from meshes.graded import MeshSpec
from vecontact.case import default_case
from vecontact.observables import summary


def _line(name, r):
    s = summary(r)
    print(f"{name:<28} pull-off {s['pull_off_force_N'] * 1e9:9.3f} nN"
          f"  loop {s['dissipated_energy_J'] * 1e18:9.1f} aJ"
          f"  a_max {s['max_contact_radius_m'] * 1e9:6.1f} nm  steps {len(r):5d}  {r.wall_time:7.1f} s"
          f"  dofs {r.settings['n_dofs']}")
    return s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--halfspace", action="store_true")
    ap.add_argument("--skip-refined", action="store_true")
    args = ap.parse_args()

    t = time.perf_counter()
    m = build_sphere_mesh(MeshSpec(10e-6, 1e-9, resolve(default_case()).spec.fine_radius, 0.3))
    print(f"mesh R_s = 10 um, 1 nm pole: {time.perf_counter() - t:.2f} s")
    print(format_quality(mesh_quality(m)))

    case = default_case()
    base = _line("default mesh", solve(case))
    if not args.skip_refined:
        fine = _line("one uniform refinement", solve(case.with_overrides({"fem.refinements": 1})))
        print(f"pull-off change under refinement: "
              f"{abs(fine['pull_off_force_N'] / base['pull_off_force_N'] - 1) * 100:.3f} %")

    short = case.with_overrides({"drive.start": 6e-9, "drive.turn": 1.5e-9})
    fast = solve(short)
    full = solve(short.with_overrides({"fem.method": "newton"}))
    print(f"short drive: condensed {fast.wall_time:.2f} s, full Newton {full.wall_time:.2f} s, "
          f"speed-up {full.wall_time / fast.wall_time:.1f}x")
    if args.halfspace:
        import halfspace

        hs = halfspace.solve(case)
        s = summary(hs)
        print(f"halfspace: pull-off {s['pull_off_force_N'] * 1e9:.3f} nN, loop "
              f"{s['dissipated_energy_J'] * 1e18:.1f} aJ, {hs.wall_time:.1f} s")
    print(f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
