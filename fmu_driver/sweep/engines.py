"""Where a sweep's runs execute: a local process pool, or a Dask distributed cluster.

Both engines take the same tasks and yield ``(task, row)`` as runs complete, in completion
order (the results are ordered by run afterwards, :mod:`.results`), and both call the same
worker function, :func:`fmu_driver.sweep.worker.run_task`:

* :class:`LocalPool`: ``N`` processes (:class:`concurrent.futures.ProcessPoolExecutor`, forked from a
  fork server that has imported the package, or spawned where there is none);
  the sweep's file bytes are given to each process once, by its initializer. A process that dies
  (an FMU that crashes the interpreter) breaks the pool: a new pool takes the runs left, the runs
  that were in flight are tried again alone (one process each), and a run whose process dies
  alone ``retries + 1`` times is recorded as failed.
* :class:`DaskCluster`: a :class:`distributed.Client` on a scheduler address (or a given
  client); the file bytes are scattered to the workers once (``broadcast=True``); the runs go
  in batches of about a second of work per Dask task (:func:`batch_size`), one row per
  run; during the sweep the workers' statistical profiler is paused, their malloc keeps
  freed memory, and the bookkeeping callbacks of workers, nannies and scheduler (the 20 ms
  event-loop tick, the 100 ms memory monitor) run once a second (:mod:`.dask_plugin`). A worker that dies
  has its tasks rescheduled by the scheduler; a task whose workers kept dying
  (``distributed.scheduler.allowed-failures``) comes back as ``KilledWorker``: the runs of a
  batch are tried again alone, and a run lost alone is submitted again ``retries`` times, then
  recorded as failed.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import tempfile
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from collections import deque
from typing import Any, Iterator

from ..errors import FmuDriverError
from .worker import WARM, run_batch, run_task, set_blobs, warm_up


def failed_row(task: dict[str, Any], error: str) -> dict[str, Any]:
    """The row of a run that produced none (its worker died, the cluster lost it)."""
    from .metrics import metric_values

    return {"id": task["id"], "status": "failed", "error": error, "traces": None,
            **metric_values({}), "wall_time_s": float("nan")}


class LocalPool:
    """``workers`` local processes (0: one per CPU); a run whose process died is tried ``retries`` more times."""

    def __init__(self, workers: int = 0, retries: int = 1) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.retries = retries
        self.name = f"local pool of {self.workers} process{'es' if self.workers > 1 else ''}"

    def map(self, tasks: list[dict[str, Any]], blobs: dict[str, bytes]) -> Iterator[tuple[dict, dict]]:
        """Run ``tasks``; yield ``(task, row)`` as each completes.

        A broken pool (a worker process died) fails every run not finished; those that had not
        started go back in the queue, those that had (the suspects) are run again alone, one
        process each, so that the run that kills its process is found and charged, and no other.
        """
        queue, solo, attempts = list(tasks), [], {}
        context = _context()
        with tempfile.TemporaryDirectory(prefix="fmu-driver-sweep-started-") as marks:
            while queue or solo:
                if solo:
                    batch, size = [solo.pop(0)], 1
                else:
                    batch, size, queue = queue, min(self.workers, len(queue)), []
                broken = []
                pool = ProcessPoolExecutor(max_workers=size, mp_context=context, initializer=set_blobs,
                                           initargs=(blobs, marks))
                try:
                    futures = {pool.submit(run_task, t): t for t in batch}
                    remaining = set(futures)
                    while remaining:
                        done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                        for f in done:
                            try:
                                row = f.result()
                            except BrokenProcessPool:
                                broken.append(futures[f])
                                continue
                            yield futures[f], row
                finally:
                    pool.shutdown(wait=False, cancel_futures=True)
                for task in broken:
                    if size > 1:
                        (solo if os.path.exists(os.path.join(marks, task["id"])) else queue).append(task)
                        continue
                    n = attempts[task["id"]] = attempts.get(task["id"], 0) + 1
                    if n > self.retries:
                        yield task, failed_row(task, f"its worker process died, {n} time{'s' * (n > 1)} "
                                               "running it alone (a crash in an FMU?)")
                    else:
                        solo.append(task)




def _context():
    """``forkserver`` where there is one (workers fork from a clean server that has imported
    :data:`fmu_driver.sweep.worker.WARM`: a new pool after a crash costs no fresh interpreter), else ``spawn``."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["fmu_driver.sweep.worker", *WARM])
        return ctx
    return multiprocessing.get_context("spawn")


