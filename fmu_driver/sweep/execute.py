"""Run a sweep: expand it, skip the runs made before, run the rest on an engine, keep every row.

:func:`run_sweep` is the function behind ``fmu-driver sweep``: everything that can be refused is
refused first (:func:`fmu_driver.sweep.expand.expand` checks every point), then each run that has
no row yet is sent to the engine (:mod:`.engines`), and each row is written the moment it comes
back (:func:`fmu_driver.sweep.results.write_row`). ``summary.parquet`` is assembled at the end --
also after Ctrl-C or an error of the engine, from the rows written so far.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .engines import engine_for
from .expand import expand
from .progress import Progress
from .results import SUMMARY, assemble, completed, write_row
from .schema import SweepFile, load_sweep


@dataclass
class SweepResult:
    """What a sweep did: its folder, the rows of ``summary.parquet`` and the counts of this invocation."""

    out_dir: Path
    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    engine: str

    @property
    def summary_path(self) -> Path:
        return self.out_dir / SUMMARY

    @property
    def failed(self) -> int:
        return sum(r["status"] == "failed" for r in self.rows)


def run_sweep(sweep: SweepFile | str | Path, out_dir: str | Path | None = None, *, workers: int | None = None,
              scheduler: Any = None, progress: bool | None = None, retry_failed: bool = False,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> SweepResult:
    """Run every point of a sweep not run before; write its rows and ``summary.parquet``.

    Parameters
    ----------
    sweep
        A sweep file or a loaded :class:`fmu_driver.sweep.SweepFile`.
    out_dir
        Output folder (default ``[output] dir``).
    workers
        Local worker processes (default ``[run] workers``; 0 = one per CPU).
    scheduler
        A Dask scheduler address or a :class:`distributed.Client` (default ``[run] scheduler``;
        none: the local pool), or an engine (:class:`fmu_driver.sweep.engines.DaskCluster`,
        :class:`~fmu_driver.sweep.engines.LocalPool`) used as it is.
    progress
        Show the progress line on stderr (``None``: when stderr is a terminal).
    retry_failed
        Run again the runs recorded as failed (the ok ones are still skipped).
    on_row
        Called with each completed run's row once it is written (live monitoring, benchmarks).

    Returns
    -------
    SweepResult

    Raises
    ------
    ScenarioError
        The sweep file or one of its points is invalid (before any run).
    FmuDriverError
        The scheduler cannot be reached, ``distributed`` is missing.
    """
    sw = sweep if isinstance(sweep, SweepFile) else load_sweep(sweep)
    specs, blobs = expand(sw)
    out = sw.out_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    skip = completed(out, retry_failed)
    todo, seen = [], set()
    for s in specs:
        if s.id not in skip and s.id not in seen:
            seen.add(s.id)
            todo.append({"id": s.id, "doc": s.doc, "base": str(sw.base), "files": s.files,
                         "traces": sw.output["traces"], "supervised": sw.run["supervised"]})
    unique = len({s.id for s in specs})
    engine = engine_for(scheduler if scheduler is not None else sw.run["scheduler"] or None,
                        sw.run["workers"] if workers is None else workers, sw.run["retries"])
    bar = Progress(unique, unique - len(todo), progress)
    try:
        if todo:
            for _, row in engine.map(todo, blobs):
                if row["status"] == "interrupted":
                    continue  # stopped by Ctrl-C inside the run: made again next time
                write_row(out, row)
                bar.update(failed=row["status"] != "ok")
                if on_row is not None:
                    on_row(row)
    finally:
        bar.close()
        rows = assemble(out, specs, sw.keys)
    return SweepResult(out, rows, bar.done, unique - len(todo), engine.name)
