"""Overlay plot of two Results of one case (published units: nm, nN)."""

from __future__ import annotations

from pathlib import Path

from vecontact.drive import APPROACH, RETRACT
from vecontact.plots import new_figure
from vecontact.result import Result

__all__ = ["plot_overlay"]

NM = 1e9
NN = 1e9


def plot_overlay(results: dict[str, Result], path: str | Path) -> Path:
    """Force, central deformation and contact radius vs h0, one line per run."""
    fig, axes = new_figure(figsize=(13, 4.0), dpi=100, nrows=1, ncols=3)
    panels = (("force", NN, "force F (nN)"), ("u0", NM, "central deformation u(0) (nm)"),
              ("contact_radius", NM, "contact radius (nm)"))
    for ax, (attr, scale, label) in zip(axes, panels, strict=True):
        for k, (name, res) in enumerate(results.items()):
            color = f"C{k}"
            for branch, style in ((APPROACH, "-"), (RETRACT, "--")):
                m = res.on_branch(branch)
                if m.any():
                    ax.plot(res.h0[m] * NM, getattr(res, attr)[m] * scale, style, color=color,
                            lw=1.2, label=f"{name} ({branch})")
        ax.set_xlabel("nominal separation h0 (nm)")
        ax.set_ylabel(label)
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)
