"""Stream a run to rerun: a ``.rrd`` file, a live viewer, or both.

Blocks from the master are buffered until ``chunk_steps`` rows are there, then sent as
one rerun chunk per entity on two timelines: ``sim_time`` (duration; rerun stores int64
nanoseconds, so times are rounded to the nearest 1 ns) and ``step`` (sequence). The
scalar series of a chunk go out in a single ``send_record_batch`` call (one Arrow column
per entity, tagged as ``Scalars``): the same chunks ``send_columns`` makes, one call per
chunk instead of one per entity (measured about 2x less Python overhead with 40
signals, see ``benchmarks/bench_rerun.py``); the top view's per-step car and path segment
are columns of the same batch. At open go the static part: the task blueprint's structure
(its value axes, fitted to the run, at close), the signals' names, units and descriptions, and
the road, built once per process and structure and re-sent as rerun chunks
(:mod:`fmu_driver.record.static_chunks`). With a task layout, the signals none of its plots
draws are the instances of one entity per parent path
(:func:`fmu_driver.record.layout.entity_plan`): rerun's cost is mostly per entity and chunk.
Every chunk is handed on to the file as it is sent, so a run that dies leaves a readable
recording of the chunks sent before. The entity layout is in ``docs/recording.md`` and
:mod:`fmu_driver.record.layout`.

The sink owns a dedicated :class:`rerun.RecordingStream` (application id
``"fmu-driver"``), never the global one. A viewer that cannot be reached (``spawn``
without a viewer executable, ``connect_url`` with nobody listening) costs one warning
line on the ``fmu_driver.record`` logger; the run and the file sink go on.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import time as _time
import socket
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence
from urllib.parse import urlparse

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import Chunk

from . import top_view
from .blueprint import default_blueprint, series_name, value_axes
from .layout import Entity, entity_plan, group_of
from .run_text import document_body, metadata_markdown
from .sink import RunInfo, Signal, check_block, check_signals
from .static_chunks import BlueprintStream, Collector, hashable, kept, value_key

APP_ID = "fmu-driver"
LOG = logging.getLogger("fmu_driver.record")
DEFAULT_VEHICLE_SIZE = (4.5, 1.8)  # m, length x width: display only, when the scenario gives none
#: rerun's batching: every chunk handed on as it arrives (see ``RerunSink.open``)
BATCHER = rr.ChunkBatcherConfig(flush_num_bytes=1)


class RerunSink:
    """Record a run with rerun.

    Parameters
    ----------
    path
        The ``.rrd`` file (e.g. ``<out>/run.rrd``); ``None``: no file.
    spawn
        Start a viewer (the ``rerun`` executable on PATH) on ``spawn_port`` and stream to it.
    connect_url
        Stream to a running viewer, e.g. ``rerun+http://127.0.0.1:9876/proxy``.
    chunk_steps
        Rows buffered before a chunk is sent (a live viewer updates every chunk). When the run's
        metadata give its length (``duration``, ``step``) and fewer than ``chunk_steps`` steps
        would be left after a chunk, they go out with it at the end (the last chunk holds up to
        ``2 chunk_steps - 1`` rows: rerun's cost is mostly per entity and chunk).
    spawn_port
        Port of the spawned viewer's gRPC server.
    probe_timeout
        Seconds to wait for a viewer's TCP port before giving up on it.
    sync_every
        Wall-clock seconds between chunks that are waited for until written: a process
        killed later (e.g. by a crashing FMU) loses at most the rows of the last
        ``sync_every`` seconds. ``0``: wait after every chunk (safest, about 7 us/step
        slower here); other chunks are written by the writer thread in the background.
        Handled failures and Ctrl-C close the sink, which writes everything.
    await_summary
        ``close`` leaves the file open for :meth:`log_summary` (which finalizes it): for a caller
        that computes the run summary after the master has closed its sinks.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        spawn: bool = False,
        connect_url: str | None = None,
        chunk_steps: int = 1000,
        spawn_port: int = 9876,
        probe_timeout: float = 1.0,
        sync_every: float = 1.0,
        await_summary: bool = False,
    ) -> None:
        if spawn and connect_url:
            raise ValueError("RerunSink: give spawn=True or connect_url, not both")
        if int(chunk_steps) < 1:
            raise ValueError(f"RerunSink: chunk_steps must be a positive integer, got {chunk_steps!r}")
        self.path = Path(path) if path is not None else None
        self.spawn = spawn
        self.connect_url = connect_url
        self.chunk_steps = int(chunk_steps)
        self.spawn_port = int(spawn_port)
        self.probe_timeout = float(probe_timeout)
        self.sync_every = float(sync_every)
        self.await_summary = bool(await_summary)
        self._summary: dict[str, Any] | None = None
        self._status = "running"
        self._derived: list[tuple[int, list[int]]] = []
        self._blueprint_args: dict[str, Any] = {}
        self._blueprint: BlueprintStream | None = None
        self._meta_body: str | None = None
        self._lo = self._hi = np.zeros(0)
        self._side = 0.0
        self._previous_xy: np.ndarray | None = None
        self._synced_at = -math.inf
        self.viewer_url: str | None = None
        self._rec: rr.RecordingStream | None = None
        self._signals: list[Signal] = []
        self._plan: list[Entity] = []
        self._schema = _scalar_schema([], [])
        self._info = RunInfo()
        self._buf: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._buffered = self._sent = self._expected = 0
        self._pose_idx: tuple[int, int, int] | None = None
        self._outline = _outline(*DEFAULT_VEHICLE_SIZE)
        self._last: tuple[int, float] | None = None
        self._warned = False
        self._flushing = True
        self._closed = True

    # -- Sink protocol ---------------------------------------------------------------

    def open(self, info: RunInfo, signals: Sequence[Signal]) -> None:
        """Attach the sinks; send the blueprint's structure, the signals' names, units and descriptions
        and the road (the run document goes with the first chunk sent before the end, or at close)."""
        self._n_in = len(signals)
        self._info = info
        key = (tuple(signals), info.layout)
        try:
            structure = _structure(*key)
        except TypeError:  # a key that cannot be hashed (a caller's layout with lists): nothing kept
            if hashable(key):
                raise
            structure = _structure.__wrapped__(*key, keep=False)
        self._signals, self._derived, self._plan = list(structure.signals), list(structure.derived), list(structure.plan)
        self._schema = structure.schema
        self._pose_idx = self._pose_indices(info)
        self._buf, self._buffered, self._previous_xy, self._last = [], 0, None, None
        self._sent, self._expected = 0, _expected_steps(info)
        self._closed, self._flushing, self._summary, self._status = False, True, None, "running"
        self._meta_body = None
        self._synced_at = _time.monotonic()  # the first wait a sync_every after open, not at the first chunk

        # rerun's batcher hands every chunk on as it arrives, in its own thread (its writer encodes it
        # while the run steps): a non-blocking flush from here did the same, but one in flight when
        # the file writer died (a full disk) left every later flush timing out and disconnect hanging;
        # a short tick is not it either, rerun keeps every recording's batcher thread to the end of
        # the process (rerun-io/rerun#2116): at 10 ms, 200 finished recordings took 22 % of a core
        rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4(), batcher_config=BATCHER)
        sinks: list[Any] = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(self.path))
        self.viewer_url = self._spawn_viewer(rec) if self.spawn else self._reachable(self.connect_url)
        if self.viewer_url:
            sinks.append(rr.GrpcSink(self.viewer_url))
        if not sinks:
            self._rec = None
            return
        has_top = self._pose_idx is not None
        self._side = float(info.layout.side_view) if has_top and info.layout is not None else 0.0
        top_bounds = top_view.manoeuvre_bounds(info.geometry) if has_top else None
        side_bounds = top_view.manoeuvre_bounds(info.geometry, self._side) if self._side > 0 else None
        if side_bounds is None:
            self._side = 0.0
        if has_top:  # the per-step car and path go out in the chunk's record batch
            self._schema = pa.schema(list(self._schema) + top_view.pose_fields(self._side))
        self._blueprint_args = dict(top_view=has_top, layout=info.layout, duration=_duration(info),
                                    top_bounds=top_bounds, side_bounds=side_bounds)
        self._lo = np.full(len(self._signals), np.inf)
        self._hi = np.full(len(self._signals), -np.inf)
        rec.set_sinks(*sinks, default_blueprint=default_blueprint(self._signals, **self._blueprint_args)
                      if info.layout is None else None)
        if info.title:
            rec.send_recording_name(info.title)
        self._rec = rec
        self._blueprint = None
        # static content is built once per process and structure (fmu_driver.record.static_chunks)
        keep = kept if structure.keep else (lambda _, build: build())
        if info.layout is not None:  # the task's layout now, its value axes fitted to the run at close
            layout = keep(("layout", structure, has_top, self._blueprint_args["duration"], top_bounds, side_bounds),
                          self._layout_chunks)
            self._blueprint = BlueprintStream(rec, APP_ID)
            self._blueprint.send(layout)
        static = keep(("signals", structure), lambda: Chunk.from_record_batch(
            _static_batch(self._signals, self._plan, structure.styles), index=None))
        if has_top:
            self._outline = _outline(*(float(v) for v in info.geometry.get("vehicle_size", DEFAULT_VEHICLE_SIZE)))
            key = ("top", value_key(info.geometry), self._side, top_bounds, side_bounds)
            static = static + keep(key, lambda: self._top_chunks(info.geometry, top_bounds, side_bounds))
        rec.send_chunks(static)

    def write(self, step: np.ndarray, time: np.ndarray, values: np.ndarray) -> None:
        """Buffer a block; send a chunk once ``chunk_steps`` rows are buffered."""
        if self._closed:
            raise RuntimeError("RerunSink.write called before open (or after close)")
        block = check_block(step, time, values, self._n_in)
        if self._rec is None or len(block[0]) == 0:
            return
        self._buf.append(block)
        self._buffered += len(block[0])
        if self._buffered >= self.chunk_steps and not self._tail_follows():
            if self._meta_body is None:  # the run document, "running", with the first chunk sent before
                self._log_meta("running")  # the end (a run of one chunk gets only the final one, at close)
            self._send()

    def _tail_follows(self) -> bool:
        """The run's remaining steps (known from its metadata) are fewer than a chunk: they go out with
        the rows buffered now, as one chunk at close (a run shorter than two chunks is one chunk:
        rerun's cost is mostly per entity and chunk)."""
        left = self._expected - self._sent - self._buffered if self._expected else 0
        return 0 < left < self.chunk_steps and self._buffered < 2 * self.chunk_steps

    def close(self, status: str = "ok") -> None:
        """Send what is buffered, log the final status, finalize the file; idempotent.

        With ``await_summary`` the file is finalized by :meth:`log_summary` instead.
        """
        if self._closed:
            return
        self._closed = True
        self._status = status
        rec = self._rec
        if rec is None:
            return
        try:
            self._send()
            self._send_value_axes()
            self._log_meta(status)
            if self._last is not None and status != "ok":
                self._log_status_event(status)
        finally:
            self._flush()
            if not self.await_summary:
                self._finalize()

    def log_summary(self, summary: dict[str, Any] | None) -> None:
        """Add the run summary (:func:`fmu_driver.scenario.summarize`) to the *run* document.

        Before :meth:`close`, it is written at close; after it (``await_summary=True``), now,
        and the file is finalized. ``None``: finalize without a summary. A sink without a file
        or viewer, or one already finalized, ignores the call.
        """
        self._summary = dict(summary) if summary else None
        if not self._closed or self._rec is None:
            return
        try:
            if self._summary:
                self._log_meta(self._status)
        finally:
            self._flush()
            self._finalize()

    def _finalize(self) -> None:
        rec, self._rec = self._rec, None
        self._blueprint = None
        if rec is not None:
            rec.disconnect()

    # -- chunks ------------------------------------------------------------------------

    def _send(self) -> None:
        if not self._buf or self._rec is None:
            return
        step = np.concatenate([b[0] for b in self._buf])
        time = np.concatenate([b[1] for b in self._buf])
        values = np.concatenate([b[2] for b in self._buf])
        self._sent += self._buffered
        self._buf, self._buffered = [], 0
        if self._derived:
            values = np.column_stack([values] + [values[:, p] - values[:, m].sum(axis=1)
                                                 for p, m in self._derived])
        with np.errstate(invalid="ignore"):
            np.fmin(self._lo, values.min(axis=0), out=self._lo)
            np.fmax(self._hi, values.max(axis=0), out=self._hi)
        ns = np.rint(time * 1e9).astype(np.int64).astype("timedelta64[ns]")
        columns = [pa.array(step), pa.array(ns)] + _scalar_columns(values, self._plan)
        if self._pose_idx is not None:
            columns += self._pose_arrays(values)
        batch = pa.RecordBatch.from_arrays(columns, schema=self._schema)
        self._rec.send_record_batch(batch, index=["step", "sim_time"])
        self._last = (int(step[-1]), float(time[-1]))
        now = _time.monotonic()
        if now - self._synced_at >= self.sync_every:   # otherwise rerun's writer catches up
            self._flush()
            self._synced_at = now

    def _flush(self) -> None:
        """Wait until the sent chunks are written to the file (and sent to the viewer)."""
        if self._rec is None or not self._flushing:
            return
        try:
            self._rec.flush(timeout_sec=2.0)
        except RuntimeError as err:  # a viewer that stopped answering; keep the file going
            self._flushing = False
            reason = str(err).splitlines()[0]
            # the file writer died (a full disk): its error names the file, or, with no viewer to
            # blame, the flush timed out (rerun's own message once the writer is gone)
            if self.path is not None and ("file" in reason.lower() or self.viewer_url is None):
                raise OSError(f"the recording's file writer stopped: {reason}") from None
            self._warn(f"rerun: viewer at {self.viewer_url} stopped receiving ({reason})")

    def _pose_arrays(self, values: np.ndarray) -> list[pa.Array]:
        """Per step: the car, and the driven-path segment from the step before (shown up to the cursor)."""
        ix, iy, ipsi = self._pose_idx  # type: ignore[misc]
        x, y, psi = values[:, ix], values[:, iy], values[:, ipsi]
        arrays = top_view.pose_arrays(x, y, psi, self._previous_xy, self._outline, self._side)
        self._previous_xy = np.array([x[-1], y[-1]])
        return arrays

    def _layout_chunks(self) -> list[Chunk]:
        """The task layout without its fitted value axes, as blueprint chunks."""
        collector = Collector()
        default_blueprint(self._signals, **self._blueprint_args)._log_to_stream(collector)
        return collector.chunks(blueprint_time=0)

    def _top_chunks(self, geometry: dict[str, Any], top_bounds: Any, side_bounds: Any) -> list[Chunk]:
        """The static top (and side) view: road, cones, scale bars, the per-step entities' styles."""
        collector = Collector()
        top_view.log_geometry(collector, geometry, self._side, top_bounds, side_bounds)  # type: ignore[arg-type]
        top_view.log_pose_style(collector, self._side)  # type: ignore[arg-type]
        return collector.chunks()

    def _send_value_axes(self) -> None:
        """The task layout's value axes, fitted to the whole run (``blueprint.value_axes``), into its store."""
        if self._blueprint is None or self._info.layout is None:
            return
        ranges = {s.path: (float(lo), float(hi)) for s, lo, hi in zip(self._signals, self._lo, self._hi)}
        collector = Collector()
        descriptor, sample = _axis_range()
        for entity, value_range in value_axes(self._info.layout, self._blueprint_args["duration"], ranges):
            collector.add(entity, descriptor, pa.array([value_range], type=sample.type))
        self._blueprint.send(collector.chunks(blueprint_time=1))

    # -- static content ----------------------------------------------------------------

    def _log_meta(self, status: str) -> None:
        assert self._rec is not None
        if self._meta_body is None:
            self._meta_body = document_body(self._info, self._signals)
        text = metadata_markdown(self._info, self._signals, status, self._summary, self._meta_body)
        self._rec.log("/meta", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)

    def _log_status_event(self, status: str) -> None:
        assert self._rec is not None and self._last is not None
        step, time = self._last
        self._rec.send_columns(
            "/meta/status",
            indexes=_index(np.array([step]), np.array([time])),
            columns=rr.TextLog.columns(text=[status], level=["ERROR"]),
        )

    # -- viewers -----------------------------------------------------------------------

    def _spawn_viewer(self, rec: rr.RecordingStream) -> str | None:
        try:
            rec.spawn(port=self.spawn_port, connect=False, hide_welcome_screen=True)
        except Exception as err:  # noqa: BLE001 - any failure to start a viewer is a warning only
            self._warn(f"rerun: no viewer spawned ({str(err).strip().splitlines()[0]}); recording to file only")
            return None
        return self._reachable(f"rerun+http://127.0.0.1:{self.spawn_port}/proxy")

    def _reachable(self, url: str | None) -> str | None:
        """``url`` if a TCP connection to its host and port opens within ``probe_timeout``."""
        if not url:
            return None
        parsed = urlparse(url)
        if parsed.scheme not in ("rerun", "rerun+http", "rerun+https") or not parsed.hostname:
            self._warn(f"rerun: connect URL {url!r} is not like 'rerun+http://HOST:PORT/proxy'; recording to file only")
            return None
        port = parsed.port or (443 if parsed.scheme == "rerun+https" else 9876)
        try:
            with socket.create_connection((parsed.hostname, port), timeout=self.probe_timeout):
                return url
        except OSError as err:
            self._warn(f"rerun: viewer at {url} cannot be reached ({err.strerror or err}); recording to file only")
            return None

    def _warn(self, message: str) -> None:
        if not self._warned:
            self._warned = True
            LOG.warning(message)

    def _pose_indices(self, info: RunInfo) -> tuple[int, int, int] | None:
        if not info.pose:
            return None
        index = {s.path: i for i, s in enumerate(self._signals)}
        missing = [p for p in info.pose if p not in index]
        if len(info.pose) != 3 or missing:
            raise ValueError(f"RunInfo.pose {info.pose!r}: expected 3 signal paths (x, y, heading); not signals: {missing}")
        return tuple(index[p] for p in info.pose)  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)  # eq=False: a key by identity (made once per structure, below)
