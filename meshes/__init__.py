"""Graded, deterministic meshes of the sphere's cross-section (see graded.py)."""

from meshes.graded import MeshSpec, build_sphere_mesh, tag_boundaries, uniformly_refined
from meshes.io import load_mesh, save_mesh
from meshes.quality import format_quality, mesh_quality

__all__ = [
    "MeshSpec",
    "build_sphere_mesh",
    "format_quality",
    "load_mesh",
    "mesh_quality",
    "save_mesh",
    "tag_boundaries",
    "uniformly_refined",
]
