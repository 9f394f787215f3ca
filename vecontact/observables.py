"""Observables of docs/model.md §5, computed the same way for every solver.

Forces in N (positive = repulsive), lengths in m, energies in J.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forces import derjaguin_force, jkr_pull_off, lever_jump_in_base
from vecontact.drive import RETRACT
from vecontact.errors import SolverError
from vecontact.result import Jump, Result

__all__ = [
    "CONTACT_GAP_FACTOR",
    "contact_radius",
    "contact_time",
    "detect_jumps",
    "dissipated_energy",
    "has_separated",
    "least_force",
    "pull_off_force",
    "separated",
    "summary",
    "retract_cap_reached",
]

#: contact radius: the largest r with h(r) < CONTACT_GAP_FACTOR * z0
CONTACT_GAP_FACTOR = 1.1
#: a step is part of a jump when |d h_center| > JUMP_SLOPE |d h0| ...
JUMP_SLOPE = 5.0
#: ... and the whole transition moves h_center by more than this many z0
JUMP_MIN_SIZE = 1.0
#: a state without contact has let go once its force is back within this
#: share of the rigid sphere's force at its central gap ...
FAR_FIELD_SHARE = 0.05
#: ... or within this share of the JKR pull-off (the far field's noise level)
FAR_FIELD_NOISE = 1e-3


def contact_radius(r: np.ndarray, gap: np.ndarray, z0: float) -> np.ndarray:
    """Largest r with ``gap < 1.1 z0`` (0 where none), linearly interpolated.

    ``gap`` has shape (..., n_r) over the increasing radii ``r`` (m); the
    result has shape ``gap.shape[:-1]`` (``(1,)`` for a single 1-D
    profile). The crossing between the last node inside and the next node
    outside is interpolated linearly, so the contact radius varies
    continuously; when the last node is inside, the result is ``r[-1]``.
    """
    r = np.asarray(r, dtype=float)
    gap = np.atleast_2d(np.asarray(gap, dtype=float))
    if gap.shape[-1] != r.shape[-1]:
        raise ValueError(f"gap has {gap.shape[-1]} radial nodes, r has {r.shape[-1]}")
    level = CONTACT_GAP_FACTOR * z0
    inside = gap < level
    n = gap.shape[-1]
    found = inside.any(axis=-1)
    # index of the last node inside (0 where none; masked out below)
    last = n - 1 - np.argmax(inside[..., ::-1], axis=-1)
    nxt = np.minimum(last + 1, n - 1)
    g0 = np.take_along_axis(gap, last[..., None], axis=-1)[..., 0]
    g1 = np.take_along_axis(gap, nxt[..., None], axis=-1)[..., 0]
    at_end = last == n - 1
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(at_end, 0.0, (level - g0) / np.where(at_end, 1.0, g1 - g0))
    out = r[last] + frac * (r[nxt] - r[last])
    return np.where(found, out, 0.0)


def separated(result: Result) -> bool:
    """Whether the drive ends with the surfaces apart.

    The last step has no contact (contact radius 0); under load control
    the run ends at the jump out, recorded on its last equilibrium, so
    there a jump out is the separation.
    """
    if not len(result):
        return False
    if result.case.drive.is_load:
        return any(j.kind == "out" for j in result.jumps)
    return bool(result.contact_radius[-1] == 0.0)


def has_separated(case, contact_radius: float, force: float, h_center: float,
                  jumped_out: bool = False) -> bool:
    """Whether one state of a retract has let go (the stop of ``until_separated``).

    SI values of the state: contact radius (m), force (N, > 0 repulsive)
    and central gap (m). A jump out that lands without contact has let go;
    without a jump the contact radius must be 0 and the force back within
    :data:`FAR_FIELD_SHARE` of the rigid (Derjaguin) sphere's at the same
    central gap, or within :data:`FAR_FIELD_NOISE` of the JKR pull-off:
    the body then answers like a separated one and the force only falls
    in magnitude from there, so the least force of the retract is behind.
    """
    if contact_radius > 0.0:
        return False
    if jumped_out:
        return True
    far = float(derjaguin_force(h_center, case.radius, case.forces.hamaker, case.forces.z0))
    noise = FAR_FIELD_NOISE * jkr_pull_off(case.radius, case.work_of_adhesion)
    return abs(force - far) <= FAR_FIELD_SHARE * abs(far) + noise


def least_force(result: Result) -> float | None:
    """The least (most negative) force on the retract branch, N (> 0 repulsive).

    ``None`` without a retract branch. It is the pull-off (negated) only
    when the drive separates the surfaces (:func:`separated`); when the
    contact holds to the end it is usually the force at the end of the
    drive, set by the contact's stiffness, not by its adhesion.
    """
    i = pull_off_index(result)
    return None if i is None else float(result.force[i])


def pull_off_force(result: Result) -> float | None:
    """Most negative force on the retract branch, as a positive tension (N).

    ``None`` when the drive has no retract branch, and when it ends in
    contact (:func:`separated`): the sphere was never pulled off (see
    :func:`least_force`).
    """
    i = pull_off_index(result)
    if i is None or not separated(result):
        return None
    return float(max(0.0, -result.force[i]))


def pull_off_index(result: Result) -> int | None:
    """Step of the least force on retract (the pull-off when separated), or None."""
    mask = result.on_branch(RETRACT)
    if not mask.any():
        return None
    idx = np.flatnonzero(mask)
    return int(idx[np.argmin(result.force[idx])])


def contact_time(result: Result) -> float | None:
    """Time (s) spent with a contact radius > 0; None for a static drive.

    Trapezoidal in the indicator: a step with contact at one end only
    counts half (the contact is made or lost within it).
    """
    if result.case.drive.is_static:
        return None  # its "time" is drive travel
    inside = (result.contact_radius > 0).astype(float)
    return float(np.sum(0.5 * (inside[1:] + inside[:-1]) * np.diff(result.t)))


def dissipated_energy(result: Result) -> float | None:
    """Loop area ``-closed-integral F dh0`` (J); ``None`` for an open path.

    Positive when the unloading branch lies below the loading branch.
    """
    h0 = result.h0
    if len(h0) < 3 or abs(h0[-1] - h0[0]) > 1e-6 * max(np.ptp(h0), 1e-30):
        return None
    return float(-np.trapezoid(result.force, h0))


def detect_jumps(
    t: np.ndarray, h0: np.ndarray, h_center: np.ndarray, force: np.ndarray, z0: float
) -> tuple[Jump, ...]:
    """Find rapid transitions of the central gap in a time-stepped trajectory.

    A step belongs to a jump when the central gap moves more than
    ``JUMP_SLOPE`` times faster than the drive; contiguous such steps that
    move it by more than ``JUMP_MIN_SIZE * z0`` in total form one jump.
    """
    dh0 = np.abs(np.diff(h0))
    dhc = np.diff(h_center)
    fast = np.abs(dhc) > JUMP_SLOPE * dh0
    jumps = []
    i = 0
    n = len(dhc)
    while i < n:
        if not fast[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and fast[j + 1] and np.sign(dhc[j + 1]) == np.sign(dhc[i]):
            j += 1
        total = h_center[j + 1] - h_center[i]
        if abs(total) > JUMP_MIN_SIZE * z0:
            jumps.append(
                Jump(
                    kind="in" if total < 0 else "out",
                    t=float(t[i]),
                    h0=float(h0[i]),
                    h0_end=float(h0[j + 1]),
                    force_before=float(force[i]),
                    force_after=float(force[j + 1]),
                    h_center_before=float(h_center[i]),
                    h_center_after=float(h_center[j + 1]),
                )
            )
        i = j + 1
    return tuple(jumps)


def summary(result: Result) -> dict[str, Any]:
    """The numbers every run reports (docs/interface.md summary.json)."""
    case = result.case
    pull_off = pull_off_force(result)
    jkr = jkr_pull_off(case.radius, case.work_of_adhesion)
    i_po = pull_off_index(result)
    fit = case.material.power_fit
    return {
        "separated": separated(result),
        "pull_off_force_N": pull_off,
        "pull_off_over_jkr": None if pull_off is None else pull_off / jkr,
        "least_force_N": least_force(result),
        "jkr_pull_off_N": jkr,
        "dissipated_energy_J": dissipated_energy(result),
        "max_contact_radius_m": float(result.contact_radius.max()) if len(result) else 0.0,
        "max_force_N": float(result.force.max()) if len(result) else None,
        "min_force_N": float(result.force.min()) if len(result) else None,
        "jumps": [j.to_dict() for j in result.jumps],
        "contact_radius_at_pull_off_m": (None if i_po is None or pull_off is None
                                         else float(result.contact_radius[i_po])),
        "contact_time_s": contact_time(result),
        "power_law_fit": None if fit is None else {
            "n_terms": len(fit.taus),
            "max_relative_error": fit.max_relative_error,
            "span_s": [fit.t_check, fit.t_end],
            "shortest_tau_s": float(fit.taus.min()),
            "longest_tau_s": float(fit.taus.max()),
        },
        "n_steps": len(result),
        "wall_time_s": result.wall_time,
    }


def retract_cap_reached(case, solver: str, *, t: float | None = None, h0: float | None = None) -> SolverError:
    """The failure of a retract until separated that reached ``drive.max_retract`` in contact.

    ``solver`` names where (``"halfspace"``, ``"fem"``); ``t`` (s) and ``h0`` (m) the last state.
    """
    what = "base travel" if case.cantilever is not None else "retract"
    return SolverError(f"{solver}: the contact still holds after {case.drive.cap * 1e9:.4g} nm of "
                       f"{what} past drive.start (drive.max_retract); raise drive.max_retract",
                       t=t, h0=h0)



def no_stable_lever_start(case, solver: str, base: float, detail: str) -> SolverError:
    """The failure of a cantilever drive with no stable state at its first base position.

    Where the base starts below the lever's jump in, the probe has snapped in
    already: there is no free state to start from. The message gives the
    rigid-sphere estimate of the jump in (:func:`forces.lever_jump_in_base`).
    ``base``: the first base position (m); ``detail``: the solver's own reason.
    """
    k = case.cantilever.spring_constant
    z_in = lever_jump_in_base(case.radius, case.forces.hamaker, k)
    return SolverError(f"{solver}: no stable start at the first base position, Z = "
                       f"{base * 1e9:.4g} nm ({detail}): a {k:g} N/m lever jumps in near "
                       f"Z = {z_in * 1e9:.3g} nm (rigid-sphere estimate); start the base above it "
                       "(drive.start or the first path point)", t=0.0)
