"""One run of a sweep, on a worker: the task in, one summary row out (never an exception).
:func:`run_batch` runs several tasks in a row (the Dask engine sends runs in batches).

:func:`run_task` rebuilds the files of the task (:func:`fmu_driver.sweep.payload.materialize`),
validates the document (:func:`fmu_driver.scenario.from_dict`) and runs it with
:func:`fmu_driver.runner.run_scenario` -- the function behind ``fmu-driver run`` -- into a
scratch folder of the worker, with no recording. The row carries the run id, status (``ok`` or
``failed``), the one-line error, the wall time of the whole task, every metric
(:func:`fmu_driver.sweep.metrics.metric_values`) and, when asked, the bytes of the run's
``results.parquet`` (the traces travel back to the client, which writes them).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from ..errors import FmuDriverError
from .metrics import metric_values

#: the file bytes of the sweep in a local pool's worker process (set once by its initializer)
_BLOBS: dict[str, bytes] = {}
#: a local pool's folder of "started" marks (one empty file per run id), or None
_MARKS: list[str] = []


#: what a run imports (about 5 s on a busy machine): imported once per worker, before any run
WARM = ("fmu_driver.runner", "fmu_driver.scenario.build", "fmu_driver.model", "fmu_driver.fmi",
        "fmu_driver.cosim", "fmu_driver.record", "fmu_driver.record.results", "pyarrow.parquet",
        "fmpy.validation")


#: a run's scratch folder under the temporary directory: ``<prefix><run id>-<random>/run``
SCRATCH_PREFIX = "fmu-driver-sweep-run-"


def remove_stale_scratch(min_age: float = 600.0) -> int:
    """Remove the scratch folders that runs of dead worker processes left (a worker killed with
    SIGKILL cannot clean up): a folder whose run lock (``run/.fmu-driver.lock``, an ``flock`` the
    kernel drops when its process dies) nobody holds and whose ``run/`` folder has not changed
    for ``min_age`` seconds. A live run holds its lock; a folder without a lock file is left.
    Called when a worker starts. Returns the number removed."""
    from ..errors import OutputError
    from ..outputs import LOCK_FILE, RunLock

    removed, now = 0, time.time()
    for folder in Path(tempfile.gettempdir()).glob(SCRATCH_PREFIX + "*"):
        run = folder / "run"
        try:
            if not (run / LOCK_FILE).is_file() or now - run.stat().st_mtime < min_age:
                continue
            lock = RunLock(run).acquire()  # the run's own lock: taken at once only when its holder is gone
        except (OSError, OutputError):
            continue                       # held: a live run
        lock.release()
        shutil.rmtree(folder, ignore_errors=True)
        removed += 1
    return removed


def warm_up() -> None:
    """Import :data:`WARM`, so that a worker's first run costs what the others do."""
    import importlib

    for name in WARM:
        importlib.import_module(name)


#: glibc's ``mallopt`` parameters (``<malloc.h>``) and what a sweep's worker sets them to: freed
#: memory is kept for the next run (up to 64 MiB at the top of the heap), blocks below 32 MiB
#: (glibc's own ceiling for its dynamic threshold, ``DEFAULT_MMAP_THRESHOLD_MAX``) come from the heap
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
TRIM_THRESHOLD, MMAP_THRESHOLD = 64 << 20, 32 << 20
#: glibc's defaults (mallopt(3)), what :func:`restore_malloc` sets when no environment variable says otherwise
DEFAULT_TRIM, DEFAULT_MMAP = 128 << 10, 128 << 10


def _glibc():
    """The C library through ctypes when it is glibc (it has ``mallopt``), else ``None``."""
    import ctypes
    import platform
    import sys

    if not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc":
        return None
    try:
        libc = ctypes.CDLL(None)
        return libc if hasattr(libc, "mallopt") and hasattr(libc, "malloc_trim") else None
    except OSError:
        return None


def keep_freed_memory() -> bool:
    """Let glibc's malloc keep freed memory for the next run instead of handing it back at once.

    A Dask nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``
    (``distributed.nanny.pre-spawn-environ``, to return memory to the OS early): glibc then trims
    the heap whenever 64 KiB are free at its top, and, because a threshold was set, stops raising
    its mmap threshold, so every block of 128 KiB or more is a fresh ``mmap`` and page faults
    (mallopt(3): "setting any of M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD, or M_MMAP_MAX
    disables the dynamic adjustment"). For a lane-keeping run that is 6800-7000 minor page
    faults and 22-33 ms of system time a run, against 1300-2200 and 8-15 ms in a plain process
    (``resource.getrusage`` around ``run_task``, measured here under load). With the thresholds
    of :data:`TRIM_THRESHOLD` and :data:`MMAP_THRESHOLD` a run takes 15-70 page faults and 4-5 ms.
    Returns whether it was set (``False`` off glibc).
    """
    libc = _glibc()
    if libc is None:
        return False
    return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))


