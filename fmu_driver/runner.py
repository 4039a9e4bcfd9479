"""Run a scenario into an output folder: the one function behind ``fmu-driver run`` (and sweeps).

:func:`run_scenario` checks everything that can be checked before any work (the scenario's
schema, the resource limits and physiological bounds of :mod:`fmu_driver.limits`, the output
folder and its lock, :mod:`fmu_driver.outputs`), then runs the scenario *supervised*: the FMUs
execute in a worker process (:mod:`fmu_driver.supervise`), the parent owns ``results.parquet``,
``run.rrd`` and ``summary.json`` and receives the rows in blocks of ``[output] chunk``.
Whatever the worker does -- crash, ``abort()``, ``exit(n)``, hang past ``[run] step_timeout`` --
or whichever stop signal arrives (SIGINT, SIGTERM, SIGHUP, once or twice), the parent writes
the rows of every completed step (those of an unfinished block from the shared row buffer,
with the driver's diagnostics NaN, as they are computed per block), closes the files under
their final names and writes ``summary.json`` with the status, the time reached and the cause.
``supervised=False`` runs in this process (for debugging; a crashing FMU then takes the
process with it).

Exit codes (``summary["exit_code"]``, ``docs/recording.md``): 0 completed; 1 failed (an FMU
error, a non-finite signal, a crash, an exit, a hang, an output that cannot be written); 130,
143, 129 stopped by SIGINT, SIGTERM, SIGHUP. Bad input raises before any work (exit 1 in the CLI).
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any, Callable

from .errors import FmuDriverError, OutputError, ScenarioError
from .outputs import (RunLock, atomic_write_text, cut_short, os_error_text, prepare_out_dir,
                      remove_run_files, write_probe)

RESULTS, RECORDING, SUMMARY = "results.parquet", "run.rrd", "summary.json"


def out_dir_of(sc, override: str | os.PathLike[str] | None) -> Path:
    """``override`` (``--out``), else ``[output] dir`` with ``{stem}`` = the scenario file's stem."""
    if override is not None:
        return Path(override)
    return Path(sc.output["dir"].replace("{stem}", sc.file.stem))


