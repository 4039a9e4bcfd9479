"""The Dask plugins of a sweep: what makes a run on a Dask worker cost what it costs elsewhere.

Measured with ``benchmarks/bench_sweep.py`` (a run on a worker against the plain process, one
run at a time), ``resource.getrusage`` and the CPU time of every thread of every process of a
2-worker ``LocalCluster`` (psutil; benchmarks/README.md, *Sweeps*), a Dask cluster costs a
sweep CPU in three ways; :class:`SweepPlugin` and :class:`SweepNannyPlugin` change them on every
worker and nanny for the sweep's duration (and :func:`slow_scheduler` on the scheduler) and put
them back at its end:

* **the statistical profiler**: every ``distributed.worker.profile.interval`` (10 ms) the
  worker samples the stack of each thread running a task (``Worker.trigger_profile``, a periodic
  callback on its event loop, taking the GIL from the run each time) for the dashboard's
  profile page: 14-48 % more CPU per run in the worker process (measured here under load, one
  run at a time). The worker plugin stops the two periodic callbacks (``profile``,
  ``profile-cycle``) and starts them again at the end;
* **the servers' bookkeeping callbacks**: every Dask server (scheduler, nanny, worker) wakes its
  event loop every 20 ms (``distributed.admin.tick.interval``) to measure how late the wake-up
  was (``Server._measure_tick``: a diagnostic, "Event loop was unresponsive" when over 3 s), and
  every nanny and worker every 100 ms (``distributed.worker.memory.monitor-interval``) to read the
  worker's memory (spill, pause, terminate thresholds). On an idle 2-worker ``LocalCluster``
  here these cost 15 (tick) + 7 (memory) ms of CPU a second in each worker, 6 in each nanny and
  17 (tick) in the scheduler -- about 6 % of one core in all, taken from the runs, and more
  during a sweep (a worker's event loop that wakes while the run holds the GIL waits for it).
  :data:`SLOWED` sets both to once a second during the sweep (the tick still catches a 3 s
  stall; the memory thresholds are still checked every second);
* **the nanny's malloc setting** (``MALLOC_TRIM_THRESHOLD_=65536``): a page fault storm in every
  run; the worker plugin sets glibc's thresholds as :func:`fmu_driver.sweep.worker.keep_freed_memory`
  says (the local pool's workers get the same), and at the end sets them back and hands the free
  memory back to the OS (:func:`fmu_driver.sweep.worker.restore_malloc`).

A registered plugin is set up on every worker (nanny), also on workers that join during the
sweep (a worker a nanny restarted after a crash); setting up also removes the scratch folders
that killed workers' runs left (:func:`fmu_driver.sweep.worker.remove_stale_scratch`). Several
sweeps on one cluster share the change: it is undone when the last of them ends. Nothing else
of the servers is touched (heartbeats, the system monitor, work stealing run as before).
"""

from __future__ import annotations

from distributed import NannyPlugin, WorkerPlugin

#: the worker's periodic callbacks of its statistical profiler (distributed.worker.Worker.__init__)
CALLBACKS = ("profile", "profile-cycle")

#: the bookkeeping periodic callbacks slowed during a sweep and their interval then [ms]
#: (``distributed.core.Server``: ``tick`` every ``distributed.admin.tick.interval``, 20 ms;
#: ``distributed.worker_memory``: ``memory_monitor`` every ``distributed.worker.memory.monitor-interval``,
#: 100 ms, on workers and nannies); one already slower is left as it is
SLOWED = {"tick": 1000.0, "memory_monitor": 1000.0}

#: the attribute a sweep's state is kept in on a worker, nanny or scheduler
STATE = "_fmu_driver_sweeps"


def slow_callbacks(server, intervals: dict[str, float] = SLOWED) -> dict[str, float]:
    """Set the named periodic callbacks of a Dask ``server`` to run every ``intervals[name]`` ms
    (those that run more often); return their previous intervals, for :func:`restore_callbacks`.

    Tornado's ``PeriodicCallback`` reads ``callback_time`` each time it schedules the next call,
    so the change takes effect after the next call."""
    previous = {}
    callbacks = getattr(server, "periodic_callbacks", {})
    for name, ms in intervals.items():
        pc = callbacks.get(name)
        if pc is not None and pc.callback_time < ms:
            previous[name] = pc.callback_time
            pc.callback_time = ms
    return previous


def restore_callbacks(server, previous: dict[str, float]) -> None:
    """Undo :func:`slow_callbacks`."""
    callbacks = getattr(server, "periodic_callbacks", {})
    for name, ms in previous.items():
        if name in callbacks:
            callbacks[name].callback_time = ms


def _enter(server, setup) -> None:
    """Count one more sweep on ``server``; the first calls ``setup()`` and keeps what it returns."""
    state = getattr(server, STATE, None)
    if state is None:
        state = {"count": 0, **setup()}
        setattr(server, STATE, state)
    state["count"] += 1


def _leave(server) -> dict | None:
    """Count one sweep less on ``server``; the state to undo when it was the last, else ``None``."""
    state = getattr(server, STATE, None)
    if state is None:
        return None
    state["count"] -= 1
    if state["count"] > 0:
        return None
    delattr(server, STATE)
    return state


class SweepPlugin(WorkerPlugin):
    """Pause the worker's statistical profiler, slow its bookkeeping (:data:`SLOWED`) and keep
    freed memory on ``setup``; undo on ``teardown``."""

    idempotent = False

    def setup(self, worker) -> None:
        from .worker import keep_freed_memory, remove_stale_scratch

        remove_stale_scratch()

        def first():
            callbacks = getattr(worker, "periodic_callbacks", {})
            paused = [name for name in CALLBACKS if name in callbacks and callbacks[name].is_running()]
            for name in paused:
                callbacks[name].stop()
            return {"paused": paused, "slowed": slow_callbacks(worker), "malloc": keep_freed_memory()}

        _enter(worker, first)

    def teardown(self, worker) -> None:
        from .worker import restore_malloc

        state = _leave(worker)
        if state is None:
            return
        if state["malloc"]:
            restore_malloc()
        restore_callbacks(worker, state["slowed"])
        if getattr(getattr(worker, "status", None), "name", "") != "running":
            return  # closing: no profiler to restart
        for name in state["paused"]:
            worker.periodic_callbacks[name].start()


class SweepNannyPlugin(NannyPlugin):
    """Slow the nanny's bookkeeping (:data:`SLOWED`) on ``setup``; undo on ``teardown``.
    The worker is not restarted (``restart = False``)."""

    idempotent = False
    restart = False

    def setup(self, nanny) -> None:
        _enter(nanny, lambda: {"slowed": slow_callbacks(nanny)})

    def teardown(self, nanny) -> None:
        state = _leave(nanny)
        if state is not None:
            restore_callbacks(nanny, state["slowed"])


def slow_scheduler(dask_scheduler=None) -> None:
    """``client.run_on_scheduler``: slow the scheduler's tick (:data:`SLOWED`) while a sweep runs."""
    _enter(dask_scheduler, lambda: {"slowed": slow_callbacks(dask_scheduler, {"tick": SLOWED["tick"]})})


def restore_scheduler(dask_scheduler=None) -> None:
    """``client.run_on_scheduler``: undo :func:`slow_scheduler` when the last sweep ends."""
    state = _leave(dask_scheduler)
    if state is not None:
        restore_callbacks(dask_scheduler, state["slowed"])