class Structure:
    """What a recording of a set of signals with a task layout records."""

    #: the signals, the layout's display-only differences appended
    signals: tuple[Signal, ...]
    #: each difference: index of its plus term, indices of its minus terms (computed per chunk)
    derived: tuple[tuple[int, list[int]], ...]
    #: the entities (:func:`fmu_driver.record.layout.entity_plan`)
    plan: tuple[Entity, ...]
    #: the scalar chunks' Arrow schema
    schema: pa.Schema
    #: legend name and colour per drawn path (:meth:`fmu_driver.record.layout.RecordLayout.styles`)
    styles: Mapping[str, tuple[str, tuple[int, int, int] | None]]
    #: its static content may be kept (:mod:`fmu_driver.record.static_chunks`) under it
    keep: bool = True


@functools.lru_cache(maxsize=32)
def _structure(signals: tuple[Signal, ...], layout: Any, keep: bool = True) -> Structure:
    """The :class:`Structure` of ``signals`` with task ``layout``, checked (made once per structure,
    the same object again after: a cheap key for what is kept)."""
    check_signals(signals)
    derived: list[tuple[int, list[int]]] = []
    if layout is not None and layout.derived:
        index = {s.path: i for i, s in enumerate(signals)}
        extra = tuple(layout.derived_signals())
        check_signals(signals + extra)  # the derived paths are not signals' paths
        derived = [(index[d.plus], [index[m] for m in d.minus]) for d in layout.derived]
        signals += extra
    plan = tuple(entity_plan(signals, layout.paths if layout is not None else None))
    styles = layout.styles() if layout is not None else {}
    return Structure(signals, tuple(derived), plan, _scalar_schema(signals, plan), styles, keep)


