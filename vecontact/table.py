"""Plain-text summary table printed after a run."""

from __future__ import annotations

from vecontact.observables import summary
from vecontact.result import Result

__all__ = ["format_summary"]


def _fmt(value, scale: float, unit: str, digits: int = 4) -> str:
    if value is None:
        return "n/a"
    return f"{value * scale:.{digits}g} {unit}"


def format_summary(result: Result) -> str:
    """A two-column table of the headline numbers and diagnostics."""
    s = summary(result)
    rows = [
        ("solver", f"{result.solver} / {result.method}"),
        ("pull-off force", _fmt(s["pull_off_force_N"], 1e9, "nN")),
        ("pull-off / JKR", _fmt(s["pull_off_over_jkr"], 1.0, "")),
        ("dissipated energy", _fmt(s["dissipated_energy_J"], 1e18, "aJ")),
        ("max contact radius", _fmt(s["max_contact_radius_m"], 1e9, "nm")),
        ("max force", _fmt(s["max_force_N"], 1e9, "nN")),
    ]
    for j in result.jumps:
        rows.append(
            (
                f"jump {j.kind}",
                f"h0 {j.h0 * 1e9:.4g} nm, F {j.force_before * 1e9:.4g} -> "
                f"{j.force_after * 1e9:.4g} nN, gap {j.h_center_before * 1e9:.3g} -> "
                f"{j.h_center_after * 1e9:.3g} nm",
            )
        )
    rows.append(("steps", str(s["n_steps"])))
    for key in ("n_rejected", "n_newton", "n_factorizations", "max_residual", "n_picard"):
        if key in result.diagnostics:
            v = result.diagnostics[key]
            rows.append((key.replace("_", " "), f"{v:.3g}" if isinstance(v, float) else str(v)))
    rows.append(("run time", f"{result.wall_time:.3g} s"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)
