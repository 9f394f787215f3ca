"""Observed order of the FEM force under refinement of the edge band (prints, not a test).

The elastic (relaxed-modulus) equilibrium at a fixed h0 in contact is
solved on meshes that differ only in ``band_element_size``: the band
centre (at the contact edge), its half-width, the pole mesh and the
static approach path (fixed h0 steps) are the same at every level. An
elastic equilibrium does not depend on the path that led to it (on one
branch), so there is no step error to cancel: the differences between
levels are the band's discretization error. Prints per level the DOFs,
the force F, the contact radius and the interaction energy, the
differences between levels, the observed orders ``log2(dF_k / dF_k+1)``
and the Richardson estimates.

The first level follows the static path (through the jump in); each
finer level starts from the previous level's equilibrium transferred to
its mesh and solves at the last h0 only (same equilibrium, to the Newton
tolerance: checked against full paths to 1e-12 relative).

``python bench/bench_fem_band_order.py`` (soft case 3, E_inf = 1e8 Pa,
R_s = 1 um, h0 = -2 nm; ``--half-width 8e-9 --sizes 0.4,0.2,0.1,0.05,0.025,0.0125``
about 1 min CPU).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from fem.adapt import EdgeBand, band_equilibrium
from vecontact.case import default_case

SOFT = {"material.E_inf": 1e8, "material.E_0": 1e9}
#: the whole-surface block takes trust-region steps at the jump into contact
METHOD = {"fem.method": "condensed", "fem.max_iterations": 400}


def h0_path(h0: float, start: float = 10e-9, step: float = 0.1e-9) -> np.ndarray:
    n = int(math.ceil((start - h0) / step))
    return np.linspace(start, h0, n + 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h0", type=float, default=-2e-9, help="m, where F is measured")
    ap.add_argument("--sizes", default="0.4,0.2,0.1,0.05,0.025", help="band sizes, nm")
    ap.add_argument("--half-width", type=float, default=16e-9, help="m")
    ap.add_argument("--soft", action=argparse.BooleanOptionalAction, default=True,
                    help="E_inf = 1e8 Pa (x_edge 0.15 nm); --no-soft: case 3 (1.5 nm)")
    ap.add_argument("--radius", type=float, default=1e-6, help="m")
    args = ap.parse_args()
    over = {**METHOD, **(SOFT if args.soft else {})}
    over["geometry.radius"] = args.radius
    case = default_case().with_overrides(over)
    path = h0_path(args.h0)
    t = time.process_time()
    uniform = band_equilibrium(case, None, 0.0, path)
    f_u, a_u, n_u = uniform.force, uniform.edge, uniform.n_dofs
    print(f"uniform pole mesh: {n_u} DOFs, F = {f_u:.9e} N, a = {a_u * 1e9:.4f} nm "
          f"({time.process_time() - t:.1f} s CPU)")
    band0 = EdgeBand(1e-9, args.half_width)
    centre = band0.centre_for(a_u)
    print(f"band centre {centre * 1e9:.3f} nm, half-width {args.half_width * 1e9:.1f} nm")
    rows, start = [], None
    for size in (float(x) * 1e-9 for x in args.sizes.split(",")):
        t = time.process_time()
        start = band_equilibrium(case, EdgeBand(size, args.half_width), centre, path, start)
        f, a, e, n = start.force, start.edge, start.energy, start.n_dofs
        rows.append((size, n, f, a, e, time.process_time() - t))
        print(f"band {size * 1e9:.4f} nm: {n} DOFs, F = {f:.12e} N, a = {a * 1e9:.5f} nm, "
              f"W = {e:.9e} J ({rows[-1][-1]:.1f} s CPU)", flush=True)
    f = np.array([r[2] for r in rows])
    e = np.array([r[4] for r in rows])
    for name, v in (("F", f), ("W", e)):
        d = np.diff(v)
        print(f"{name}: differences {d}")
        for k in range(len(d) - 1):
            p = math.log2(abs(d[k] / d[k + 1]))
            rich = v[k + 2] + d[k + 1] / (2**p - 1)
            print(f"  levels {k}-{k + 2}: order {p:.3f}, Richardson {rich:.12e}, "
                  f"finest error estimate {abs(rich - v[k + 2]) / abs(v[k + 2]):.2e} rel")


if __name__ == "__main__":
    main()
