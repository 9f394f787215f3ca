"""One `vecontact compare` run: both solvers, the studies, the report.

:func:`run_compare` is what the command line calls; it takes the solvers
as a parameter (a :class:`RunCache`) so that it can be exercised with
stand-ins. Everything is written to ``out_dir``: ``case.csv`` (the
metrics of the case itself), ``<study>.csv/.json/.png``, ``case.png``,
``report.md``, ``report.html`` and ``verdicts.csv``.
"""

from __future__ import annotations

import csv
import io
import logging
from dataclasses import dataclass, field
from pathlib import Path

from compare.metrics import Comparison, compare_results
from compare.plots import plot_overlay
from compare.report import build_report, write_report
from compare.runner import RunCache
from compare.studies import STUDIES, write_study
from compare.studies.common import Study
from compare.studies.convergence import HALFSPACE_LEVELS, REDUCED_LEVELS
from compare.studies.finite_size import REDUCED_SPHERE_RADII
from compare.studies.thickness import REDUCED_CHIS, REDUCED_FEM_CHIS
from compare.studies.variants import REDUCED_POISSON
from compare.verdicts import Verdict, case_verdicts, study_verdicts
from vecontact.case import Case
from vecontact.errors import SolverError
from vecontact.io import write_atomic_text

__all__ = ["ALL_STUDIES", "CompareRun", "DEFAULT_SETTINGS", "DEFAULT_STUDIES", "REDUCED_SETTINGS",
           "run_compare"]

log = logging.getLogger(__name__)

#: the study names `--study` accepts, besides "case" (the case itself)
ALL_STUDIES = tuple(STUDIES)
#: what plain `vecontact compare` runs besides the case: the half-space
#: convergence (each FEM study is many FEM runs; ask for it by name)
DEFAULT_STUDIES = ("convergence",)
DEFAULT_SETTINGS = {"convergence": {"levels": HALFSPACE_LEVELS}}
#: settings of the reduced (CI-sized) studies
REDUCED_SETTINGS = {
    "finite_size": {"sphere_radii": REDUCED_SPHERE_RADII},
    "poisson_holder": {"poissons": REDUCED_POISSON, "holders": ("equator",)},
    "relaxation": {"poissons": (0.3,)},
    "convergence": {"levels": REDUCED_LEVELS},
    "thickness": {"chis": REDUCED_CHIS, "fem_chis": REDUCED_FEM_CHIS},
}


@dataclass
class CompareRun:
    """What one run produced (also written to disk)."""

    comparison: Comparison | None
    studies: list[Study] = field(default_factory=list)
    verdicts: list[Verdict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    fem_missing: str | None = None
    #: runs that failed (the case comparison, study variants): the CLI exits 1 on any
    failures: list[str] = field(default_factory=list)


def _metrics_csv(cmp: Comparison) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["metric", "value", "unit", "absolute", "reference", "status", "note"])
    for m in cmp.metrics.values():
        w.writerow(["" if v is None else (f"{v:.8g}" if isinstance(v, float) else v)
                    for v in (m.name, m.value, m.unit, m.absolute, m.reference, m.status, m.note)])
    return buf.getvalue()


def run_compare(
    case: Case, out_dir: str | Path, *, studies=ALL_STUDIES, include_case: bool = True,
    cache: RunCache | None = None, reduced: bool = False, plots: bool = True,
    settings: dict[str, dict] | None = None,
) -> CompareRun:
    """Compare the solvers on ``case``, run ``studies``, write the report.

    Parameters
    ----------
    case : Case
        The case; every study varies it.
    out_dir : path
        Output folder (created).
    studies : sequence of str
        Names from :data:`ALL_STUDIES`.
    include_case : bool
        Also compare the two solvers on ``case`` itself.
    cache : RunCache, optional
        Solvers and memoized runs (default: the real solvers).
    reduced : bool
        Use :data:`REDUCED_SETTINGS` (fewer variants, for tests).
    plots : bool
        Write PNGs (and put them in the report).
    settings : dict, optional
        Study name -> keyword arguments (override the study defaults).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cache = cache or RunCache()
    run = CompareRun(comparison=None)
    images: dict[str, Path] = {}
    if not cache.has("fem"):
        run.fem_missing = cache.missing_reason("fem")
        run.notes.append(f"The FEM solver is not available: {run.fem_missing}. Only the "
                         "half-space parts were run.")
    if include_case and cache.has("fem"):
        try:
            hs, fe = cache.run("halfspace", case), cache.run("fem", case)
        except SolverError as exc:
            run.notes.append(f"The comparison on the case itself failed: {exc}")
            run.failures.append(f"case: {exc}")
        else:
            run.comparison = compare_results(hs, fe, test_label="half-space", reference_label="FEM")
            run.verdicts += case_verdicts(run.comparison)
            write_atomic_text(out / "case.csv", _metrics_csv(run.comparison))
            run.files.append(out / "case.csv")
            if plots:
                images["case"] = plot_overlay({"half-space": hs, "FEM": fe}, out / "case.png")
    for name in studies:
        kwargs = dict(REDUCED_SETTINGS.get(name, {})) if reduced else {}
        kwargs.update((settings or {}).get(name, {}))
        log.info("study %s", name)
        study = STUDIES[name](case, cache=cache, **kwargs)
        run.studies.append(study)
        run.failures += [f"{name}: {f}" for f in study.failures]
        run.files += write_study(study, out, plots=plots)
        if plots and (out / f"{name}.png").exists() and study.rows:
            images[name] = out / f"{name}.png"
        run.verdicts += study_verdicts(study)
    rep = build_report(case, comparison=run.comparison, studies=run.studies, verdicts=run.verdicts,
                       images=images, notes=run.notes)
    run.files += list(write_report(rep, out))
    log.info("compare: %d runs, %.1f s in solvers", cache.n_runs, cache.wall_time)
    return run