@functools.lru_cache(maxsize=32)
def _outline(length: float, width: float) -> np.ndarray:
    """The car's body-frame drawing (:func:`fmu_driver.record.top_view.vehicle_outline`), made once per size."""
    outline = top_view.vehicle_outline(length, width)
    outline.flags.writeable = False
    return outline


@functools.cache
def _axis_range() -> tuple[Any, pa.Array]:
    """The descriptor and Arrow values of ``rrb.ScalarAxis(range=...)``'s range, as rerun converts them
    (a run's value axes are built with its type, without an archetype per plot)."""
    (batch,) = [b for b in rrb.ScalarAxis(range=(0.0, 1.0)).as_component_batches()
                if b.component_descriptor().component == "ScalarAxis:range"]
    return batch.component_descriptor(), batch.as_arrow_array()


def _static_batch(signals: Sequence[Signal], plan: Sequence[Entity],
                  styles: Mapping[str, tuple[str, tuple[int, int, int] | None]] | None = None) -> pa.RecordBatch:
    """One row of every entity's static description, sent as one batch (rerun makes a chunk per entity).

    Per entity, one value per instance (its signals, :func:`fmu_driver.record.layout.entity_plan`):
    the legend names (``SeriesLines:names``; a drawn signal's name and colour in the task layout,
    ``styles``, else :func:`series_name`, or for a bundle the last part of the path and the unit)
    and, as ``rr.AnyValues`` logs them, ``unit``, ``description``, ``group``, ``truth`` (strings,
    ``""`` when there is none) and ``signals``, the signal path of each instance (the entity path
    is its escaped form, :func:`fmu_driver.record.layout.rerun_path`). Every
    column is a one-row list array over one flat Arrow array (no per-value conversion).
    """
    styles = styles or {}
    names = {"SeriesLines:names": {"rerun:archetype": "rerun.archetypes.SeriesLines",
                                   "rerun:component_type": "rerun.components.Name"}}
    fields, values, offsets = [], [], [0]
    colors: list[tuple[pa.Field, list[int]]] = []
    for e in plan:
        members = [signals[i] for i in e.index]
        legend = [_legend(s, e.bundle, styles) for s in members]
        columns = [("SeriesLines:names", [n for n, _ in legend]), ("unit", [s.unit for s in members]),
                   ("description", [s.description for s in members]), ("group", [group_of(s) for s in members]),
                   ("truth", [s.truth for s in members])]
        columns.append(("signals", [s.path for s in members]))  # the names it reads back under
        for component, strings in columns:
            meta = {"rerun:kind": "data", "rerun:entity_path": e.path, "rerun:component": component,
                    **names.get(component, {})}
            fields.append(pa.field(f"{e.path}:{component}", _UTF8_LIST, metadata=meta))
            values += [v or "" for v in strings]
            offsets.append(len(values))
        if all(c is not None for _, c in legend):
            colors.append((_color_field(e.path), [_rgba(c) for _, c in legend]))  # type: ignore[arg-type]
    flat = pa.array(values, type=pa.utf8())
    arrays = [pa.ListArray.from_arrays(pa.array([0, b - a], type=pa.int32()), flat.slice(a, b - a), type=_UTF8_LIST)
              for a, b in zip(offsets[:-1], offsets[1:])]
    for field, rgba in colors:
        fields.append(field)
        arrays.append(pa.array([rgba], type=field.type))
    return pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields))


