"""Synthetic Results with known answers (for the observables and io tests)."""

from __future__ import annotations

import numpy as np

from vecontact.case import Case, default_case
from vecontact.result import Profiles, Result

NM = 1e-9
#: half-width of the triangle of the default case, m
S = 10 * NM
#: loading stiffness of the synthetic loop, N/m
STIFFNESS = 0.05


def loop_forces(h0: np.ndarray, branch: np.ndarray, *, stiffness: float, lag: float) -> np.ndarray:
    """Loading ``k (S - h0)``; unloading lower by ``lag (1 - (h0/S)^2)``.

    The loop area ``-closed-int F dh0`` is ``4 lag S / 3``.
    """
    loading = stiffness * (S - h0)
    return np.where(branch == "retract", loading - lag * (1 - (h0 / S) ** 2), loading)


def synthetic_result(
    case: Case | None = None, *, n: int = 2001, lag: float = 2e-9, profiles: bool = True, **over
) -> Result:
    """A triangle 10 nm -> -10 nm -> 10 nm with an analytic force loop."""
    case = case or default_case()
    drive = case.drive
    t = np.linspace(0.0, drive.duration, 2 * n - 1)
    h0 = drive.h0(t)
    branch = drive.branches(t)
    force = loop_forces(h0, branch, stiffness=STIFFNESS, lag=lag)
    # snaps into contact at h0 = 2 nm on approach and out at 4 nm on retract
    stuck = np.where(branch == "approach", h0 <= 2 * NM, h0 < 4 * NM)
    z0 = case.forces.z0
    h_center = np.where(stuck, z0 + 0.01 * np.abs(h0), h0 - 0.1 * NM)
    u0 = h0 - h_center
    contact = np.where(h0 < 2 * NM, 1e-8 * np.sqrt(np.clip(2 * NM - h0, 0, None) / NM), 0.0)
    prof = None
    if profiles:
        r = np.linspace(0.0, 300 * NM, 51)
        sel = np.arange(0, len(t), 400)
        gap = h_center[sel, None] + r[None, :] ** 2 / (2 * case.radius)
        prof = Profiles(
            r=r, t=t[sel], h0=h0[sel], branch=branch[sel], gap=gap,
            deformation=np.outer(u0[sel], np.exp(-r / (50 * NM))),
            pressure=np.outer(force[sel], np.exp(-r / (20 * NM))) * 1e7,
        )
    fields = dict(
        case=case, solver="halfspace", method="newton", t=t, h0=h0, force=force, u0=u0,
        h_center=h_center, contact_radius=contact, branch=branch, profiles=prof,
        diagnostics={"n_newton": 123, "max_residual": 1e-12, "iterations": np.arange(len(t))},
        settings={"grid": "graded", "n_r": 51}, wall_time=0.25,
    )
    fields.update(over)
    return Result(**fields)
