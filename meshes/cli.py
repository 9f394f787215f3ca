"""The ``vecontact mesh`` subcommand: write a sphere mesh for inspection."""

from __future__ import annotations

import argparse

__all__ = ["register"]

MESH_SUFFIXES = (".vtu", ".msh", ".xdmf")


def register(subparsers) -> None:
    from vecontact.cli import add_case_arguments

    p = subparsers.add_parser("mesh", help="write the FEM sphere mesh of a case (.vtu/.msh/.xdmf)",
                          description="Build the graded sphere mesh of a case and write it: "
                          "--out is a folder (sphere-mesh.vtu inside) or a .vtu/.msh/.xdmf file.")
    add_case_arguments(p, out_file_suffixes=MESH_SUFFIXES)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import time

    from fem.settings import resolve
    from meshes.graded import build_sphere_mesh
    from meshes.io import save_mesh
    from meshes.quality import format_quality, mesh_quality
    from vecontact.cli import case_from_args

    case = case_from_args(args)
    spec = resolve(case).spec
    start = time.perf_counter()
    m = build_sphere_mesh(spec)
    seconds = time.perf_counter() - start
    from pathlib import Path

    path = Path(args.out)  # its suffix was checked before the mesh was built (vecontact.cli)
    if path.suffix not in MESH_SUFFIXES:
        path = path / "sphere-mesh.vtu"  # a folder, like every other subcommand's --out
    path = save_mesh(m, path, radius=spec.sphere_radius)
    if not args.quiet:
        print(f"  sphere radius            {spec.sphere_radius * 1e6:.4g} um")
        print(f"  fine radius              {spec.fine_radius * 1e9:.4g} nm")
        print(format_quality(mesh_quality(m)))
        print(f"  generated in             {seconds:.2f} s")
        print(f"  written                  {path}")
    return 0
