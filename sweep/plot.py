"""Standard views of a finished (or partly finished) sweep folder.

``pull_off.png``: pull-off force / JKR and the absolute pull-off force
against the swept quantity (``drive.speed`` when it is swept), one line
per combination of the other swept keys (e.g. per Hamaker constant);
points without the x key (the static ``[[cases]]`` of docs/model.md §8 case 7)
are drawn as dashed horizontal reference lines of the same colour.
``dissipation.png``: dissipated energy and maximum contact radius, the
same way. Failed cases are left out and counted in the title.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from sweep.store import SweepStore
from vecontact.io import write_atomic

__all__ = ["load_rows", "plot_sweep"]

log = logging.getLogger(__name__)

UNITS = {
    "drive.speed": "m/s", "drive.turn": "m", "drive.start": "m", "forces.hamaker": "J",
    "forces.z0": "m", "geometry.radius": "m", "material.E_inf": "Pa", "material.E_0": "Pa",
    "material.E": "Pa", "material.tau": "s",
}
IGNORED_SERIES_KEYS = ("drive.kind",)


def load_rows(out_dir: str | Path) -> tuple[list[str], list[dict[str, Any]]]:
    """The override keys and one dict per point with a record (typed values)."""
    store = SweepStore(out_dir)
    spec = json.loads((store.out / "sweep.json").read_text())
    records = store.load_records()
    keys: dict[str, None] = {}
    rows = []
    for point in spec["points"]:
        keys.update(dict.fromkeys(point["overrides"]))
        rec = records.get(point["key"])
        if rec is not None:
            rows.append({"overrides": point["overrides"], "status": rec["status"],
                         **(rec.get("metrics") or {})})
    return list(keys), rows


def _numeric(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _x_key(keys: list[str], rows: list[dict[str, Any]]) -> str | None:
    counts = {}
    for k in keys:
        values = {r["overrides"].get(k) for r in rows}
        if all(_numeric(v) or v is None for v in values):
            counts[k] = len(values - {None})
    if counts.get("drive.speed", 0) > 1:
        return "drive.speed"
    best = max(counts, key=counts.get, default=None)
    return best if best is not None and counts[best] > 1 else None


def _label(series: tuple, series_keys: list[str]) -> str:
    return ", ".join(f"{k.split('.')[-1]}={v:.3g}" if _numeric(v) else f"{k.split('.')[-1]}={v}"
                     for k, v in zip(series_keys, series, strict=True)) or "sweep"


def _panel(ax, metric: str, scale: float, ylabel: str, x_key: str, series_keys: list[str],
           rows: list[dict[str, Any]], log_x: bool) -> None:
    groups: dict[tuple, list] = {}
    for r in rows:
        series = tuple(r["overrides"].get(k) for k in series_keys)
        groups.setdefault(series, []).append(r)
    def order(item):
        return tuple((0, v, "") if _numeric(v) else (1, 0, str(v)) for v in item[0])

    for i, (series, members) in enumerate(sorted(groups.items(), key=order)):
        color = f"C{i % 10}"
        pts = sorted((r["overrides"][x_key], r[metric]) for r in members
                     if r["overrides"].get(x_key) is not None and r.get(metric) is not None)
        if pts:
            xs, ys = zip(*pts, strict=True)
            ax.plot(xs, [y * scale for y in ys], "o-", color=color, ms=4, label=_label(series, series_keys))
        for r in members:
            if r["overrides"].get(x_key) is None and r.get(metric) is not None:
                ax.axhline(r[metric] * scale, color=color, ls="--", lw=1,
                           label=f"{_label(series, series_keys)} (reference)")
    if log_x:
        ax.set_xscale("log")
    unit = UNITS.get(x_key)
    ax.set_xlabel(f"{x_key} ({unit})" if unit else x_key)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def plot_sweep(out_dir: str | Path) -> list[Path]:
    """Draw the standard views into ``out_dir``; return the PNG paths."""
    from vecontact.plots import new_figure

    out = Path(out_dir)
    keys, rows = load_rows(out)
    ok = [r for r in rows if r["status"] == "ok"]
    n_failed = len(rows) - len(ok)
    x_key = _x_key(keys, ok)
    if x_key is None:
        log.warning("nothing to plot: no swept numeric key with more than one value")
        return []
    series_keys = [k for k in keys if k != x_key and k not in IGNORED_SERIES_KEYS]
    xs = [r["overrides"][x_key] for r in ok if r["overrides"].get(x_key) is not None]
    log_x = min(xs) > 0 and max(xs) / min(xs) >= 100
    note = f" ({n_failed} failed cases not shown)" if n_failed else ""
    paths = []
    views = {
        "pull_off.png": (("pull_off_over_jkr", 1.0, "pull-off / (1.5 pi R gamma)"),
                         ("pull_off_force_N", 1e9, "pull-off force (nN)")),
        "dissipation.png": (("dissipated_energy_J", 1e18, "dissipated energy (aJ)"),
                            ("max_contact_radius_m", 1e9, "max contact radius (nm)")),
    }
    for name, panels in views.items():
        fig, axes = new_figure((11, 4.2), nrows=1, ncols=2)
        fig.set_layout_engine("constrained")
        for ax, (metric, scale, ylabel) in zip(axes, panels, strict=True):
            _panel(ax, metric, scale, ylabel, x_key, series_keys, ok, log_x)
        axes[0].legend(fontsize=7)
        fig.suptitle(f"sweep: {len(ok)} cases{note}")
        write_atomic(out / name, lambda fh, fig=fig: fig.savefig(fh, dpi=120, format="png"))
        paths.append(out / name)
    return paths