class Outputs:
    """The run's files as one :class:`fmu_driver.record.sink.Sink` (results table, recording).

    Each file is written under a temporary name in the output folder and renamed when closed;
    a file whose write fails (disk full, ...) is removed, the others go on, and the first
    failure is kept in :attr:`error` (one line) and raised once as :class:`OutputError`.
    """

    def __init__(self, out: Path, *, rerun: bool, spawn: bool = False, connect: str | None = None,
                 chunk: int = 500) -> None:
        self.out, self.rerun, self.spawn, self.connect, self.chunk = out, rerun, spawn, connect, chunk
        self.sinks: list[tuple[str, Any, Path, Path]] = []   # (final name, sink, written, final)
        self.rows = 0
        self.error: str | None = None
        self.done: dict[str, Path | None] = {RESULTS: None, RECORDING: None}
        self.opened = False
        self.awaiting: list[tuple[str, Any, Path, Path]] = []   # closed, waiting for the summary

    def open(self, info, signals) -> None:
        """Remove the earlier run's files, open the results table and (optionally) the recording."""
        from .record.results import ResultsSink

        try:
            remove_run_files(self.out)
        except OutputError as err:  # an output failure like any other (cause "output" in the summary)
            self.error = self.error or str(err)
            raise
        self.opened = True
        res = ResultsSink(self.out / RESULTS)
        self._guard(RESULTS, lambda: res.open(info, signals), res)
        if self.error is None:
            self.sinks.append((RESULTS, res, res.path, res.path))  # it renames its .partial itself
        if self.rerun:
            from .record.rerun_sink import RerunSink

            tmp = self.out / f".{RECORDING}.partial"
            rr = RerunSink(tmp, spawn=self.spawn, connect_url=self.connect, chunk_steps=self.chunk,
                           await_summary=True)  # the run document gets the summary: finish()
            if self._guard(RECORDING, lambda: rr.open(info, signals), rr):
                self.sinks.append((RECORDING, rr, tmp, self.out / RECORDING))
        self._raise_once()

    def write(self, step, time_, values) -> None:
        """A block of complete rows to every file still open."""
        for entry in list(self.sinks):
            name, sink = entry[0], entry[1]
            if not self._guard(name, lambda: sink.write(step, time_, values), sink):
                self.sinks.remove(entry)
        self.rows += len(step)
        self._raise_once()

    def close(self, status: str = "ok") -> None:
        """Close every file with ``status`` and rename it to its final name (idempotent); the
        recording waits for :meth:`finish`, which adds the run summary to it first."""
        sinks, self.sinks = self.sinks, []
        for entry in sinks:
            name, sink = entry[0], entry[1]
            if self._guard(name, lambda: sink.close(status), sink):
                if getattr(sink, "await_summary", False):
                    self.awaiting.append(entry)
                else:
                    self._publish(*entry)

    def finish(self, summary: dict[str, Any] | None) -> None:
        """Log ``summary`` into the recording (``None``: none), finalize it and rename it (idempotent)."""
        awaiting, self.awaiting = self.awaiting, []
        for entry in awaiting:
            name, sink = entry[0], entry[1]
            if self._guard(name, lambda: sink.log_summary(summary), sink):
                self._publish(*entry)

    def _publish(self, name: str, sink, written: Path, final: Path) -> None:
        """Rename a closed file to its final name, unless its writer may have been cut short."""
        cut = cut_short(written) if written != final else None
        if cut is not None:  # rerun's writer thread only logs a failed write
            self._fail(name, cut, sink)
            return
        try:
            if written != final:
                os.replace(written, final)
            self.done[name] = final
        except OSError as err:
            self._fail(name, err, sink)

    def _guard(self, name: str, call: Callable[[], None], sink) -> bool:
        try:
            call()
            return True
        except OutputError:
            raise
        except Exception as err:  # noqa: BLE001 - pyarrow / rerun raise their own types on ENOSPC
            self._fail(name, err, sink)
            return False

    def _fail(self, name: str, err: BaseException, sink) -> None:
        if not (isinstance(err, OSError) and err.errno):  # a writer that failed without an errno
            probe = next((e for p in (getattr(sink, "partial_path", None), getattr(sink, "path", None))
                          if p is not None and Path(p).name != name and Path(p).exists()
                          for e in [write_probe(p)] if e is not None), None)
            err = probe or err
        why = os_error_text(err) if isinstance(err, OSError) and err.errno else str(err).strip().splitlines()[0]
        if self.error is None:
            self.error = f"{self.out / name}: cannot write ({why})"
            self._raised = False
        try:
            sink.close("failed: " + why)
        except Exception:  # noqa: BLE001 - the file is removed anyway
            pass
        for p in (getattr(sink, "partial_path", None), getattr(sink, "path", None)):
            if p is not None and Path(p).name != name:  # never a complete file of this run
                Path(p).unlink(missing_ok=True)

    def _raise_once(self) -> None:
        if self.error is not None and not getattr(self, "_raised", True):
            self._raised = True
            raise OutputError(self.error)

    def paths(self) -> dict[str, str | None]:
        """``{"results": path or None, "recording": path or None}`` of the complete files."""
        return {"results": str(self.done[RESULTS]) if self.done[RESULTS] else None,
                "recording": str(self.done[RECORDING]) if self.done[RECORDING] else None}