_UTF8_LIST = pa.list_(pa.field("item", pa.utf8(), nullable=False))
_F64_LIST = pa.list_(pa.field("item", pa.float64(), nullable=False))


def _legend(s: Signal, bundle: bool, styles: Mapping[str, tuple[str, tuple[int, int, int] | None]]
            ) -> tuple[str, tuple[int, int, int] | None]:
    if s.path in styles:
        return styles[s.path]
    if bundle:
        last = s.path.rsplit("/", 1)[-1]
        return (f"{last} [{s.unit}]" if s.unit else last), None
    return series_name(s), None


def _rgba(color: tuple[int, int, int]) -> int:
    """rerun's ``Color``: 0xRRGGBBAA."""
    r, g, b = (int(c) for c in color[:3])
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def _color_field(path: str) -> pa.Field:
    return pa.field(f"{path}:SeriesLines:colors", pa.list_(pa.field("item", pa.uint32(), nullable=False)), metadata={
        "rerun:kind": "data", "rerun:entity_path": path, "rerun:archetype": "rerun.archetypes.SeriesLines",
        "rerun:component": "SeriesLines:colors", "rerun:component_type": "rerun.components.Color"})


def _scalar_schema(signals: Sequence[Signal], plan: Sequence[Entity]) -> pa.Schema:
    """Arrow schema of a chunk of all scalar series: the two timelines, one ``Scalars`` column per
    entity (float64; a bundle's a list of one value per instance)."""
    fields = [pa.field("step", pa.int64()), pa.field("sim_time", pa.duration("ns"))]
    for e in plan:
        meta = {
            "rerun:kind": "data",
            "rerun:entity_path": e.path,
            "rerun:archetype": "rerun.archetypes.Scalars",
            "rerun:component": "Scalars:scalars",
            "rerun:component_type": "rerun.components.Scalar",
        }
        fields.append(pa.field(f"{e.path}:Scalars:scalars", _F64_LIST if e.bundle else pa.float64(), metadata=meta))
    return pa.schema(fields)