#: the work one Dask task aims at [s]: Dask's own cost per task (1.7-4.7 ms of wall measured here,
#: ``bench_sweep.py``; 15 ms of CPU over the client's, scheduler's and worker's event loops with the
#: machine loaded, psutil) is then below 1-2 % of it, and the last batches still spread over the
#: workers (:func:`batch_size` shrinks them towards the end); 0.5 s gave one run per task at a load
#: where a lane-keeping run takes 0.3-0.4 s
BATCH_SECONDS = 1.0


class DaskCluster:
    """The runs as tasks of a Dask distributed cluster: ``scheduler`` is an address or a :class:`distributed.Client`.

    ``batch_seconds``: the work one Dask task aims at (:func:`batch_size`; 0: one run per task);
    ``tune_workers``: pause the workers' statistical profiler, let their malloc keep freed
    memory and slow the servers' bookkeeping callbacks during the sweep (:func:`_tune`).
    """

    def __init__(self, scheduler: Any, retries: int = 1, batch_seconds: float = BATCH_SECONDS,
                 tune_workers: bool = True) -> None:
        self.scheduler, self.retries, self.batch_seconds = scheduler, retries, batch_seconds
        self.tune_workers = tune_workers
        self.batches: list[list[str]] = []  # the run ids of each Dask task sent by the last map, in order
        self.name = f"Dask cluster at {getattr(scheduler, 'scheduler', None) and scheduler.scheduler.address or scheduler}"

    def map(self, tasks: list[dict[str, Any]], blobs: dict[str, bytes]) -> Iterator[tuple[dict, dict]]:
        """Run ``tasks`` on the cluster; yield ``(task, row)`` as each batch completes, one per run.

        Runs go in batches (:func:`fmu_driver.sweep.worker.run_batch`, sized by
        :func:`batch_size`), at most two batches per worker thread in flight, the next sent as
        one comes back; the first batches are single runs, which time a run. A run that fails
        is its own row, its batch-mates run on. A batch the scheduler gives up on
        (``KilledWorker``: its workers died) has its runs tried again alone, one at a time, not
        charged for it; a run lost alone is tried again ``retries`` times before it is
        recorded as failed: the runs that merely shared a worker with a crashing one complete.
        While the sweep runs, the workers' statistical profiler is paused, their malloc keeps
        freed memory and the servers' tick and memory monitor run once a second (:func:`_tune`;
        undone at the end).
        """
        distributed = require_distributed()
        own = not isinstance(self.scheduler, distributed.Client)
        try:
            client = distributed.Client(self.scheduler, timeout=30) if own else self.scheduler
        except OSError as err:
            raise FmuDriverError(f"--scheduler {self.scheduler}: cannot connect ({err}); expected the "
                                 "address of a running 'dask scheduler', e.g. tcp://host:8786") from None
        futures: dict[Any, list[dict]] = {}
        self.batches = []
        tag, undo = uuid.uuid4().hex[:8], []
        try:
            client.run(warm_up)  # the package's imports, once per worker, outside the runs' wall time
            if self.tune_workers:
                undo = _tune(client, f"fmu-driver-sweep-{tag}")
            queue, suspects = deque(tasks), deque()  # runs to send; runs lost, to try alone one at a time
            tries, alone_losses, shared = {}, {}, [None]
            timed = [0.0, 0]  # total wall time and count of the runs completed, for the batch size
            alone = None  # the batch of one suspect in flight
            done = distributed.as_completed()

            def files():
                """The scattered file bytes; scattered again when the workers holding them died."""
                if blobs and (shared[0] is None or shared[0].status != "finished"):
                    shared[0] = client.scatter([blobs], broadcast=True, hash=False)[0]
                return shared[0] if blobs else {}

            def submit(batch):
                f = client.submit(run_batch, batch, files(), pure=False,
                                  key=f"fmu-driver-run-{batch[0]['id']}-{tag}-{uuid.uuid4().hex[:6]}")
                futures[f] = batch
                self.batches.append([t["id"] for t in batch])
                done.add(f)
                return f

            threads = [0, -math.inf]  # the cluster's worker threads, and when asked (perf_counter)

            def fill():
                if not queue:
                    return
                now = time.perf_counter()
                if now - threads[1] >= 1.0:  # workers may come and go: asked again at most once a second
                    threads[:] = [sum(client.nthreads().values()), now]
                slots = 2 * max(1, threads[0])
                while queue and len(futures) < slots:
                    mean = timed[0] / timed[1] if timed[1] else None
                    n = batch_size(len(queue), slots, mean, self.batch_seconds)
                    submit([queue.popleft() for _ in range(n)])

            fill()
            for f in done:
                batch = futures.pop(f)
                alone = None if f is alone else alone
                if f.status == "cancelled":  # lost its input: the file bytes died with their workers
                    submit(batch)
                    continue
                result = f.exception() if f.status == "error" else f.result()
                if not isinstance(result, BaseException):
                    for task, row in zip(batch, result):
                        if math.isfinite(row["wall_time_s"]):
                            timed[0] += row["wall_time_s"]
                            timed[1] += 1
                        yield task, row
                else:
                    killed = type(result).__name__ == "KilledWorker"
                    for task in batch:
                        tries[task["id"]] = tries.get(task["id"], 0) + 1
                    if len(batch) > 1 and killed:  # which run killed it is not known: each tried alone, uncharged
                        suspects.extend(batch)
                    elif len(batch) > 1:  # another error of the cluster: each run on its own, to tell whose
                        for task in batch:
                            submit([task])
                    else:
                        task = batch[0]
                        n = alone_losses[task["id"]] = alone_losses.get(task["id"], 0) + 1
                        if killed and n <= self.retries:
                            suspects.append(task)
                        else:
                            text = str(result).strip().splitlines()[0] if str(result).strip() else ""
                            k = tries[task["id"]]
                            yield task, failed_row(task, f"the cluster lost this run ({k} tr{'ies' if k > 1 else 'y'}): "
                                                   f"{type(result).__name__}: {text}")
                if alone is None and suspects:  # one at a time: a crasher takes no other run with it
                    alone = submit([suspects.popleft()])
                fill()
        finally:
            if futures:
                client.cancel(list(futures))
            for step in undo:
                try:
                    step()
                except Exception:  # noqa: BLE001 - the cluster went away: nothing left to restore
                    pass
            if own:
                client.close()


