"""Half-space states to the SI :class:`~vecontact.result.Result` schema.

What every method shares when it reports (:mod:`halfspace.newton`,
:mod:`halfspace.picard`, :mod:`halfspace.constraint`; the cda builds
its own, its states being scalars): model-unit states on their grids to
SI arrays, profiles on one output grid, the profile instants of a case
and the settings that describe a grid.
"""

from __future__ import annotations

import numpy as np

from halfspace.equilibrium import Evaluation, unit_law
from halfspace.grids import profile_radii
from halfspace.model import Model
from halfspace.transfer import transfer
from vecontact.case import Case
from vecontact.observables import contact_radius, detect_jumps
from vecontact.result import Jump, Profiles, Result

__all__ = ["KeptState", "grid_settings", "profile_times", "result_from_states"]


class KeptState:
    """What a path keeps of an accepted state for its result.

    The numbers of the trajectory (h0, force, centre gap and deformation in
    model units, the contact radius in m) and, for the states that may be saved as profiles
    (``fields``), the deformation ``u`` on the state's own nodes ``r``. A
    long run on the edge grid, where nearly every state has a grid of its
    own, would otherwise hold tens of kB per step (30k steps: over 1 GB).
    :func:`result_from_states` reads either this or an :class:`Evaluation`.
    """

    __slots__ = ("contact_radius", "force", "gap_centre", "h0", "r", "u", "u_centre")

    def __init__(self, ev: Evaluation, *, fields: bool):
        r = ev.model.r
        self.h0, self.force = ev.h0, ev.force
        self.gap_centre, self.u_centre = float(ev.gap_all[0]), float(ev.u[0])
        self.contact_radius = float(_contact_radii(ev.model, ev.gap[None, :])[0])
        self.u, self.r = (ev.u, r) if fields else (None, None)


def profile_times(case: Case) -> np.ndarray:
    """Times (s) at which h0 crosses a multiple of ``profile_spacing``."""
    return case.drive.level_times(case.numerics.profile_spacing)


def result_from_states(
    model: Model,
    method: str,
    t: np.ndarray,
    states: list[Evaluation | KeptState],
    branch: np.ndarray,
    *,
    profile_mask: np.ndarray | None = None,
    jumps: tuple[Jump, ...] | None = None,
    diagnostics: dict | None = None,
    settings: dict | None = None,
    wall_time: float = 0.0,
    unstable: list[Evaluation] | None = None,
) -> Result:
    """Convert model-unit states to the SI Result schema.

    States may live on different grids (the edge-following grid); their
    profiles are then transferred onto one output grid (``profile_radii``,
    ell): the deformation by spline, the gap and pressure from it. A state
    is an :class:`Evaluation` or what a long path keeps of one
    (:class:`KeptState`).
    """
    case, z0, ell = model.case, model.z0, model.ell
    u0 = np.array([s.u_centre if isinstance(s, KeptState) else s.u[0] for s in states]) * z0
    h_center = np.array([s.gap_centre if isinstance(s, KeptState) else s.gap[0]
                         for s in states]) * z0
    h0 = np.array([s.h0 for s in states]) * z0
    force = np.array([s.force for s in states]) * model.force_unit
    a = _radii(states)
    profiles = None
    if profile_mask is not None and profile_mask.any():
        idx = np.flatnonzero(profile_mask)
        r_out, u_out = _on_one_grid([states[i] for i in idx], model)
        gap_out = h0[idx, None] / z0 + model.profile(r_out) - u_out
        profiles = Profiles(
            r=r_out * ell, t=t[idx], h0=h0[idx], branch=branch[idx], gap=gap_out * z0,
            deformation=u_out * z0, pressure=unit_law.pressure(gap_out) * model.pressure_unit,
        )
    if jumps is None:
        jumps = detect_jumps(t, h0, h_center, force, z0)
    unstable_arrays = None
    if unstable:
        unstable_arrays = {
            "h0": np.array([s.h0 for s in unstable]) * z0,
            "force": np.array([s.force for s in unstable]) * model.force_unit,
            "u0": np.array([s.u[0] for s in unstable]) * z0,
            "h_center": np.array([s.gap[0] for s in unstable]) * z0,
            "contact_radius": _radii(unstable),
        }
    return Result(
        case=case, solver="halfspace", method=method, t=t, h0=h0, force=force, u0=u0,
        h_center=h_center, contact_radius=a, branch=branch, profiles=profiles, jumps=jumps,
        diagnostics=diagnostics or {}, settings={**model.settings(), **(settings or {})},
        wall_time=wall_time, unstable=unstable_arrays,
    )


def _radii(states: list[Evaluation | KeptState]) -> np.ndarray:
    """Contact radius (m) of each state on its own grid."""
    out = np.empty(len(states))
    # one pass to group the evaluations by grid: on the edge grid nearly every
    # state has its own, and a scan of all states per grid is quadratic
    groups: dict[int, list[int]] = {}
    for i, s in enumerate(states):
        if isinstance(s, KeptState):
            out[i] = s.contact_radius
        else:
            groups.setdefault(id(s.model), []).append(i)
    for sel in groups.values():
        out[sel] = _contact_radii(states[sel[0]].model, np.array([states[i].gap for i in sel]))
    return out


def _contact_radii(model: Model, gaps: np.ndarray) -> np.ndarray:
    """Contact radius (m) of each row of nodal ``gaps`` (z0) on the nodes of ``model``."""
    return contact_radius(model.r * model.ell, gaps * model.z0, model.z0)


def _nodes(state: Evaluation | KeptState) -> np.ndarray:
    """The radii (ell) of the nodes a state's deformation is given on."""
    if not isinstance(state, KeptState):
        return state.model.r
    if state.r is None:  # pragma: no cover - the stepper keeps them at the profile instants
        raise ValueError("a profile state was kept without its deformation")
    return state.r


def _on_one_grid(states: list[Evaluation | KeptState],
                 model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Radii (ell) and deformations of ``states`` on one grid.

    The states' own grid when they share it; else ``profile_radii``.
    """
    grids = {id(_nodes(s)): _nodes(s) for s in states}
    if len(grids) == 1:
        return next(iter(grids.values())), np.array([s.u for s in states])
    r_out = profile_radii(model.case)
    return r_out, np.array([transfer(s.u, _nodes(s), r_out) for s in states])


def grid_settings(grid) -> dict:
    """Settings that describe the grid (the moving grid's largest model)."""
    if grid.kind != "edge":
        return {}
    spec, ell = grid.spec, grid.model.ell
    out = {"grid": "edge", "n_points": grid.max_nodes, "dr_min_m": spec.fine * ell,
           "edge_band_nodes": spec.band, "r_max_m": spec.extent * ell, "pressure_order": 1}
    if spec.inner_width is not None:  # static curves: bands of fixed width
        out.update(edge_band_nodes=round(spec.inner_width / spec.fine),
                   edge_band_inner_m=spec.inner_width * ell, edge_band_outer_m=spec.outer_width * ell)
    return out
