"""The results table: every signal of a run as one Parquet file (pyarrow).

Columns are ``step`` (int64), ``time`` (float64, s) and one float64 column per signal,
named by its entity path (e.g. ``/vehicle/theta``). Blocks are written as Parquet row
groups as they arrive, each row group collecting at least ``row_group_rows`` rows (a row
group costs a few ms of fixed overhead for 40 columns, and Parquet makes rows readable
only once the footer is written at close, so smaller groups would buy nothing). The
file is written as ``<name>.partial``
and renamed to ``<name>`` by :meth:`ResultsSink.close`, which also stores the run's
status (``"ok"`` or the reason it stopped) in the file's key-value metadata, so a run
that failed half way leaves a valid file with every row written before the failure.

A process killed outright (e.g. an FMU crashing the interpreter) never reaches
``close``: it leaves only the ``.partial`` file (without the Parquet footer) and never
touches a file already at ``<name>``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import DataError
from .sink import RunInfo, Signal, check_block, check_signals, run_info_dict

STATUS_KEY = "fmu_driver.status"
SIGNALS_KEY = "fmu_driver.signals"
RUN_KEY = "fmu_driver.run"


class ResultsSink:
    """Write a run to a Parquet results file, one row group per block.

    Parameters
    ----------
    path
        The final file, e.g. ``<out>/results.parquet``; written as ``<path>.partial``
        until :meth:`close`.
    compression
        Parquet codec (``"zstd"``, ``"snappy"``, ``"none"``, ...).
    row_group_rows
        Blocks are buffered until this many rows, then written as one row group.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, compression: str = "snappy", row_group_rows: int = 4096
    ) -> None:
        if int(row_group_rows) < 1:
            raise ValueError(f"ResultsSink: row_group_rows must be a positive integer, got {row_group_rows!r}")
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        self.compression = compression
        self.row_group_rows = int(row_group_rows)
        self._buf: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._buffered = 0
        self._writer: pq.ParquetWriter | None = None
        self._schema: pa.Schema | None = None
        self._closed = False
        self.rows_written = 0

    def open(self, info: RunInfo, signals: Sequence[Signal]) -> None:
        """Create ``<path>.partial`` with the schema: units and descriptions in field metadata."""
        check_signals(signals)
        fields = [pa.field("step", pa.int64()), pa.field("time", pa.float64(), metadata={"unit": "s"})]
        fields += [
            pa.field(s.path, pa.float64(), metadata={"unit": s.unit, "description": s.description, "group": s.group})
            for s in signals
        ]
        meta = {
            SIGNALS_KEY: json.dumps([_signal_dict(s) for s in signals]),
            RUN_KEY: json.dumps(run_info_dict(info), default=_json_default),
        }
        self._schema = pa.schema(fields, metadata=meta)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = pq.ParquetWriter(self.partial_path, self._schema, compression=self.compression)
        self._closed = False
        self._buf, self._buffered = [], 0
        self.rows_written = 0

    def write(self, step: np.ndarray, time: np.ndarray, values: np.ndarray) -> None:
        """Append a block; write a row group once ``row_group_rows`` rows are buffered."""
        if self._writer is None or self._schema is None:
            raise RuntimeError("ResultsSink.write called before open (or after close)")
        block = check_block(step, time, values, len(self._schema) - 2)
        self._buf.append(block)
        self._buffered += len(block[0])
        if self._buffered >= self.row_group_rows:
            self._write_row_group()

    def _write_row_group(self) -> None:
        if not self._buf or self._writer is None or self._schema is None:
            return
        step, time = (np.concatenate([b[i] for b in self._buf]) for i in (0, 1))
        values = np.concatenate([b[2] for b in self._buf])
        self._buf, self._buffered = [], 0
        arrays = [pa.array(step), pa.array(time)] + [pa.array(values[:, j]) for j in range(values.shape[1])]
        self._writer.write_table(pa.Table.from_arrays(arrays, schema=self._schema))
        self.rows_written += len(step)

    def close(self, status: str = "ok") -> None:
        """Store ``status`` in the file metadata, write the footer, rename to the final path."""
        if self._closed or self._writer is None:
            self._closed = True
            return
        self._closed = True
        try:
            self._write_row_group()
        finally:
            writer, self._writer = self._writer, None
        try:
            writer.add_key_value_metadata({STATUS_KEY: str(status)})
        finally:
            writer.close()
        os.replace(self.partial_path, self.path)


def read_results(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a results file into ``{column: array}`` (``step``, ``time`` and one per signal path)."""
    table = _read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def results_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The run's status, signals (path, unit, description, group, ...) and run info of a results file."""
    try:
        kv = pq.ParquetFile(path).metadata.metadata or {}
    except (OSError, pa.ArrowInvalid) as err:
        raise DataError(f"{path}: not a readable Parquet results file ({err})") from None
    kv = {k.decode(): v.decode() for k, v in kv.items()}
    return {
        "status": kv.get(STATUS_KEY, ""),
        "signals": json.loads(kv.get(SIGNALS_KEY, "[]")),
        "run": json.loads(kv.get(RUN_KEY, "{}")),
    }


def _read_table(path: str | os.PathLike[str]) -> pa.Table:
    path = Path(path)
    if not path.exists():
        partial = path.with_name(path.name + ".partial")
        hint = f" (only {partial.name} exists: the run was killed before it closed)" if partial.exists() else ""
        raise DataError(f"{path}: no such results file{hint}")
    try:
        return pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as err:
        raise DataError(f"{path}: not a readable Parquet results file ({err})") from None


def _signal_dict(s: Signal) -> dict[str, str]:
    return {k: getattr(s, k) for k in s.__dataclass_fields__}


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)
