"""Writing a study: ``<name>.csv`` (the table) and ``<name>.png`` (the plot).

CSV values are SI or fractions (the header row names the unit of each
column in brackets); plots show relative errors in percent.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from compare.studies.common import Study
from vecontact.io import write_atomic_text, write_json
from vecontact.plots import new_figure

__all__ = ["plot_study", "study_csv", "write_study"]

#: metrics drawn in the error plots (key, label)
PLOTTED = (
    ("pull_off", "pull-off force"),
    ("dissipation", "dissipated energy"),
    ("force_rms", "force (RMS, of pull-off)"),
    ("max_contact_radius", "max contact radius"),
)


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.8g}"
    return str(v)


def study_csv(study: Study) -> str:
    """The table as CSV text (header: ``column [unit]``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{c} [{study.units[c]}]" if study.units.get(c) else c for c in study.columns])
    for row in study.rows:
        w.writerow([_fmt(row.get(c)) for c in study.columns])
    return buf.getvalue()


def write_study(study: Study, out_dir: str | Path, *, plots: bool = True) -> list[Path]:
    """Write ``<name>.csv``, ``<name>.json`` (fits, notes) and ``<name>.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if study.skipped is None:
        write_atomic_text(out / f"{study.name}.csv", study_csv(study))
        written.append(out / f"{study.name}.csv")
    meta = {"title": study.title, "fits": study.fits, "notes": study.notes,
            "failures": study.failures, "skipped": study.skipped, "wall_time_s": study.wall_time}
    write_json(out / f"{study.name}.json", meta)
    written.append(out / f"{study.name}.json")
    if plots and study.rows:
        path = out / f"{study.name}.png"
        plot_study(study, path)
        written.append(path)
    return written


def plot_study(study: Study, path: str | Path) -> Path:
    """One PNG per study (errors in percent)."""
    fig, ax = new_figure(figsize=(6.4, 4.4), dpi=110)
    if study.name == "convergence":
        _plot_convergence(ax, study)
    elif study.name == "finite_size":
        _plot_finite_size(ax, study)
    else:
        _plot_by_poisson(ax, study)
    ax.set_title(study.title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def _plot_finite_size(ax, study: Study) -> None:
    x = study.column("a_over_Rs")
    for key, label in PLOTTED:
        y = np.abs(study.column(key)) * 100
        ok = np.isfinite(x) & np.isfinite(y) & (y > 0)
        if not ok.any():
            continue
        (line,) = ax.loglog(x[ok], y[ok], "o", label=label)
        fit = study.fits.get(key)
        if fit:
            xs = np.geomspace(x[ok].min(), x[ok].max(), 50)
            ax.loglog(xs, 100 * fit["prefactor"] * xs ** fit["exponent"], "-",
                      color=line.get_color(), lw=1, label=f"fit ~ (a/R_s)^{fit['exponent']:.2f}")
    ax.set_xlabel("contact radius / sphere radius  a / R_s")
    ax.set_ylabel("|half-space - FEM| (%)")


def _plot_by_poisson(ax, study: Study) -> None:
    group_key = "holder" if study.name == "poisson_holder" else "relaxation"
    groups = sorted({r[group_key] for r in study.rows})
    for key, label in PLOTTED[:3]:
        for g, marker in zip(groups, "os^v", strict=False):
            rows = [r for r in study.rows if r[group_key] == g]
            x = np.array([r["poisson"] for r in rows])
            y = np.array([np.nan if r.get(key) is None else 100 * r[key] for r in rows])
            ax.plot(x, y, marker + "-", label=f"{label}, {g}")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("Poisson ratio nu of the FEM sphere")
    ax.set_ylabel("half-space - FEM (%)")


def _plot_convergence(ax, study: Study) -> None:
    labels = {"pull_off_force_N": "pull-off", "dissipated_energy_J": "dissipation",
              "max_contact_radius_m": "max contact radius"}
    for (solver, param) in dict.fromkeys((r["solver"], r["parameter"]) for r in study.rows):
        rows = [r for r in study.rows if r["solver"] == solver and r["parameter"] == param]
        f = np.array([r["factor"] for r in rows])
        finest = int(np.argmin(f))
        for q, label in labels.items():
            v = np.array([np.nan if r[q] is None else r[q] for r in rows], float)
            if not np.isfinite(v[finest]) or v[finest] == 0:
                continue
            err = np.abs(v - v[finest]) / abs(v[finest]) * 100
            keep = (np.arange(len(f)) != finest) & (err > 0)
            if keep.any():
                order = study.fits.get(f"{solver} {param}", {}).get(q, {}).get("order")
                tag = f" (p = {order:.2f})" if order is not None else ""
                ax.loglog(f[keep], err[keep], "o-", label=f"{solver} {param.split('.')[1]}: {label}{tag}")
    ax.set_xlabel("parameter / default value")
    ax.set_ylabel("|q - q(finest)| / q(finest) (%)")
