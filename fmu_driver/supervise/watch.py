"""The parent side of a supervised run or call: start the worker, watch it, say how it ended.

:class:`Supervisor` starts :func:`fmu_driver.supervise.worker.entry` in a ``spawn`` process
(a fresh interpreter: nothing of the parent's state, threads or open files is inherited),
hands every message to a callback, and ends in one of these ways (:class:`Ending`):

* ``finished`` -- the worker sent ``done`` or ``error`` and exited;
* ``crashed`` -- killed by a signal it did not ask for (SIGSEGV, SIGABRT, SIGBUS, SIGFPE,
  SIGKILL by the OOM killer ...), named;
* ``exited`` -- ``exit(n)`` (e.g. an FMU calling ``exit``) before it finished;
* ``hung`` -- in the stepping phase, no completed step and no new call for ``step_timeout``
  seconds of wall time (the heartbeat); the worker is killed;
* ``signal`` -- SIGINT, SIGTERM or SIGHUP reached the parent: the first is forwarded to the
  worker as SIGINT (the master stops after the step in progress and hands over its rows), a
  second one, or a worker still running ``grace`` seconds later, is answered with SIGKILL.

While it watches, the parent holds SIGINT, SIGTERM and SIGHUP itself (a Ctrl-C never lands in
the middle of the parent's own file writes) and restores the previous handlers afterwards.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from .worker import STEPPING

#: Signals that end a run the same way (exit code 128 + number).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Default wall-time limit per step [s] (``[run] step_timeout``).
DEFAULT_STEP_TIMEOUT = 5.0


def signal_name(num: int) -> str:
    """``"SIGSEGV"`` for 11, ``"signal 99"`` for an unknown number."""
    try:
        return signal.Signals(num).name
    except ValueError:
        return f"signal {num}"


@dataclass
class Ending:
    """How a supervised worker ended: ``kind`` (finished, crashed, exited, hung, signal),
    ``detail`` (e.g. ``"SIGSEGV"``, ``"status 3"``), the heartbeat at the end (``steps``
    completed, ``call`` in progress), ``signals`` received by the parent, and the worker's
    exit code."""

    kind: str
    detail: str = ""
    steps: int = 0
    call: int = 0
    phase: int = 0
    signals: list[int] = field(default_factory=list)
    exitcode: int | None = None

    @property
    def exit_code(self) -> int:
        """The CLI's exit code: 128 + the first stop signal received, else 1 (0 if finished ok)."""
        if self.signals:
            return 128 + int(self.signals[0])
        return 0 if self.kind == "finished" else 1


class Supervisor:
    """Run one worker function and watch it (see the module docstring).

    Parameters
    ----------
    target
        Name of the worker function in :mod:`fmu_driver.supervise.worker`.
    args
        Its arguments after ``(conn, beat)`` (picklable).
    step_timeout
        Wall-time limit [s] without progress in the stepping phase (``None``: no limit).
    grace
        Seconds a worker may take to stop after the forwarded SIGINT.
    poll
        Seconds between checks of the heartbeat.
    phase
        The heartbeat phase until the worker sets it (a call: :data:`STEPPING`, timed).
    preload
        Modules the worker imports as soon as it starts, while it waits for ``args``
        (:meth:`start` early, so that its start overlaps the parent's own work).
    """

    def __init__(self, target: str, args: tuple = (), *, step_timeout: float | None = DEFAULT_STEP_TIMEOUT,
                 grace: float = 3.0, poll: float = 0.02, phase: int = 0, preload: tuple[str, ...] = ()) -> None:
        self.target, self.args = target, args
        self.phase = int(phase)
        self.preload = tuple(preload)
        self._proc = None
        self.warm: Callable[[], None] | None = None
        self.step_timeout = step_timeout
        self.grace, self.poll = float(grace), float(poll)
        self.signals: list[int] = []
        self.beat = None
        self._stop = False

    def stop(self) -> None:
        """Ask the worker to stop as on a first SIGINT (e.g. an output that cannot be written)."""
        self._stop = True

    def _on_signal(self, num, frame) -> None:
        self.signals.append(num)

    def start(self) -> "Supervisor":
        """Start the worker now (it imports :attr:`preload`, then waits for its arguments, which
        :meth:`run` sends); without this call :meth:`run` starts it. Returns ``self``."""
        if self._proc is None:
            ctx = mp.get_context("spawn")
            self._recv, send = ctx.Pipe(duplex=False)
            inbox, self._outbox = ctx.Pipe(duplex=False)
            self.beat = ctx.RawArray("q", 3)
            self.beat[2] = self.phase
            from . import worker

            self._proc = ctx.Process(target=worker.entry, args=(self.target, send, self.beat, inbox, self.preload),
                                     daemon=True)
            try:
                _start_without_main(self._proc)
            finally:
                send.close()
                inbox.close()
        return self

    def cancel(self) -> None:
        """End a worker that :meth:`run` will not use (e.g. the input was refused): killed, joined."""
        proc, self._proc = self._proc, None
        if proc is not None:
            _kill(proc, signal.SIGKILL)
            proc.join()
            self._recv.close()
            self._outbox.close()

    def run(self, on_message: Callable[[tuple], None]) -> Ending:
        """Start the worker (unless :meth:`start` did), send it ``args``, pass each message to
        ``on_message`` until it ends; return the :class:`Ending`.

        ``on_message`` may raise to stop the run early (the worker is interrupted, then killed);
        the exception is re-raised after the worker has gone.
        """
        self.start()
        proc, recv, beat = self._proc, self._recv, self.beat
        previous = {}
        if threading.current_thread() is threading.main_thread():
            for s in STOP_SIGNALS:
                previous[s] = signal.signal(s, self._on_signal)
        finished, hung, failure = False, False, None
        stop_at = None
        try:
            try:
                self._outbox.send(self.args)
            except (OSError, EOFError):
                pass  # the worker is gone already: its exit is named below
            self._outbox.close()
            if self.warm is not None:
                self.warm()  # the parent's own imports overlap the worker's start and build
            last_beat, last_change = (beat[0], beat[1]), time.monotonic()
            handled = 0
            while True:
                if len(self.signals) > handled or ((failure is not None or self._stop) and stop_at is None):
                    handled = len(self.signals)
                    if stop_at is None:
                        _kill(proc, signal.SIGINT)
                        stop_at = time.monotonic() + self.grace
                    elif handled > 1:
                        _kill(proc, signal.SIGKILL)
                try:
                    ready = recv.poll(self.poll)
                except (OSError, EOFError):
                    ready = False
                if ready:
                    try:
                        msg = recv.recv()
                    except (EOFError, OSError):
                        proc.join(1.0)
                        if not proc.is_alive():
                            break
                        continue
                    if failure is None:
                        try:
                            on_message(msg)
                        except BaseException as err:  # noqa: BLE001 - re-raised once the worker is gone
                            failure = err
                    if msg[0] in ("done", "error"):
                        finished = True
                    last_change = time.monotonic()
                    continue
                if not proc.is_alive():
                    break
                now = time.monotonic()
                if stop_at is not None and now > stop_at:
                    _kill(proc, signal.SIGKILL)
                cur = (beat[0], beat[1])
                if cur != last_beat:
                    last_beat, last_change = cur, now
                elif (self.step_timeout is not None and beat[2] == STEPPING and not hung
                      and now - last_change > self.step_timeout):
                    hung = True
                    _kill(proc, signal.SIGKILL)
            proc.join()
        finally:
            if proc.is_alive():
                _kill(proc, signal.SIGKILL)
                proc.join()
            recv.close()
            self._proc = None
            for s, h in previous.items():
                signal.signal(s, h)
        if failure is not None:
            raise failure
        code = proc.exitcode
        end = Ending("finished", steps=int(beat[0]), call=int(beat[1]), phase=int(beat[2]),
                     signals=list(self.signals), exitcode=code)
        if hung:
            end.kind, end.detail = "hung", f"no progress for {self.step_timeout:g} s"
        elif self.signals and not finished:
            end.kind, end.detail = "signal", signal_name(self.signals[0])
        elif not finished:
            if code is not None and code < 0:
                end.kind, end.detail = "crashed", signal_name(-code)
            else:
                end.kind, end.detail = "exited", f"status {code}"
        return end


