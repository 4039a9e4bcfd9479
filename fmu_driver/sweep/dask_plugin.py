"""The Dask worker plugin of a sweep: what makes a run on a Dask worker cost what it costs elsewhere.

Measured with ``benchmarks/bench_sweep.py`` (a run on a worker against the plain process, one
run at a time) and ``resource.getrusage``, two settings of a Dask worker make a lane-keeping
run cost more CPU there than in a plain process; :class:`SweepPlugin` changes both on every
worker for the sweep's duration and puts them back at its end:

* **the statistical profiler**: every ``distributed.worker.profile.interval`` (10 ms) the
  worker samples the stack of each thread running a task (``Worker.trigger_profile``, a periodic
  callback on its event loop, taking the GIL from the run each time) for the dashboard's
  profile page: 14-48 % more CPU per run in the worker process (measured here under load, one
  run at a time). The plugin stops the two periodic callbacks (``profile``, ``profile-cycle``)
  and starts them again at the end;
* **the nanny's malloc setting** (``MALLOC_TRIM_THRESHOLD_=65536``): a page fault storm in every
  run; the plugin sets glibc's thresholds as :func:`fmu_driver.sweep.worker.keep_freed_memory`
  says (the local pool's workers get the same), and at the end sets them back and hands the free
  memory back to the OS (:func:`fmu_driver.sweep.worker.restore_malloc`).

A registered plugin is set up on every worker, also on workers that join during the sweep (a
worker a nanny restarted after a crash); setting up also removes the scratch folders that killed
workers' runs left (:func:`fmu_driver.sweep.worker.remove_stale_scratch`). Several sweeps on one
cluster share the change: it is
undone when the last of them ends. Nothing else of the worker is touched.
"""

from __future__ import annotations

from distributed import WorkerPlugin

#: the worker's periodic callbacks of its statistical profiler (distributed.worker.Worker.__init__)
CALLBACKS = ("profile", "profile-cycle")


class SweepPlugin(WorkerPlugin):
    """Pause the worker's statistical profiler and keep freed memory on ``setup``; undo on ``teardown``."""

    idempotent = False

    def setup(self, worker) -> None:
        from .worker import keep_freed_memory, remove_stale_scratch

        remove_stale_scratch()

        state = getattr(worker, "_fmu_driver_sweeps", None)
        if state is None:
            callbacks = getattr(worker, "periodic_callbacks", {})
            paused = [name for name in CALLBACKS if name in callbacks and callbacks[name].is_running()]
            for name in paused:
                callbacks[name].stop()
            state = worker._fmu_driver_sweeps = {"count": 0, "paused": paused, "malloc": keep_freed_memory()}
        state["count"] += 1

    def teardown(self, worker) -> None:
        from .worker import restore_malloc

        state = getattr(worker, "_fmu_driver_sweeps", None)
        if state is None:
            return
        state["count"] -= 1
        if state["count"] > 0:
            return
        del worker._fmu_driver_sweeps
        if state["malloc"]:
            restore_malloc()
        if getattr(getattr(worker, "status", None), "name", "") != "running":
            return  # closing: no profiler to restart
        for name in state["paused"]:
            worker.periodic_callbacks[name].start()
