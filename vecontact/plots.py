"""PNG plots of one Result (published units: nm, nN). matplotlib, Agg."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vecontact.drive import APPROACH, RETRACT
from vecontact.result import Result

__all__ = ["plot_result"]

NM = 1e9
NN = 1e9


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_result(result: Result, out_dir: str | Path) -> list[Path]:
    """Write force.png, deformation.png, contact_radius.png (and profiles.png)."""
    plt = _pyplot()
    out = Path(out_dir)
    written = []
    panels = (
        ("force.png", "force", NN, "force F (nN)"),
        ("deformation.png", "u0", NM, "central deformation u(0) (nm)"),
        ("contact_radius.png", "contact_radius", NM, "contact radius (nm)"),
    )
    title = f"{result.solver} / {result.method}"
    for name, attr, scale, label in panels:
        fig, ax = plt.subplots(figsize=(6, 4.2), dpi=110)
        for branch, style in ((APPROACH, "-"), (RETRACT, "--")):
            m = result.on_branch(branch)
            if m.any():
                ax.plot(result.h0[m] * NM, getattr(result, attr)[m] * scale, style, label=branch)
        if result.unstable is not None and attr in result.unstable:
            ax.plot(result.unstable["h0"] * NM, result.unstable[attr] * scale, ":", color="grey",
                    label="unstable")
        ax.set_xlabel("nominal separation h0 (nm)")
        ax.set_ylabel(label)
        ax.set_title(title)
        ax.axhline(0, color="k", lw=0.5)
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / name)
        plt.close(fig)
        written.append(out / name)
    prof = result.profiles
    if prof is not None and len(prof):
        fig, ax = plt.subplots(figsize=(6, 4.2), dpi=110)
        colors = plt.cm.viridis(np.linspace(0, 1, len(prof)))
        for k in range(len(prof)):
            style = "-" if prof.branch[k] == APPROACH else "--"
            ax.plot(prof.r * NM, prof.gap[k] * NM, style, color=colors[k], lw=1)
        ax.set_xlabel("r (nm)")
        ax.set_ylabel("gap h(r) (nm)")
        ax.set_ylim(0, max(5.0, min(30.0, float(np.percentile(prof.gap, 50)) * NM)))
        ax.set_title(f"{title}: profiles (solid approach, dashed retract)")
        fig.tight_layout()
        fig.savefig(out / "profiles.png")
        plt.close(fig)
        written.append(out / "profiles.png")
    return written
