"""Parameter sweeps (``vecontact sweep``): many cases, resumable, on processes or Dask.

A sweep file (:mod:`sweep.spec`) defines the points: overrides of
a base case. :func:`run_sweep` runs the points that have no record yet on
an executor (:mod:`sweep.execute`) and writes each case's record
and output folder as it finishes, plus a tidy table
(:mod:`sweep.store`). :mod:`sweep.plot` draws the
standard views.
"""

from sweep.execute import DaskExecutor, ProcessExecutor, SerialExecutor
from sweep.runner import SweepReport, run_sweep
from sweep.spec import DEFAULT_SWEEP_TOML, SweepSpec, load_sweep, parse_sweep

__all__ = [
    "DEFAULT_SWEEP_TOML",
    "DaskExecutor",
    "ProcessExecutor",
    "SerialExecutor",
    "SweepReport",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
]
