"""Where a sweep's tasks run: in this process, on a local Dask cluster, or on an existing one.

``workers = 1`` runs the tasks here, one after the other, without Dask (for debugging, and the
reference the others are compared with).  Otherwise a ``dask.distributed.LocalCluster`` of
``workers`` single-threaded worker processes on 127.0.0.1 is started and closed by the sweep; or,
with a scheduler address, the tasks go to that cluster (its workers need designer installed and
a C compiler, or the same file system as this machine: each loads the loop's library from the
compile cache, or rebuilds it from the sources it is sent).  Each worker receives each loop once
(``scatter(..., broadcast=True)``) and then only the tasks' numbers.
"""

from __future__ import annotations

import logging
import os
import time
from typing import Self

from ..errors import DesignerError
from .tasks import run_task

__all__ = ["Session", "default_workers", "execute"]

#: seconds to wait for a scheduler given by address
CONNECT_TIMEOUT = 10


def default_workers() -> int:
    """One worker per core."""
    return max(1, os.cpu_count() or 1)


def execute(loops: dict, tasks: list, workers: int | None = None, scheduler: str | None = None, progress=None,
            cluster: bool | None = None):
    """Run ``tasks`` (:class:`~designer.sweep.tasks.Task`) on ``loops`` (law -> CompiledLoop):
    in-process for one worker, on Dask otherwise (``cluster=True``: on Dask even for one).

    Returns ``(results, info)``: the task results in task order and ``{"backend", "workers",
    "seconds", "c_seconds"}`` (``seconds``: from the first task sent to the last result; the
    start-up of a local cluster is in ``startup_seconds``)."""
    if scheduler is None and (workers or default_workers()) == 1 and not cluster:
        t0 = time.perf_counter()
        out = []
        for task in tasks:
            out.append(run_task(loops[task.law], task))
            if progress is not None:
                progress.advance(len(task.runs), task.law)
        return out, {"backend": "in-process", "workers": 1, "seconds": time.perf_counter() - t0,
                     "startup_seconds": 0.0, "c_seconds": sum(r["c_seconds"] for r in out)}  # fmt: skip
    return _dask(loops, tasks, workers, scheduler, progress)


def _connect(workers, scheduler):
    """``(client, cluster, backend)``: a client of the scheduler at ``scheduler``, or of a new
    ``LocalCluster`` of ``workers`` single-threaded processes on 127.0.0.1 (``cluster``, None for a
    scheduler: the caller closes what it started)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # a core dependency; say so rather than fail deep inside
        raise DesignerError(f"the sweep engine needs dask.distributed ({exc}); pip install 'dask[distributed]'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT), None, f"dask scheduler {scheduler}"
        except (OSError, TimeoutError) as exc:
            raise DesignerError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
    n = workers or default_workers()
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=logging.ERROR)  # fmt: skip
    return Client(cluster), cluster, "dask LocalCluster"


def _worker_count(client) -> int:
    """The workers of ``client``'s cluster, waiting (up to :data:`CONNECT_TIMEOUT`) for the first."""
    n_workers = len(client.scheduler_info().get("workers", {}))
    if n_workers == 0:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        n_workers = len(client.scheduler_info().get("workers", {}))
    return n_workers


def _dask(loops, tasks, workers, scheduler, progress):
    from_import = time.perf_counter()
    cluster = None
    try:
        client, cluster, backend = _connect(workers, scheduler)
        from dask.distributed import as_completed  # importable: _connect checked

        with client:
            n_workers = _worker_count(client)
            startup = time.perf_counter() - from_import
            t0 = time.perf_counter()
            shipped = {law: client.scatter(loop, broadcast=True) for law, loop in loops.items()}
            futures = [client.submit(run_task, shipped[t.law], t, pure=False) for t in tasks]
            order = {f.key: i for i, f in enumerate(futures)}
            out = [None] * len(tasks)
            for fut in as_completed(futures):
                i = order[fut.key]
                try:
                    out[i] = fut.result()
                except Exception as exc:  # a worker's failure, reported as the tool's
                    raise DesignerError(f"a sweep task failed on a worker: {type(exc).__name__}: {exc}") from None
                if progress is not None:
                    progress.advance(len(tasks[i].runs), tasks[i].law)
            seconds = time.perf_counter() - t0
    finally:
        if cluster is not None:
            cluster.close()
    return out, {"backend": backend, "workers": n_workers, "seconds": seconds, "startup_seconds": startup,
                 "c_seconds": sum(r["c_seconds"] for r in out)}  # fmt: skip


class Session:
    """One backend for many rounds of work (``designer tune``'s batches): in this process for one
    worker (without Dask), else on a ``LocalCluster`` of ``workers`` processes on 127.0.0.1 or on
    the cluster of ``scheduler``, started once and closed at the end of the ``with`` block.

    :meth:`ship` sends an object to every worker once; :meth:`map` runs ``fn(*shipped, payload)``
    for each task and returns the results in task order, whatever order they finish in.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, cluster: bool | None = None):
        self.local = scheduler is None and (workers or default_workers()) == 1 and not cluster
        self._workers, self._scheduler = workers, scheduler
        self.client = self._cluster = None
        self.backend, self.workers, self.startup_seconds = "in-process", 1, 0.0
        self._shipped: dict = {}

    def __enter__(self) -> Self:
        if not self.local:
            t0 = time.perf_counter()
            self.client, self._cluster, self.backend = _connect(self._workers, self._scheduler)
            self.workers = _worker_count(self.client)
            self.startup_seconds = time.perf_counter() - t0
        return self

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()
        return False

    def ship(self, key, obj) -> None:
        """Make ``obj`` known to the workers as ``key`` (sent once to each)."""
        self._shipped[key] = obj if self.local else self.client.scatter(obj, broadcast=True)

    def map(self, fn, tasks, progress=None) -> list:
        """``[fn(*[shipped[k] for k in keys], payload) for keys, payload in tasks]``, in task order;
        ``progress.step`` after each result."""
        if self.local:
            out = []
            for keys, payload in tasks:
                out.append(fn(*[self._shipped[k] for k in keys], payload))
                if progress is not None:
                    progress.step()
            return out
        from dask.distributed import as_completed

        futures = [self.client.submit(fn, *[self._shipped[k] for k in keys], payload, pure=False)
                   for keys, payload in tasks]  # fmt: skip
        order = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(futures)
        for fut in as_completed(futures):
            try:
                out[order[fut.key]] = fut.result()
            except Exception as exc:  # noqa: BLE001 -- a worker's failure, reported as the tool's
                raise DesignerError(f"a task failed on a worker: {type(exc).__name__}: {exc}") from None
            if progress is not None:
                progress.step()
        return out