def batch_size(remaining: int, slots: int, mean_run: float | None, seconds: float = BATCH_SECONDS) -> int:
    """Runs in the next Dask task: about ``seconds`` of work, and no more than ``remaining / (2 slots)``.

    Guided self-scheduling (Polychronopoulos & Kuck 1987, "Guided self-scheduling: a practical
    scheduling scheme for parallel supercomputers", IEEE Trans. Computers C-36(12)): a batch takes
    a share of what is left, so batches shrink towards the end and the workers finish together;
    capped by the time target, so a long sweep does not hand one worker minutes of runs at once.
    ``mean_run`` ``None`` (no run timed yet): one run.
    """
    if mean_run is None or remaining <= 0:
        return 1
    by_time = int(seconds / max(mean_run, 1e-6))
    by_share = math.ceil(remaining / (2 * max(slots, 1)))
    return max(1, min(by_time, by_share, remaining))


def _tune(client, name: str) -> list:
    """Set the cluster up for the sweep (:mod:`fmu_driver.sweep.dask_plugin`): the worker plugin and
    the nanny plugin registered as ``name`` and ``name-nanny``, the scheduler's tick slowed.
    Returns what undoes each part that was accepted (a cluster may refuse one: untuned servers are
    slower, not wrong, and the sweep goes on)."""
    from . import dask_plugin

    undo = []
    try:
        client.register_plugin(dask_plugin.SweepPlugin(), name=name)
        undo.append(lambda: client.unregister_worker_plugin(name))
    except Exception:  # noqa: BLE001
        pass
    try:
        client.register_plugin(dask_plugin.SweepNannyPlugin(), name=f"{name}-nanny")
        undo.append(lambda: client.unregister_worker_plugin(f"{name}-nanny", nanny=True))
    except Exception:  # noqa: BLE001
        pass
    try:  # a scheduler without fmu-driver installed cannot unpickle the function: left as it is
        client.run_on_scheduler(dask_plugin.slow_scheduler)
        undo.append(lambda: client.run_on_scheduler(dask_plugin.restore_scheduler))
    except Exception:  # noqa: BLE001
        pass
    return undo


def require_distributed():
    """Import :mod:`distributed` or say how to install it (one line).

    Raises
    ------
    FmuDriverError
        ``distributed`` is not installed.
    """
    try:
        import distributed
    except ImportError:
        raise FmuDriverError("--scheduler needs Dask distributed: pip install 'fmu-driver[sweep]' "
                             "(or pip install distributed)") from None
    return distributed


def engine_for(scheduler: Any = None, workers: int = 0, retries: int = 1):
    """:class:`DaskCluster` when a scheduler (address or client) is given, else :class:`LocalPool`;
    an engine given as ``scheduler`` is used as it is."""
    if isinstance(scheduler, (DaskCluster, LocalPool)):
        return scheduler
    return DaskCluster(scheduler, retries) if scheduler else LocalPool(workers, retries)