def _scalar_columns(values: np.ndarray, plan: Sequence[Entity]) -> list[pa.Array]:
    """The ``Scalars`` column of every entity of ``plan`` for a chunk of rows ``values`` (n, signals)."""
    n = len(values)
    columns_t = np.ascontiguousarray(values.T)
    out: list[pa.Array] = []
    for e in plan:
        if not e.bundle:
            out.append(pa.array(columns_t[e.index[0]]))
            continue
        k = len(e.index)
        flat = np.ascontiguousarray(values[:, list(e.index)]).ravel()  # row-major: a row's instances together
        out.append(pa.ListArray.from_arrays(pa.array(np.arange(0, n * k + 1, k, dtype=np.int32)), pa.array(flat),
                                            type=_F64_LIST))
    return out


def _expected_steps(info: RunInfo) -> int:
    """The run's steps from its metadata (``duration`` / ``step``; 0: not known)."""
    duration = _duration(info)
    try:
        step = float(info.metadata["step"])
    except (KeyError, TypeError, ValueError):
        return 0
    return int(round(duration / step)) if duration and step > 0 else 0


def _duration(info: RunInfo) -> float | None:
    """The run's simulated time [s] from its metadata (``None`` if absent)."""
    try:
        return float(info.metadata["duration"])
    except (KeyError, TypeError, ValueError):
        return None


