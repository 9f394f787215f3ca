"""Mesh size and quality report (lengths in m, angles in degrees)."""

from __future__ import annotations

import numpy as np

__all__ = ["mesh_quality", "format_quality"]


def _angles(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Interior angles (deg) of the straight triangles, shape (3, n)."""
    out = []
    for i in range(3):
        a, b, c = p[:, t[i]], p[:, t[(i + 1) % 3]], p[:, t[(i + 2) % 3]]
        u, v = b - a, c - a
        cos = np.sum(u * v, axis=0) / (np.hypot(*u) * np.hypot(*v))
        out.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.array(out)


def mesh_quality(m) -> dict:
    """Element count, nodes, angles and edge lengths of a triangle mesh.

    Parameters
    ----------
    m
        A scikit-fem ``MeshTri`` or ``MeshTri2`` (vertex triangles are
        measured; the curved P2 arc is not).

    Returns
    -------
    dict
        ``n_elements``, ``n_vertices``, ``n_nodes`` (with P2 mid-edge
        nodes), ``min_angle_deg``, ``max_angle_deg``, ``min_edge_m``,
        ``max_edge_m``, ``n_surface_facets``, ``min_surface_edge_m``.
    """
    nv = int(m.t.max()) + 1
    p = m.p[:, :nv]
    ang = _angles(p, m.t)
    f = m.facets
    edges = np.hypot(*(p[:, f[0]] - p[:, f[1]]))
    out = {
        "n_elements": int(m.t.shape[1]),
        "n_vertices": nv,
        "n_nodes": int(m.p.shape[1]),
        "min_angle_deg": float(ang.min()),
        "max_angle_deg": float(ang.max()),
        "min_edge_m": float(edges.min()),
        "max_edge_m": float(edges.max()),
    }
    if m.boundaries and "surface" in m.boundaries:
        sf = m.boundaries["surface"]
        out["n_surface_facets"] = int(len(sf))
        out["min_surface_edge_m"] = float(edges[sf].min())
    return out


def format_quality(q: dict) -> str:
    """The report as aligned text lines."""
    rows = [
        ("elements", f"{q['n_elements']}"),
        ("nodes (P2)", f"{q['n_nodes']}"),
        ("min / max angle", f"{q['min_angle_deg']:.1f} / {q['max_angle_deg']:.1f} deg"),
        ("smallest / largest edge", f"{q['min_edge_m'] * 1e9:.3g} / {q['max_edge_m'] * 1e9:.4g} nm"),
    ]
    if "n_surface_facets" in q:
        rows.append(("surface facets", f"{q['n_surface_facets']}"))
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{w}}  {v}" for k, v in rows)
