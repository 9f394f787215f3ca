"""Executors: run sweep cases and hand back each outcome as it completes.

Three executors share one protocol, ``run(tasks) -> iterator of Outcome``
(in completion order), and are context managers:

- :class:`SerialExecutor`: in this process, one case after the other.
- :class:`ProcessExecutor`: a pool of local worker processes (``spawn``).
- :class:`DaskExecutor`: Dask distributed, a LocalCluster by default or
  an existing cluster by scheduler address.

A case that raises is an ``Outcome`` with ``status = "failed"`` and the
error, never an exception here. A worker process that dies (killed, out
of memory) while running a case costs only that case's attempt: the
process pool is rebuilt and the cases it was running are tried again,
alone, up to ``max_worker_deaths`` times, then recorded as failed
(``error_type = "WorkerDied"``). Dask retries them itself (its
``distributed.scheduler.allowed-failures``, 3 by default) and then
reports ``KilledWorker``, recorded the same way.
"""

from __future__ import annotations

import datetime
import logging
import os
import socket
import threading
import time
import traceback
import uuid
import warnings
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vecontact.case import Case
from vecontact.errors import CaseError, SolverError
from vecontact.result import Result
from vecontact.run import run_case

__all__ = [
    "DaskExecutor",
    "EXECUTORS",
    "Outcome",
    "ProcessExecutor",
    "SerialExecutor",
    "Task",
    "limit_worker_threads",
    "run_point",
]

log = logging.getLogger(__name__)

#: environment of worker processes: one BLAS/OpenMP thread each (many
#: threads on few shared cores are far slower than one)
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def limit_worker_threads() -> None:
    """Set :data:`WORKER_ENV` (unless already set) for processes started from here."""
    for name, value in WORKER_ENV.items():
        os.environ.setdefault(name, value)


@dataclass(frozen=True)
class Task:
    """One case to run: its key, the resolved case, the solver name.

    ``call`` (a picklable module-level function) runs the task instead of
    the case's solver: ``call(task)`` returns the outcome's ``result``
    (``payload`` is its extra input). Its exceptions are failures like
    the solver's.
    """

    key: str
    case: Case
    solver: str
    label: str = ""
    call: Callable[[Task], Any] | None = None
    payload: Any = None


@dataclass(frozen=True)
class Outcome:
    """What running one task gave: a Result, or the error as data.

    Times: ``wall_time_s`` is the solver's own run time, ``elapsed_s``
    the time inside :func:`run_point` and ``cpu_s`` the CPU time of the
    worker process during it (all s); ``started_at`` and
    ``finished_at`` are ISO 8601 UTC; ``worker`` is ``host:pid``.
    """

    key: str
    status: str  # "ok" | "failed"
    result: Result | Any = None  # a Result, or what the task's ``call`` returned
    error_type: str | None = None
    error: str | None = None
    traceback: str | None = None
    wall_time_s: float | None = None
    elapsed_s: float | None = None
    cpu_s: float | None = None
    worker: str | None = None
    started_at: str | None = None
    finished_at: str | None = None
    warnings: tuple[str, ...] = ()


#: the failures a record names by their documented kind (a solver's subclass of one, such as
#: a start with no relaxed state, is recorded as that kind; its message says which)
ERROR_KINDS = (CaseError, SolverError)


def error_category(exc: BaseException) -> str:
    """``error_type`` of a failure: its documented kind, else its class name."""
    return next((kind.__name__ for kind in ERROR_KINDS if isinstance(exc, kind)),
                type(exc).__name__)


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds")


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_point(task: Task) -> Outcome:
    """Run one task and return its Outcome; exceptions become failed outcomes."""
    started, t0, cpu0 = _now(), time.perf_counter(), time.process_time()

    def spent() -> dict:
        return {"elapsed_s": time.perf_counter() - t0, "cpu_s": time.process_time() - cpu0,
                "finished_at": _now()}

    common = {"key": task.key, "worker": _worker_name(), "started_at": started}
    caught: list[warnings.WarningMessage] = []
    try:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = run_case(task.case, task.solver) if task.call is None else task.call(task)
    except Exception as exc:  # failures are data
        tb = None if isinstance(exc, CaseError | SolverError) else traceback.format_exc(limit=-8)
        log.info("case %s failed: %s: %s", task.key, type(exc).__name__, exc)
        return Outcome(
            status="failed", error_type=error_category(exc), error=str(exc) or repr(exc), traceback=tb,
            warnings=_distinct(caught), **spent(), **common,
        )
    return Outcome(
        status="ok", result=result, wall_time_s=getattr(result, "wall_time", None),
        warnings=_distinct(caught), **spent(), **common,
    )


def _distinct(caught: list[warnings.WarningMessage]) -> tuple[str, ...]:
    """Warnings of a case, each once (kept in its record, not printed)."""
    texts = (f"{w.category.__name__}: {w.message} ({Path(w.filename).name}:{w.lineno})" for w in caught)
    return tuple(dict.fromkeys(texts))[:20]