def _index(step: np.ndarray, time: np.ndarray) -> list[rr.TimeColumn]:
    """Both timelines; ``sim_time`` rounded to the nearest ns (rerun would truncate float seconds)."""
    ns = np.rint(np.asarray(time) * 1e9).astype(np.int64).astype("timedelta64[ns]")
    return [rr.TimeColumn("step", sequence=step), rr.TimeColumn("sim_time", duration=ns)]


@dataclass
class RecordedSeries:
    """One scalar series read back from a recording: ``time`` in s (from int64 ns)."""

    step: np.ndarray
    time_ns: np.ndarray
    values: np.ndarray

    @property
    def time(self) -> np.ndarray:
        return self.time_ns * 1e-9


def read_scalar_series(path: str | os.PathLike[str]) -> dict[str, RecordedSeries]:
    """Every signal recorded as ``Scalars`` in a ``.rrd`` file, sorted by step (via ``rerun.chunk.RrdReader``).

    Keyed by signal path, as recorded in each entity's static ``signals`` component (the instances of a
    bundled entity, :func:`fmu_driver.record.layout.entity_plan`; an entity's path is the escaped one).
    """
    from rerun.chunk import RrdReader

    members: dict[str, list[str]] = {}
    parts: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if chunk.is_static:
            if "signals" in names:
                members[chunk.entity_path] = batch.column("signals").to_pylist()[-1]
            continue
        if "Scalars:scalars" not in names or "step" not in names or "sim_time" not in names:
            continue
        step = batch.column("step").to_numpy()
        time_ns = batch.column("sim_time").cast("int64").to_numpy()
        values = batch.column("Scalars:scalars").flatten().to_numpy().reshape(len(step), -1)
        parts.setdefault(chunk.entity_path, []).append((step, time_ns, values))
    out = {}
    for entity, pieces in parts.items():
        step, time_ns, values = (np.concatenate(p) for p in zip(*pieces))
        order = np.argsort(step, kind="stable")
        paths = members.get(entity, [entity])
        if values.shape[1] != len(paths):
            raise ValueError(f"{path}: entity {entity} has {values.shape[1]} scalars a row, "
                             f"its static 'signals' names {len(paths)}")
        for j, p in enumerate(paths):
            out[p] = RecordedSeries(step[order], time_ns[order], values[order, j])
    return out
