"""The `vecontact compare` report: Markdown and self-contained HTML.

The report is a list of blocks (heading, paragraph, table, image) that
two renderers turn into ``report.md`` (images linked as files beside it)
and ``report.html`` (images embedded as base64 PNG, no external files).
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass, field
from pathlib import Path

from compare.metrics import Comparison
from compare.studies.common import Study
from compare.verdicts import RULES, Verdict
from vecontact.case import Case
from vecontact.io import write_atomic_text

__all__ = ["Report", "build_report", "format_verdicts", "write_report"]

VERDICT_HEADER = ["scope", "quantity", "value", "threshold", "verdict", "in words"]


@dataclass
class Report:
    """Blocks: ("h", level, text) | ("p", text) | ("table", header, rows) | ("img", path, caption)."""

    title: str
    blocks: list[tuple] = field(default_factory=list)
    verdicts: list[Verdict] = field(default_factory=list)


def _metric_rows(cmp: Comparison) -> list[list[str]]:
    rows = []
    for m in cmp.metrics.values():
        if m.value is None:
            value = m.status
        elif m.unit == "":
            value = f"{100 * m.value:.4g} %"
        elif m.unit == "m":
            value = f"{m.value * 1e9:.4g} nm"
        else:
            value = f"{m.value:.4g} {m.unit}"
        rows.append([m.name, value, m.note])
    return rows


def _study_rows(study: Study) -> tuple[list[str], list[list[str]]]:
    cols = [c for c in study.columns if c != "undefined"]
    rows = []
    for r in study.rows:
        cells = []
        for c in cols:
            v = r.get(c)
            unit = study.units.get(c, "")
            if v is None:
                cells.append("-")
            elif isinstance(v, float) and unit.startswith("1") and c not in ("poisson", "factor"):
                cells.append(f"{100 * v:.3g} %")
            elif isinstance(v, float):
                cells.append(f"{v:.4g}")
            else:
                cells.append(str(v))
        rows.append(cells)
    header = [f"{c} [%]" if study.units.get(c, "").startswith("1") and c not in ("poisson", "factor")
              else (f"{c} [{study.units[c]}]" if study.units.get(c) else c) for c in cols]
    return header, rows


def build_report(
    case: Case, *, comparison: Comparison | None, studies: list[Study], verdicts: list[Verdict],
    images: dict[str, Path], notes: list[str] = (),
) -> Report:
    """Assemble the report from the results of one `vecontact compare` run.

    ``images`` maps a block key (``"case"`` or a study name) to a PNG.
    """
    rep = Report("vecontact compare: the error of the half-space approximation", verdicts=verdicts)
    b = rep.blocks
    b.append(("h", 1, rep.title))
    b.append(("p", "Differences are half-space minus FEM. Relative force differences are taken "
                   "against the FEM pull-off force. Verdicts follow the thresholds listed at the end."))
    for note in notes:
        b.append(("p", note))
    b.append(("h", 2, "Verdicts"))
    b.append(("table", VERDICT_HEADER, [v.as_row() for v in verdicts] or [["-"] * 6]))
    b.append(("h", 2, "Case"))
    b.append(("code", json.dumps(case.to_dict(), indent=2, default=str)))
    if comparison is not None:
        b.append(("h", 2, "Half-space against FEM on this case"))
        b.append(("table", ["metric", "value", "note"], _metric_rows(comparison)))
        if "case" in images:
            b.append(("img", images["case"], "force, central deformation and contact radius"))
    for study in studies:
        b.append(("h", 2, study.title))
        if study.skipped:
            b.append(("p", f"Not run: {study.skipped}"))
            continue
        header, rows = _study_rows(study)
        b.append(("table", header, rows or [["-"] * len(header)]))
        for text in study.notes + [f"failed: {f}" for f in study.failures]:
            b.append(("p", text))
        if study.name in images:
            b.append(("img", images[study.name], study.title))
        b.append(("p", f"Data: {study.name}.csv; fits and notes: {study.name}.json "
                       f"({study.wall_time:.1f} s)."))
    b.append(("h", 2, "Verdict thresholds"))
    b.append(("table", ["metric", "quantity", "agrees when |difference| <="],
              [[r.metric, r.label, r.format(r.threshold)] for r in RULES]))
    return rep


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    esc = [[str(c).replace("|", "\\|") for c in row] for row in [header, *rows]]
    lines = ["| " + " | ".join(esc[0]) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in esc[1:]]
    return "\n".join(lines)


def to_markdown(rep: Report, base: Path) -> str:
    out = []
    for block in rep.blocks:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + block[2])
        elif kind == "p":
            out.append(block[1])
        elif kind == "code":
            out.append("```json\n" + block[1] + "\n```")
        elif kind == "table":
            out.append(_md_table(block[1], block[2]))
        elif kind == "img":
            rel = Path(block[1]).resolve().relative_to(base.resolve()) if Path(block[1]).is_absolute() \
                else Path(block[1])
            out.append(f"![{block[2]}]({rel.as_posix()})")
    return "\n\n".join(out) + "\n"


def to_html(rep: Report) -> str:
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(rep.title)}</title>",
             "<style>body{font-family:sans-serif;max-width:70em;margin:auto}"
             "table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #ccc;"
             "padding:2px 6px}img{max-width:100%}</style></head><body>"]
    for block in rep.blocks:
        kind = block[0]
        if kind == "h":
            parts.append(f"<h{block[1]}>{e(block[2])}</h{block[1]}>")
        elif kind == "p":
            parts.append(f"<p>{e(block[1])}</p>")
        elif kind == "code":
            parts.append(f"<pre>{e(block[1])}</pre>")
        elif kind == "table":
            head = "".join(f"<th>{e(str(c))}</th>" for c in block[1])
            body = "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>"
                           for row in block[2])
            parts.append(f"<table><tr>{head}</tr>{body}</table>")
        elif kind == "img":
            data = base64.b64encode(Path(block[1]).read_bytes()).decode()
            parts.append(f"<figure><img alt='{e(block[2])}' src='data:image/png;base64,{data}'>"
                         f"<figcaption>{e(block[2])}</figcaption></figure>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_report(rep: Report, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``report.md``, ``report.html`` and ``verdicts.csv``; return the first two."""
    out = Path(out_dir)
    md, page = out / "report.md", out / "report.html"
    write_atomic_text(md, to_markdown(rep, out))
    write_atomic_text(page, to_html(rep))
    lines = [",".join(VERDICT_HEADER)]
    for v in rep.verdicts:
        lines.append(",".join('"' + c.replace('"', '""') + '"' for c in v.as_row()))
    write_atomic_text(out / "verdicts.csv", "\n".join(lines) + "\n")
    return md, page


def format_verdicts(verdicts: list[Verdict]) -> str:
    """The verdict table as plain text (for the terminal)."""
    if not verdicts:
        return "  (no verdicts: nothing was compared)"
    rows = [["scope", "quantity", "value", "threshold", "verdict"]] + [v.as_row()[:5] for v in verdicts]
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    lines = ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  " + "  ".join("-" * w for w in widths))
    return "\n".join(lines)
