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
from vecontact.io import write_atomic, write_atomic_text, write_json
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
    """Write ``<name>.csv``, ``<name>.json`` (fits, notes) and ``<name>.png``.

    Each file atomically, and the figure is drawn before any is written: a
    study whose plot fails leaves no table without its figure.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    fig = _figure(study) if plots and study.rows else None
    if study.skipped is None:
        write_atomic_text(out / f"{study.name}.csv", study_csv(study))
        written.append(out / f"{study.name}.csv")
    meta = {"title": study.title, "fits": study.fits, "notes": study.notes,
            "failures": study.failures, "skipped": study.skipped, "wall_time_s": study.wall_time}
    write_json(out / f"{study.name}.json", meta)
    written.append(out / f"{study.name}.json")
    if fig is not None:
        path = out / f"{study.name}.png"
        write_atomic(path, lambda fh: fig.savefig(fh, format="png"))
        written.append(path)
    return written


def plot_study(study: Study, path: str | Path) -> Path:
    """One PNG per study (errors in percent), written atomically."""
    fig = _figure(study)
    write_atomic(Path(path), lambda fh: fig.savefig(fh, format="png"))
    return Path(path)


def _figure(study: Study):
    if study.name == "thickness":
        return _thickness_figure(study)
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
    return fig


def _plot_errors_and_laws(ax, study: Study, x: np.ndarray, curves, fit_key, x_range,
                          law: str) -> None:
    """|column| (%) of each (column, label) of ``curves`` against ``x``, log-log, with its
    fitted power law ``100 C x^k`` (``study.fits[fit_key(column)]``) drawn over
    ``x_range(ok, fit)``; ``law``: its legend, formatted with the exponent ``k``."""
    for key, label in curves:
        y = np.abs(study.column(key)) * 100
        ok = np.isfinite(x) & np.isfinite(y) & (y > 0)
        if not ok.any():
            continue
        (line,) = ax.loglog(x[ok], y[ok], "o", label=label)
        fit = study.fits.get(fit_key(key))
        if fit:
            xs = np.geomspace(*x_range(ok, fit), 50)
            ax.loglog(xs, 100 * fit["prefactor"] * xs ** fit["exponent"], "-",
                      color=line.get_color(), lw=1, label=law.format(k=fit["exponent"]))


def _plot_finite_size(ax, study: Study) -> None:
    x = study.column("a_over_Rs")
    _plot_errors_and_laws(ax, study, x, PLOTTED, lambda key: key,
                          lambda ok, fit: (x[ok].min(), x[ok].max()), "fit ~ (a/R_s)^{k:.2f}")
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


#: the thickness study's curves: column, label (the FEM comparison is drawn apart)
THICKNESS_PLOTTED = (
    ("apparent_E", "apparent E (Hertz fit)"),
    ("pull_off", "pull-off force"),
    ("dissipation", "dissipated energy"),
    ("max_contact_radius", "max contact radius"),
)


def _thickness_figure(study: Study):
    """|error| (%) against chi (left, with the published corrections) and a/t (right)."""
    fig, axes = new_figure(figsize=(13.0, 4.6), dpi=110, ncols=2)
    for ax, x_name, x_label in ((axes[0], "chi", "chi = sqrt(R delta) / t"),
                                (axes[1], "a_over_t", "contact radius / thickness  a / t")):
        x, chi = study.column(x_name), study.column("chi")
        _plot_errors_and_laws(
            ax, study, x, THICKNESS_PLOTTED,
            lambda key, x_name=x_name: key if x_name == "chi" else f"{key} vs a/t",
            lambda ok, fit, x=x, chi=chi: (x[ok].min(), x[ok & (chi <= fit["chi_max"])].max()),
            "fit ~ x^{k:.2f}")
        for key, label, style in (("dimitriadis_apparent_E", "Dimitriadis 2002 (same fit)", "k--"),
                                  ("garcia_apparent_E", "Garcia & Garcia 2018 (same fit)", "k:")):
            y = np.abs(study.column(key)) * 100
            ok = np.isfinite(x) & np.isfinite(y) & (y > 0)
            if ok.sum() > 1:
                ax.loglog(x[ok], y[ok], style, lw=1.2, label=label)
        for key, label, marker in (("fem_apparent_E", "kernel vs FEM layer: apparent E", "x"),
                                   ("fem_pull_off", "kernel vs FEM layer: pull-off", "+")):
            y = np.abs(study.column(key)) * 100
            ok = np.isfinite(x) & np.isfinite(y) & (y > 0)
            if ok.any():
                ax.loglog(x[ok], y[ok], marker, color="k", ms=8, label=label)
        ax.set_xlabel(x_label)
        ax.set_ylabel("|error of the half-space assumption| (%)")
        ax.grid(True, which="both", alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="center right", fontsize=7)
    fig.suptitle(study.title, fontsize=9)
    fig.tight_layout(rect=(0.0, 0.0, 0.8, 1.0))  # the legend beside the panels, over no data
    return fig
