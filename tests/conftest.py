"""Settings of the test session: one BLAS thread per worker, and the files longest first."""

from __future__ import annotations

import json
import os
from collections import defaultdict
from pathlib import Path

import pytest

_BLAS_LIMIT = pytest.StashKey()
#: seconds each test file took (all phases, one worker), for the order of the files: written by
#: ``python -m pytest --record-durations`` (a run of some files updates theirs); a file not
#: listed counts as the median
DURATIONS = Path(__file__).with_name("durations.json")


def pytest_addoption(parser):
    parser.addoption("--record-durations", action="store_true",
                     help=f"write each test file's run time to {DURATIONS.name}")


def pytest_configure(config):
    # pytest-xdist runs one worker per core (pyproject.toml): a BLAS thread pool in every worker
    # on top of that oversubscribes the cores, and OpenBLAS threads that spin while they wait
    # cost CPU time the other worker needs. The solvers limit themselves to one BLAS thread
    # already; this covers the tests that call the numerics below them. Subprocesses inherit
    # the variables; the libraries already loaded are limited through threadpoolctl.
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    import numpy  # noqa: F401  (load the BLAS libraries, so that the limit reaches them)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    config.stash[_BLAS_LIMIT] = threadpool_limits(limits=1, user_api="blas")



def _file_of(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def pytest_collection_modifyitems(config, items):
    # The workers take whole files (--dist loadfile) in this order: longest first, so that the
    # last files to start are short ones and both workers end together (longest processing
    # time first; in collection order, a 35 s file that started last kept one worker busy for
    # 35 s after the other had finished). pyproject.toml turns off xdist's own reordering by
    # test count, which would undo it.
    if not DURATIONS.exists():
        return
    cost = json.loads(DURATIONS.read_text())
    known = sorted(cost.values())
    default = known[len(known) // 2] if known else 0.0
    # a stable sort: each file's tests stay together and in order, equal files in theirs
    items.sort(key=lambda item: -cost.get(_file_of(item.nodeid), default))


#: seconds per test file, summed on the controller from every worker's reports (None: not asked)
_recorded_durations: defaultdict[str, float] | None = None


def pytest_runtest_logreport(report):
    if _recorded_durations is not None:
        _recorded_durations[_file_of(report.nodeid)] += report.duration


def pytest_sessionstart(session):
    global _recorded_durations
    if session.config.getoption("--record-durations") and not os.environ.get("PYTEST_XDIST_WORKER"):
        _recorded_durations = defaultdict(float)


def pytest_sessionfinish(session, exitstatus):
    if _recorded_durations and exitstatus == 0:
        # a run of some files updates theirs; the files that are gone drop out
        known = json.loads(DURATIONS.read_text()) if DURATIONS.exists() else {}
        here = Path(session.config.rootpath)
        cost = {k: v for k, v in known.items() if (here / k).exists()}
        cost.update({k: round(v, 1) for k, v in _recorded_durations.items()})
        text = json.dumps(dict(sorted(cost.items())), indent=1) + "\n"
        partial = DURATIONS.with_suffix(".partial")
        partial.write_text(text)
        partial.replace(DURATIONS)