def died(task: Task, message: str) -> Outcome:
    """The Outcome of a case whose worker process died."""
    return Outcome(key=task.key, status="failed", error_type="WorkerDied", error=message,
                   finished_at=_now())


class SerialExecutor:
    """Run the cases one after the other in this process."""

    name = "serial"
    workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        for task in tasks:
            yield run_point(task)


def _watch_parent(parent_pid: int) -> None:
    """Worker initializer: exit when the sweep process is gone (e.g. SIGKILL)."""

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(3)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


class ProcessExecutor:
    """A pool of ``workers`` local processes, at most one case each at a time.

    Parameters
    ----------
    workers
        Number of worker processes (default: the CPU count).
    max_worker_deaths
        Attempts of a case whose worker dies before it is recorded failed.
    """

    name = "processes"

    def __init__(self, workers: int | None = None, *, max_worker_deaths: int = 2):
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.max_worker_deaths = max_worker_deaths
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        import multiprocessing

        limit_worker_threads()
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_watch_parent, initargs=(os.getpid(),),
        )

    def __enter__(self):
        self._pool = self._new_pool()
        return self

    def __exit__(self, exc_type, *exc) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if exc_type is not None:  # interrupted: do not wait for running cases
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
        else:
            pool.shutdown(wait=True)

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        if self._pool is None:
            raise RuntimeError("use ProcessExecutor as a context manager")
        queue, deaths, inflight = deque(tasks), Counter(), {}
        while queue or inflight:
            # fill free workers; a case whose worker died runs alone
            broken = False
            while queue and len(inflight) < self.workers:
                suspect_running = any(deaths[t.key] for t in inflight.values())
                if suspect_running or (deaths[queue[0].key] and inflight):
                    break
                task = queue.popleft()
                try:
                    inflight[self._pool.submit(run_point, task)] = task
                except BrokenProcessPool:  # broke since the last look: the task never ran
                    queue.appendleft(task)
                    broken = True
                    break
            if not broken:
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                broken = any(isinstance(f.exception(), BrokenProcessPool) for f in done)
            if broken:
                wait(inflight)  # a broken pool fails every future it holds
                done = set(inflight)
            for fut in done:
                task = inflight.pop(fut)
                exc = fut.exception()
                if exc is None:
                    yield fut.result()
                elif isinstance(exc, BrokenProcessPool):
                    deaths[task.key] += 1
                    if deaths[task.key] >= self.max_worker_deaths:
                        yield died(task, f"the worker process died {deaths[task.key]} times while "
                                   "running this case (killed, or crashed: e.g. out of memory)")
                    else:
                        log.warning("a worker died while running case %s; trying it again", task.key)
                        queue.appendleft(task)
                else:  # e.g. a result that cannot be sent back
                    yield Outcome(key=task.key, status="failed", error_type=error_category(exc),
                                  error=str(exc) or repr(exc), finished_at=_now())
            if broken:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()


class DaskExecutor:
    """Dask distributed: a LocalCluster, or the cluster at ``scheduler``.

    Parameters
    ----------
    workers
        LocalCluster worker processes (one thread each); default CPU count.
    scheduler
        Address of a running scheduler (``tcp://host:8786``); its workers
        need ``vecontact`` installed.
    client
        An existing ``distributed.Client`` to use (not closed here).
    """

    name = "dask"

    def __init__(self, workers: int | None = None, *, scheduler: str | None = None, client=None):
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.scheduler = scheduler
        self.client = client
        self._own: list = []

    def __enter__(self):
        if self.client is None:
            from distributed import Client, LocalCluster

            if self.scheduler:
                try:
                    self.client = Client(self.scheduler, timeout="20s")
                except (OSError, TimeoutError) as exc:
                    raise CaseError("--scheduler", f"cannot connect to {self.scheduler}: {exc}") from None
                self._own = [self.client]
            else:
                limit_worker_threads()
                cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR)
                self.client = Client(cluster)
                self._own = [self.client, cluster]
        n = len(self.client.scheduler_info().get("workers", {}))
        self.workers = n or self.workers  # what the cluster has now
        return self

    def __exit__(self, *exc) -> None:
        for obj in self._own:
            obj.close()
        if self._own:
            self.client = None
        self._own = []

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        tasks = list(tasks)
        if not tasks:
            return
        run_id = uuid.uuid4().hex[:8]
        futures = {
            self.client.submit(run_point, t, key=f"vecontact-case-{t.key}-{run_id}", pure=False): t
            for t in tasks
        }
        try:
            for fut in as_completed(futures):
                task = futures[fut]
                try:
                    yield fut.result()
                except KilledWorker as exc:
                    yield died(task, f"Dask workers died while running this case ({exc})")
                finally:
                    fut.release()
        finally:
            self.client.cancel(list(futures))


#: executor name -> class
EXECUTORS = {"serial": SerialExecutor, "processes": ProcessExecutor, "dask": DaskExecutor}
