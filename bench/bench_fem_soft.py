"""Benchmark of the edge-resolving FEM mesh (``fem.mesh = "edge"``; prints, not a test).

1. Soft case 3 (E_inf = 1e8 Pa, E_0 = 1e9 Pa, R_s = 10 um, 1 um/s) with the
   edge mesh: DOFs (largest mesh), surface DOFs, largest nonlinear block,
   steps, mesh changes, CPU and wall time, pull-off, loop area, largest
   contact radius, and the largest force change at a mesh change.
2. The half-space solver on its edge grid (``numerics.grid = "edge"``) at
   its defaults and refined: finest spacing ``EdgeGridSpec.fine / f`` (via
   ``numerics.dr``) and ``numerics.step_tol / s`` for the given (f, s)
   pairs; the FEM pull-off is compared with the most refined one.
3. Optionally (``--uniform``) the soft case on the uniform pole mesh, and
   (``--default``) case 3 at R_s = 10 um with the default (uniform) mesh,
   whose time must not grow.

Run one at a time on a shared machine, e.g.
``python bench/bench_fem_soft.py --refs 1,1 2,4`` (the soft edge run about 4 min
CPU, the refined half space about 1 min).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from vecontact.case import default_case
from vecontact.observables import summary

SOFT = {"material.E_inf": 1e8, "material.E_0": 1e9}


def _timed(fn, case):
    cpu, wall = time.process_time(), time.perf_counter()
    r = fn(case)
    return r, time.process_time() - cpu, time.perf_counter() - wall


def _fem_row(label, case):
    from fem.solver import solve

    r, cpu, wall = _timed(solve, case)
    s, d = summary(r), r.diagnostics
    changes = d.get("mesh_changes", [])
    jump = max((abs(c["force_new"] - c["force_old"]) for c in changes), default=0.0)
    print(f"{label:<14} DOFs {d.get('max_dofs', r.settings['n_dofs']):>6d} surface "
          f"{d.get('max_surface_dofs', r.settings['n_surface_dofs']):>5d} block "
          f"{d['max_block_size']:>5d} steps {len(r):>5d} changes {len(changes):>4d} "
          f"cpu {cpu:7.1f} s wall {wall:7.1f} s pull-off {s['pull_off_force_N'] * 1e9:9.3f} nN "
          f"loop {s['dissipated_energy_J']:.5e} J a_max {s['max_contact_radius_m'] * 1e9:7.2f} nm"
          f" max |dF| at a change {jump * 1e9:.2e} nN", flush=True)
    return s


def _halfspace_row(case, fine_factor, tol_factor):
    import halfspace
    from halfspace.model import edge_grid_spec

    ell = math.sqrt(case.radius * case.forces.z0)
    dr = edge_grid_spec(case).fine * ell / fine_factor
    refined = case.with_overrides({"numerics.grid": "edge", "numerics.dr": dr,
                                   "numerics.step_tol": case.numerics.step_tol / tol_factor})
    r, cpu, wall = _timed(halfspace.solve, refined)
    s = summary(r)
    print(f"half space fine/{fine_factor:g} step_tol/{tol_factor:g}: dr {dr * 1e12:.2f} pm, "
          f"steps {len(r)}, cpu {cpu:.1f} s, pull-off {s['pull_off_force_N'] * 1e9:.3f} nN, loop "
          f"{s['dissipated_energy_J']:.5e} J, a_max {s['max_contact_radius_m'] * 1e9:.2f} nm",
          flush=True)
    return s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--band-size", type=float, default=None, help="fem.band_element_size, m")
    ap.add_argument("--band-width", type=float, default=None,
                    help="fem.band_width, m (default: 16 nm for the soft case)")
    ap.add_argument("--refs", nargs="*", default=["1,1", "2,4"],
                    help="half-space refinements 'f,s' (spacing / f, step_tol / s)")
    ap.add_argument("--uniform", action="store_true")
    ap.add_argument("--default", action="store_true")
    ap.add_argument("--no-edge", action="store_true")
    args = ap.parse_args()
    soft = default_case().with_overrides(SOFT)
    edge = {"fem.mesh": "edge"}
    if args.band_width is not None:
        edge["fem.band_width"] = args.band_width
    if args.band_size is not None:
        edge["fem.band_element_size"] = args.band_size
    fem_soft = None if args.no_edge else _fem_row("soft edge", soft.with_overrides(edge))
    if args.uniform:
        _fem_row("soft uniform", soft)
    refs = [_halfspace_row(soft, *map(float, p.split(","))) for p in args.refs]
    if fem_soft and refs:
        ref = refs[-1]["pull_off_force_N"]
        print(f"FEM edge pull-off vs the most refined half space: "
              f"{100 * (fem_soft['pull_off_force_N'] / ref - 1):+.3f} %")
    if args.default:
        _fem_row("case 3 default", default_case())
        _fem_row("case 3 edge", default_case().with_overrides({"fem.mesh": "edge"}))
    print(f"load average {np.round(__import__('os').getloadavg(), 2).tolist()}")


if __name__ == "__main__":
    main()
