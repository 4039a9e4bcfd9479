"""A recording's static content as rerun chunks, built once per process and sent again as they are.

The static part of a recording (the signals' names, units and descriptions, the top view's road,
cones and styles, a task layout's blueprint less its value axes) depends on the run's structure,
not its data. It is built through rerun's own API the first time (archetypes and their
``as_component_batches``, exactly what ``RecordingStream.log`` converts), kept as
:class:`rerun.chunk.Chunk` objects under a key made of everything it was built from, and a later
recording of the same structure sends those chunks (``send_chunks``) instead of building and
converting them again: in a script that records many runs, or the benchmark, every run after
the first (sweep workers do not record). Building them costs about 20 ms for an ISO 3888-1 run
(rerun's archetype conversion in Python and one chunk per logged entity); sending the kept chunks
about 1 ms (``benchmarks/bench_rerun.py``).

A task blueprint goes into one blueprint store per recording (:class:`BlueprintStream`): its
structure at open, its value axes, fitted to the run, at close.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable, Hashable, Iterable

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun_bindings as bindings
from rerun.chunk import Chunk

#: Kept structures (each a few hundred chunks at most).
MAX_KEPT = 32
_KEPT: OrderedDict[Hashable, list[Chunk]] = OrderedDict()


class Collector:
    """Stands in for a :class:`rerun.RecordingStream` where code logs to one (``log`` and
    ``set_time`` only: rerun's ``Blueprint._log_to_stream``, :func:`fmu_driver.record.top_view.log_geometry`).

    Keeps every logged entity's component batches as ``log`` converts them; a component logged
    twice keeps the later batch (what rerun's latest-at query shows). :meth:`chunks` makes them
    rerun chunks, one per entity, all at one time.
    """

    def __init__(self) -> None:
        self._columns: dict[tuple[str, str], tuple[Any, pa.Array]] = {}

    def log(self, entity_path: str, entity: Any, *extra: Any, static: bool = False) -> None:  # noqa: ARG002
        """As ``RecordingStream.log`` (``static`` is decided by :meth:`chunks`)."""
        for part in (entity, *extra):
            as_batches = getattr(part, "as_component_batches", None)
            for batch in (as_batches() if as_batches is not None else part):
                self.add(entity_path, batch.component_descriptor(), batch.as_arrow_array())

    def add(self, entity_path: str, descriptor: Any, values: pa.Array) -> None:
        """One component batch as ``as_component_batches`` gives it (its descriptor and Arrow values)."""
        self._columns[(str(entity_path), descriptor.component)] = (descriptor, values)

    def set_time(self, *args: Any, **kwargs: Any) -> None:
        """Ignored: the time of the chunks is given to :meth:`chunks`."""

    def chunks(self, blueprint_time: int | None = None) -> list[Chunk]:
        """The logged entities as chunks: static (``None``), or at ``blueprint_time`` on the
        ``blueprint`` timeline, the one the viewer reads a blueprint on (rerun's blueprint stream
        adds the wall-clock ``log_time``; without it the file's footer is ~0.5 ms quicker to write)."""
        fields: list[pa.Field] = []
        arrays: list[pa.Array] = []
        if blueprint_time is not None:
            fields.append(pa.field("blueprint", pa.int64()))
            arrays.append(pa.array([blueprint_time], pa.int64()))
        for (path, component), (descriptor, values) in self._columns.items():
            meta = {"rerun:kind": "data", "rerun:entity_path": path, "rerun:component": component}
            if descriptor.archetype:
                meta["rerun:archetype"] = descriptor.archetype
            if descriptor.component_type:
                meta["rerun:component_type"] = descriptor.component_type
            list_type = pa.list_(pa.field("item", values.type))
            fields.append(pa.field(f"{path}:{component}", list_type, metadata=meta))
            arrays.append(pa.ListArray.from_arrays(pa.array([0, len(values)], pa.int32()), values, type=list_type))
        if len(arrays) == (0 if blueprint_time is None else 1):
            return []
        batch = pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields))
        index = None if blueprint_time is None else ["blueprint"]
        return Chunk.from_record_batch(batch, index=index)


def kept(key: Hashable, build: Callable[[], list[Chunk]]) -> list[Chunk]:
    """The chunks kept under ``key``, built by ``build()`` the first time (at most :data:`MAX_KEPT`
    keys; the one built longest ago goes first). A ``key`` that cannot be hashed keeps nothing."""
    if not hashable(key):
        return build()
    chunks = _KEPT.get(key)
    if chunks is None:
        chunks = _KEPT[key] = build()
        if len(_KEPT) > MAX_KEPT:
            _KEPT.popitem(last=False)
    return chunks


def hashable(value: Any) -> bool:
    """``value`` can be a key (a layout or geometry given with lists or arrays in it cannot)."""
    try:
        hash(value)
    except TypeError:
        return False
    return True


def forget() -> None:
    """Drop every kept structure (the next recording of each builds it again)."""
    _KEPT.clear()


def value_key(value: Any) -> Hashable:
    """A hashable key for static content built from ``value``: arrays by shape, dtype and bytes;
    mappings, lists and tuples item by item; anything else as it is (it must be hashable)."""
    if isinstance(value, np.ndarray):
        return ("ndarray", value.shape, value.dtype.str, value.tobytes())
    if isinstance(value, dict):
        return ("dict", tuple((k, value_key(v)) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(value_key(v) for v in value))
    return value


class BlueprintStream:
    """The blueprint store of one recording: what :meth:`send` gets is added to it and made the
    recording's active and default blueprint, in every sink of ``rec``.

    rerun's ``send_blueprint`` does the same for a whole :class:`rerun.blueprint.Blueprint`,
    converted anew each time; here the blueprint comes as chunks (:class:`Collector`), and a
    later part (the value axes at close) goes into the same store.
    """

    def __init__(self, rec: rr.RecordingStream, application_id: str) -> None:
        self._rec = rec
        self._stream = rr.RecordingStream._from_native(bindings.new_blueprint(
            application_id=application_id, make_default=False, make_thread_default=False, default_enabled=True))
        self._storage = self._stream.memory_recording().storage

    def send(self, chunks: Iterable[Chunk]) -> None:
        self._stream.send_chunks(list(chunks))
        bindings.send_blueprint(self._storage, True, True, recording=self._rec.to_native())
