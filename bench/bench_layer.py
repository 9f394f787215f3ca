"""Benchmark of the layer kernel (not a test): a layer against the half space.

Run: ``python bench/bench_layer.py [--quick]``

1. docs/model.md §8 case 3 (1 um/s loop) on the half space and on a 1 um
   layer on a rigid base (bonded, nu = 0.3 and 0.5; frictionless): CPU and
   wall time (best of 3, the operator build included: the operator cache is
   cleared before each run), the ratio to the half space, and the pull-off
   and largest force.
2. (not with ``--quick``; alone with ``--soft``) A soft case on the
   edge-following grid, E_0 = 3e8, E_inf = 1e8, on the half space and on a
   1 um bonded layer: each stretch of the grid recomputes the layer's
   operators, from the low-rank factors of the Bessel factors, and once more
   from the exact product (``layer.FACTOR_TOLERANCE = 0``) for the change in
   the pull-off (or least force, when the contact holds) and the loop area.
"""

from __future__ import annotations

import argparse
import math
import time

import halfspace
from halfspace import layer
from halfspace.model import _operators
from vecontact.case import default_case
from vecontact.observables import dissipated_energy, least_force, pull_off_force


def timed(case, repeat: int = 3):
    best_wall = best_cpu = math.inf
    for _ in range(repeat):
        _operators.cache_clear()  # the build is part of the cost of a case
        w, c = time.perf_counter(), time.process_time()
        result = halfspace.solve(case)
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return result, best_wall, best_cpu


def report(name: str, case, reference_cpu: float | None, repeat: int) -> tuple[float, float, float]:
    """Print one case; returns its CPU (s), pull-off or least force (N) and loop area (J)."""
    result, wall, cpu = timed(case, repeat)
    ratio = "" if reference_cpu is None else f"  x{cpu / reference_cpu:.2f} cpu"
    pull = pull_off_force(result)
    label, force = ("pull-off", pull) if pull is not None else ("least F", least_force(result))
    area = dissipated_energy(result)
    print(f"{name:28s}: wall {wall:6.2f} s  cpu {cpu:6.2f} s{ratio}  steps {len(result)}  "
          f"N {result.settings['n_points']}  {label} {force * 1e9:9.4f} nN  "
          f"F_max {result.force.max() * 1e9:7.1f} nN  loop {area:.6e} J", flush=True)
    return cpu, force, area


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the soft edge-grid case")
    parser.add_argument("--soft", action="store_true", help="only the soft edge-grid case")
    args = parser.parse_args()
    base = default_case()
    if not args.soft:
        ref, _, _ = report("case 3, half space", base, None, 3)
        for name, sample in (("1 um bonded, nu 0.3", {"base": "bonded", "poisson": 0.3}),
                             ("1 um bonded, nu 0.5", {"base": "bonded", "poisson": 0.5}),
                             ("1 um frictionless", {"base": "frictionless", "poisson": 0.3})):
            report(name, base.with_overrides({"sample": {"thickness": 1e-6, **sample}}), ref, 3)
    if args.quick:
        return
    soft = base.with_overrides({"material": {"E_0": 3e8, "E_inf": 1e8, "tau": 1e-3}})
    ref, _, _ = report("soft, half space (edge grid)", soft, None, 1)
    on_layer = soft.with_overrides({"sample": {"thickness": 1e-6}})
    _, force, area = report("soft, 1 um bonded", on_layer, ref, 1)
    tolerance, layer.FACTOR_TOLERANCE = layer.FACTOR_TOLERANCE, 0.0
    try:
        _, force_exact, area_exact = report("  exact products", on_layer, ref, 1)
    finally:
        layer.FACTOR_TOLERANCE = tolerance
    print(f"factored - exact: force {(force - force_exact) / abs(force_exact):.2e} relative, "
          f"loop area {(area - area_exact) / abs(area_exact):.2e} relative")


if __name__ == "__main__":
    main()