def restore_malloc() -> None:
    """Undo :func:`keep_freed_memory`: the thresholds of the environment (``MALLOC_TRIM_THRESHOLD_``,
    ``MALLOC_MMAP_THRESHOLD_``) or glibc's defaults, and the free memory handed back (``malloc_trim``)."""
    libc = _glibc()
    if libc is None:
        return

    def given(name, default):
        try:
            return int(os.environ.get(name, default))
        except ValueError:
            return default

    libc.mallopt(M_MMAP_THRESHOLD, given("MALLOC_MMAP_THRESHOLD_", DEFAULT_MMAP))
    libc.mallopt(M_TRIM_THRESHOLD, given("MALLOC_TRIM_THRESHOLD_", DEFAULT_TRIM))
    libc.malloc_trim(0)


def set_blobs(blobs: dict[str, bytes], marks: str | None = None) -> None:
    """Pool initializer: keep the sweep's files for every task of this worker process; one BLAS
    thread, freed memory kept for the next run (:func:`keep_freed_memory`), the imports made.

    ``marks``: a folder where each run leaves an empty file named by its id when it starts (a
    crash-safe record of which runs a dead process had started, :class:`.engines.LocalPool`).
    """
    from ..blas_threads import one_blas_thread

    one_blas_thread()
    keep_freed_memory()
    remove_stale_scratch()
    _BLOBS.update(blobs)
    _MARKS[:] = [marks] if marks else []
    warm_up()


def run_task(task: dict[str, Any], blobs: dict[str, bytes] | None = None) -> dict[str, Any]:
    """Run one resolved scenario and return its summary row.

    Parameters
    ----------
    task
        ``id``, ``doc`` (the resolved scenario document), ``base`` (its file name, for
        messages), ``files`` (``{key: (hash, name)}``), ``traces`` and ``supervised``.
    blobs
        ``{hash: bytes}`` of the files; ``None``: those given to :func:`set_blobs`.

    Returns
    -------
    dict
        ``id``, ``status``, ``error`` (``""`` when ok), ``wall_time_s``, the metrics and
        ``traces`` (bytes of ``results.parquet`` or ``None``).
    """
    from ..runner import run_scenario
    from ..scenario import from_dict
    from .payload import materialize

    t0 = time.perf_counter()
    for folder in _MARKS:
        Path(folder, task["id"]).touch()
    row: dict[str, Any] = {"id": task["id"], "status": "failed", "error": "", "traces": None}
    scratch = Path(tempfile.mkdtemp(prefix=f"{SCRATCH_PREFIX}{task['id']}-"))
    summary: dict[str, Any] = {}
    try:
        doc = materialize(task["doc"], task["files"], _BLOBS if blobs is None else blobs)
        sc = from_dict(doc, Path(task["base"]))
        summary = run_scenario(sc, scratch / "run", rerun=False, progress=False, overwrite=True,
                               supervised=task["supervised"])
        if summary["outcome"] in ("ok", "interrupted"):
            row["status"] = summary["outcome"]
        if summary["outcome"] != "ok":
            row["error"] = _one_line(summary.get("message") or summary.get("status") or "failed")
        results = scratch / "run" / "results.parquet"
        if task["traces"] and results.is_file():
            row["traces"] = results.read_bytes()
    except FmuDriverError as err:
        row["error"] = _one_line(str(err))
    except Exception as err:  # noqa: BLE001 - a run's bug is its row's error; the sweep goes on
        row["error"] = _one_line(f"{type(err).__name__}: {err}")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    row.update(metric_values(summary))
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def run_batch(tasks: list[dict[str, Any]], blobs: dict[str, bytes] | None = None) -> list[dict[str, Any]]:
    """Run several tasks one after the other (one Dask task for several runs); one row each.

    :func:`run_task` never raises, so a run that fails is its own row's error and its
    batch-mates still run; the rows come back together, in the order of ``tasks``.
    """
    return [run_task(task, blobs) for task in tasks]


def _one_line(text: str) -> str:
    lines = [s.strip() for s in str(text).strip().splitlines() if s.strip()]
    return lines[0] if lines else "failed"
