"""The error of the half-space approximation, and the published figures.

- :mod:`compare.metrics`: differences between two Results of one case.
- :mod:`compare.studies`: finite size, Poisson/holder, relaxation,
  convergence (each a table + plot).
- :mod:`compare.verdicts`, :mod:`compare.report`: thresholds, verdicts,
  the Markdown/HTML report of ``vecontact compare``.
- :mod:`compare.figures`: the seven figures of docs/model.md §8
  (``vecontact figures``).

``compare`` depends on both solvers; nothing depends on ``compare``.
Submodules are imported on use (``import compare`` loads no solver).
"""

__all__ = ["figures", "metrics", "report", "runner", "studies", "verdicts"]