def _start_without_main(proc) -> None:
    """Start ``proc`` without the spawn child re-running the caller's ``__main__`` (the worker
    needs only the package; a script without a ``__main__`` guard, or ``python -`` / ``-c``,
    would otherwise run again or fail in the child)."""
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main is not None and k in main.__dict__}
    try:
        for k in saved:
            if k == "__spec__":
                main.__spec__ = None
            else:
                del main.__dict__[k]
        proc.start()
    finally:
        main.__dict__.update(saved) if main is not None else None


def _kill(proc, sig) -> None:
    try:
        if proc.pid is not None:
            os.kill(proc.pid, sig)
    except ProcessLookupError:
        pass


def call_supervised(func, *args, what: str, timeout: float | None = None, **kwargs):
    """``func(*args, **kwargs)`` in a worker process; its return value, or one line if it failed.

    Parameters
    ----------
    func
        A module-level (picklable) function.
    what
        What the call is, for the messages (e.g. ``"linearize roadster.fmu"``).
    timeout
        Wall-time limit [s] of the whole call (``None``: none).

    Returns
    -------
    object
        ``func``'s return value (pickled back).

    Raises
    ------
    RunAborted
        ``func`` raised (its one line), the worker crashed, exited, hung past ``timeout``, or a
        stop signal arrived (``exit_code`` 128 + its number).
    """
    from ..errors import RunAborted

    box: dict = {}
    sup = Supervisor("call_worker", (func, args, kwargs), step_timeout=timeout,
                     phase=STEPPING)  # a call is one long step: the timeout covers all of it
    end = sup.run(lambda msg: box.__setitem__(msg[0], msg[1]))
    if "done" in box:
        return box["done"]
    if "error" in box:
        raise RunAborted(_join(what, box["error"]), end.exit_code or 1)
    if end.kind == "signal":
        raise RunAborted(f"{what}: interrupted ({end.detail})", end.exit_code)
    if end.kind == "hung":
        raise RunAborted(f"{what}: hung ({end.detail})", 1)
    how = f"crashed ({end.detail})" if end.kind == "crashed" else f"exited ({end.detail})"
    raise RunAborted(f"{what}: {how}", 1)


def _join(what: str, error: str) -> str:
    """``"<what>: <error>"`` without saying the file twice: an error line that begins with the file
    ``what`` names (its path or file name, e.g. ``"x.fmu: not an FMU"`` for ``"inspect x.fmu"``) is
    added after ``what`` without it (was ``"inspect x.fmu: x.fmu: not an FMU"``)."""
    import os

    _, _, subject = what.partition(" ")
    for name in dict.fromkeys((subject, os.path.basename(subject))):
        if name and error.startswith(name + ": "):
            return f"{what}: {error[len(name) + 2:]}"
    return f"{what}: {error}"