def run_scenario(scenario, out_dir: str | os.PathLike[str] | None = None, *, duration: float | None = None,
                 seed: int | None = None, noise: bool | None = None, progress: bool | None = None,
                 rerun: bool | None = None, spawn: bool = False, connect: str | None = None,
                 overwrite: bool = False, supervised: bool = True,
                 on_note: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run a scenario and write ``results.parquet``, ``run.rrd`` and ``summary.json``.

    Parameters
    ----------
    scenario
        A scenario file path or a loaded :class:`fmu_driver.scenario.Scenario`.
    out_dir
        Output folder given by the user (may be anywhere); ``None``: ``[output] dir`` of the
        scenario, which must lie inside the working directory.
    duration, seed
        Override ``[run]`` (checked as if in the file).
    noise, progress
        Override ``[run] noise``; progress display (``None``: when stderr is a terminal).
    rerun
        Write ``run.rrd`` (``None``: ``[output] rerun``).
    spawn, connect
        Stream to a new / running rerun viewer (at most one of them).
    overwrite
        Accept an output folder holding files that are not a previous run's.
    supervised
        Run the FMUs in a worker process (default); ``False``: in this process.
    on_note
        Receives the notes about adjusted values before the run (one line each).

    Returns
    -------
    dict
        The summary written to ``summary.json`` (:func:`fmu_driver.scenario.summarize`) plus
        ``outcome`` (ok, failed, interrupted), ``cause`` (``None``, error, crashed, exited,
        hung, signal, output), ``time_reached_s``, ``outputs``, ``out_dir``, ``exit_code`` and
        ``message`` (the one line to show when not ok).

    Raises
    ------
    ScenarioError
        Bad input, before any work (schema, limits, bounds, a bad override).
    OutputError
        The output folder cannot be used (outside the working directory from a scenario file,
        holding other files, locked by another run, unwritable).
    """
    sup = None
    if supervised:  # started first: its imports overlap this process's checks (issue 13's cost)
        from .supervise import Supervisor
        from .supervise.worker import RUN_PRELOAD

        sup = Supervisor("run_scenario_worker", preload=RUN_PRELOAD).start()
    try:
        return _run_scenario(scenario, out_dir, sup, duration=duration, seed=seed, noise=noise,
                             progress=progress, rerun=rerun, spawn=spawn, connect=connect,
                             overwrite=overwrite, on_note=on_note)
    finally:
        if sup is not None:
            sup.cancel()  # not used (bad input, a folder refused): killed; after a run: nothing


def _run_scenario(scenario, out_dir, sup, *, duration, seed, noise, progress, rerun, spawn, connect,
                  overwrite, on_note) -> dict[str, Any]:
    """:func:`run_scenario` with its worker started already (``sup``; ``None``: in this process)."""
    from .limits import check_scenario
    from .scenario import Scenario, load, override_run
    from .scenario.summary import check_reference

    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    for note in override_run(sc, duration=duration, seed=seed):
        if on_note is not None:
            on_note(note)
    check_scenario(sc)
    check_reference(sc)  # a file the summary needs, read before the run, not after it
    if spawn and connect:
        raise ScenarioError(sc.file, "", "--spawn and --connect: give one of them, not both")
    out = out_dir_of(sc, out_dir)
    existed = out.exists()
    prepare_out_dir(out, from_command_line=out_dir is not None, overwrite=overwrite)
    lock = RunLock(out).acquire()
    outputs = Outputs(out, rerun=sc.output["rerun"] if rerun is None else rerun, spawn=spawn,
                      connect=connect, chunk=sc.output["chunk"])
    previous = _set_signal(signal.SIGXFSZ, signal.SIG_IGN)  # a file size limit: EFBIG, not death
    # supervised, this process never stops half-way through its files: a stop signal from here
    # on is recorded and handed to the supervisor (which stops the worker), or, once the run
    # has ended, the summary is still written
    held = _held_stops() if sup is not None else {}
    try:
        options = {"noise": noise, "progress": progress}
        if sup is not None:
            sup.signals = held["received"]
        run = _supervised(sc, outputs, options, sup) if sup is not None else _in_process(sc, outputs, options)
        if run.get("build_error") and not outputs.opened:
            lock.release()
            if not existed:
                _remove_empty(out)
            raise FmuDriverError(run["build_error"])  # one line naming the file and key already
        summary = run["summary"]
        outputs.finish(summary)
        summary["outputs"] = outputs.paths()
        summary["out_dir"] = str(out)
        try:
            atomic_write_text(out / SUMMARY, json.dumps(summary, indent=2, default=_json) + "\n")
        except OutputError as err:
            summary.update(outcome="failed", cause="output", exit_code=summary["exit_code"] or 1,
                           message=str(err))
        return summary
    finally:
        outputs.finish(None)  # a recording still open on an unexpected exit: finalized, kept valid
        for sig, handler in held.get("previous", {}).items():
            _set_signal(sig, handler)
        _set_signal(signal.SIGXFSZ, previous)
        lock.release()


def _held_stops() -> dict:
    """Record SIGINT, SIGTERM and SIGHUP instead of acting on them (main thread only):
    ``{"received": [numbers], "previous": {signal: handler}}``."""
    received: list[int] = []
    previous = {s: _set_signal(s, lambda num, frame: received.append(num))
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    return {"received": received, "previous": {s: h for s, h in previous.items() if h is not None}}


def _set_signal(sig, handler):
    """``signal.signal`` in the main thread; ``None`` elsewhere (a Dask worker's thread, where no
    handler can be set and the process's own handling stays), and ``None`` restores nothing."""
    if handler is None or threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(sig, handler)


def _remove_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:
        pass


def _json(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def _finish(sc, outputs: Outputs, summary: dict, *, outcome: str, cause: str | None, status: str,
            exit_code: int, rows: int, t_reached: float) -> dict:
    """Fill the summary's ending entries and the one line to show."""
    h = sc.step
    if outputs.error is not None and cause is None:
        outcome, cause, status, exit_code = "failed", "output", outputs.error, exit_code or 1
    summary.update(status=status, outcome=outcome, cause=cause, exit_code=exit_code,
                   steps=int(rows), simulated_time_s=float(rows * h), time_reached_s=float(t_reached))
    out = outputs.out
    if outcome == "ok":
        summary["message"] = "ok"
    elif outcome == "interrupted" and cause in (None, "signal") and status.startswith("interrupted at"):
        summary["message"] = f"{status}; {rows} steps written to {out}/"
    elif cause in ("crashed", "exited", "hung", "signal"):
        kept = f"results up to t={(rows - 1) * h:.6g} s kept in {out}/" if rows else f"no step completed; summary in {out}/"
        summary["message"] = f"{status}; {kept}"
    else:
        summary["message"] = status
    return summary


def _in_process(sc, outputs: Outputs, options: dict) -> dict:
    from .scenario import build, summarize

    try:
        run = build(sc, noise=options["noise"], progress=options["progress"])
        master = run.master()
        from .limits import check_record

        check_record(sc.file, round(run.duration / run.step), len(master.record_names), exact=True)
    except FmuDriverError as err:
        return {"build_error": str(err)}
    received = []

    def on_stop(num, frame):  # TERM and HUP as SIGINT: the master defers it while a file is written
        received.append(num)
        handler = signal.getsignal(signal.SIGINT)
        if callable(handler):
            handler(signal.SIGINT, frame)
        else:
            raise KeyboardInterrupt

    previous = {s: _set_signal(s, on_stop) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        result = master.run(run.duration, sinks=[outputs])
    finally:
        for s, h in previous.items():
            _set_signal(s, h)
    try:
        summary = summarize(run, result)
    except FmuDriverError as err:
        from .supervise.worker import summarize_minimal

        summary = summarize_minimal(sc, result)
        summary["summary_error"] = str(err)
    if result.status == "interrupted":
        code = 128 + (received[0] if received else signal.SIGINT)
        cause = "signal"
    else:
        code = 0 if result.ok else 1
        cause = None if result.ok else ("output" if outputs.error else "error")
    t_reached = float(result.time[-1] + sc.step) if result.rows else 0.0
    return {"summary": _finish(sc, outputs, summary, outcome=result.status, cause=cause,
                               status=result.message, exit_code=code, rows=result.rows,
                               t_reached=t_reached)}


def _supervised(sc, outputs: Outputs, options: dict, sup) -> dict:
    from .supervise import DEFAULT_STEP_TIMEOUT, signal_name

    state: dict[str, Any] = {"open": None, "closed": None, "done": None, "error": None, "notes": []}
    sup.args = (sc, options)
    sup.step_timeout = (float(sc.run.get("step_timeout") or 0) or None) if "step_timeout" in sc.run \
        else DEFAULT_STEP_TIMEOUT

    def warm() -> None:
        from .record import results  # noqa: F401 - pyarrow, while the worker builds
        if outputs.rerun:
            from .record import rerun_sink  # noqa: F401

    sup.warm = warm

    def on_message(msg):
        kind = msg[0]
        try:
            if kind == "open":
                state["open"] = msg
                outputs.open(msg[1], msg[2])
            elif kind == "rows":
                outputs.write(msg[1], msg[2], msg[3])
            elif kind == "close":
                state["closed"] = msg[1]
                outputs.close(msg[1])
            elif kind in ("done", "error"):
                state[kind] = msg[1]
                state["notes"] = msg[2]
        except OutputError as err:  # the parent's files failed: stop the worker, report this
            state["output_error"] = state.get("output_error") or str(err)
            sup.stop()

    wall0 = time.perf_counter()
    end = sup.run(on_message)
    wall = time.perf_counter() - wall0
    if state["error"] is not None and state["open"] is None and end.kind == "finished":
        if not end.signals:
            return {"build_error": state["error"]}
        end.kind, end.detail = "signal", signal_name(end.signals[0])  # a stop while building: a stop
    opened = state["open"]
    h = sc.step
    calls = opened[8] if opened else []
    where = calls[end.call] if opened and 0 <= end.call < len(calls) else ""
    t_now = end.steps * h
    rows = outputs.rows
    if state["closed"] is None and opened is not None:
        rows = _keep_tail(outputs, opened, end.steps)
    if opened is not None:
        Path(opened[4]).unlink(missing_ok=True)
    if end.kind == "finished" and state["done"] is not None:
        summary = state["done"]
        outcome = summary["outcome"]
        status = summary["status"]
        if outcome == "interrupted":
            code, cause = end.exit_code if end.signals else 128 + signal.SIGINT, "signal"
        else:
            code, cause = (0, None) if outcome == "ok" else (1, "output" if outputs.error else "error")
        t_reached = t_now if outcome != "ok" else rows * h
        if state.get("output_error") and not end.signals:
            # a sink failed in the parent, which stopped the worker: the run failed on its output
            # (at open the worker said "interrupted at t=0 s", or "ok" if it ended before the stop)
            outcome, status, code, cause = "failed", state["output_error"], 1, "output"
            summary = {**summary, "status": status, "outcome": outcome}
    else:
        summary = {"scenario": str(sc.file), "title": sc.title, "wall_time_s": wall}
        comp, _, call = where.partition(": ")
        at = f" during {call} at t={t_now:.6g} s" if opened and call else (
            " while building the run (loading the FMUs, designing the driver)" if not opened else "")
        who = f"{comp}: " if opened and comp else ""
        if state.get("output_error") and not end.signals and end.kind in ("exited", "finished"):
            # the worker was stopped because a sink failed in the parent (was "task: exited (status 0)
            # during setup" for a results file that could not be opened)
            status, cause = state["output_error"], "output"
        elif end.kind == "crashed":
            status, cause = f"{who}crashed ({end.detail}){at}", "crashed"
        elif end.kind == "exited":
            status, cause = f"{who}exited ({end.detail}){at}", "exited"
        elif end.kind == "hung":
            status, cause = f"{who}hung ({end.detail}){at}", "hung"
        elif end.kind == "signal":
            status, cause = f"interrupted ({signal_name(end.signals[0])}) {who.rstrip(': ')}{at}".replace("  ", " "), "signal"
        else:  # the worker said error after opening, or finished without a summary
            status, cause = state["error"] or f"worker ended without a summary ({end.detail})", "error"
        outcome = "interrupted" if cause == "signal" else "failed"
        code = end.exit_code if cause == "signal" else 1
        t_reached = t_now
        outputs.close(status)
    if state["notes"]:
        summary["notes"] = state["notes"]
    return {"summary": _finish(sc, outputs, summary, outcome=outcome, cause=cause, status=status,
                               exit_code=code, rows=rows, t_reached=t_reached)}


def _keep_tail(outputs: Outputs, opened: tuple, completed: int) -> int:
    """Rows ``outputs.rows .. completed-1`` from the shared buffer to the files (diagnostics NaN)."""
    import numpy as np

    _, _, signals, n_out, path, n, t0, h, _ = opened
    a, b = outputs.rows, min(int(completed), int(n))
    if b > a and outputs.sinks:
        try:
            buf = np.memmap(path, dtype=np.float64, mode="r", shape=(n, len(signals)))
            values = np.array(buf[a:b])
            del buf
        except (OSError, ValueError):
            return outputs.rows
        values[:, n_out:] = np.nan
        step = np.arange(a, b, dtype=np.int64)
        try:
            outputs.write(step, t0 + h * step, values)
        except OutputError:
            pass
    return max(outputs.rows, a)
