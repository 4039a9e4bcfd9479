"""Measured tracking data: load CSV / MATLAB ``.mat`` files through a variable mapping, validate.

A compensatory tracking run (Zaal et al. 2009, seed paper Fig. 4) is described by the time
vector ``t``, the target ``f_t`` and disturbance ``f_d`` forcing functions, the operator's control
output ``u``, the controlled-element output ``x`` and (optionally) the displayed error ``e``.
Several repeated runs of the same forcing may be stored side by side (columns of a 2-D ``.mat``
variable, or several CSV columns); the forcing is shared by all runs.

Everything inside is SI (rad, s): data in degrees is converted at load (``units="deg"``).
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import DataError, did_you_mean

#: canonical signal names and whether they are required
SIGNALS: dict[str, bool] = {"t": True, "f_t": True, "f_d": True, "u": True, "x": True, "e": False}
#: signals that may hold several runs (the forcing is shared)
RUN_SIGNALS = ("u", "x", "e")

#: mapping of the TU Delft AE2224-I yaw-tracking files (../shared/data/ae2224i/README.md)
AE2224I_MAPPING: dict[str, str] = {"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x", "e": "e"}


@dataclass(frozen=True)
class TrackingData:
    """One tracking condition: shared forcing and one or more runs of the operator's response.

    Attributes
    ----------
    source : str
        File the data came from (for error messages and reports).
    t : ndarray, shape (N,)
        Time [s], uniformly sampled with step ``dt``.
    f_t, f_d : ndarray, shape (N,)
        Target and disturbance forcing functions [rad]; ``f_d`` enters at the controlled
        element's input (``x = Hc (u + f_d)``).
    u, x : ndarray, shape (N, R)
        Control output and controlled-element output of R runs [rad].
    e : ndarray, shape (N, R) or None
        Displayed error ``f_t - x`` [rad] when recorded.
    """

    source: str
    t: np.ndarray
    f_t: np.ndarray
    f_d: np.ndarray
    u: np.ndarray
    x: np.ndarray
    e: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return float(self.t[1] - self.t[0])

    @property
    def n_runs(self) -> int:
        """Number of repeated runs R."""
        return int(self.u.shape[1])

    def average(self) -> "TrackingData":
        """The ensemble average over the runs (one run); averaging removes part of the remnant."""
        mean = lambda a: None if a is None else a.mean(axis=1, keepdims=True)  # noqa: E731
        return replace(self, u=mean(self.u), x=mean(self.x), e=mean(self.e), source=f"{self.source} (mean of {self.n_runs} runs)")

    def run(self, i: int) -> "TrackingData":
        """Run ``i`` (0-based) alone."""
        if not 0 <= i < self.n_runs:
            raise DataError(f"{self.source}: run {i} requested, the file holds runs 0..{self.n_runs - 1}")
        pick = lambda a: None if a is None else a[:, i : i + 1]  # noqa: E731
        return replace(self, u=pick(self.u), x=pick(self.x), e=pick(self.e), source=f"{self.source} (run {i + 1})")

    def window(self, duration: float) -> "TrackingData":
        """The last ``duration`` seconds (e.g. the 81.92 s measurement window of a 90 s run)."""
        n = int(round(duration / self.dt))
        if n > self.t.size:
            raise DataError(f"{self.source}: variable 't' covers {self.t.size * self.dt:.3f} s, shorter than the {duration} s window")
        cut = lambda a: None if a is None else a[-n:]  # noqa: E731
        return replace(self, t=self.t[-n:], f_t=self.f_t[-n:], f_d=self.f_d[-n:], u=cut(self.u), x=cut(self.x), e=cut(self.e))


#: first bytes of an HDF5 file; MATLAB v7.3 files put them after a 512-byte text header
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
#: the optional dependency that reads MATLAB v7.3 files (pyproject.toml)
MAT73_EXTRA = "mat73"


class _Text:
    """A file variable that holds text (a MATLAB char array, a CSV column of words): refused when used."""

    def __init__(self, kind: str):
        self.kind = kind


def _flatten(prefix: str, value, out: dict) -> None:
    """Structs become dotted names (``data_C1.u``); everything else one array or a :class:`_Text`.

    A cell array ``c`` (an object array or list) gives its elements as ``c{1}``, ``c{2}``, ... (MATLAB's
    1-based braces) and, when they are numeric vectors of one length, ``c`` itself as their columns
    (one run each); a struct array ``s`` gives ``s(1).u``, ... and ``s.u`` as the columns of all its
    elements' ``u`` (the runs).
    """
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(value, str):
        out[prefix] = _Text("text")
    elif isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.dtype == object):
        items = list(np.asarray(value, dtype=object).ravel(order="F")) if isinstance(value, np.ndarray) else list(value)
        if items and all(isinstance(v, dict) for v in items):  # struct array
            for i, v in enumerate(items):
                _flatten(f"{prefix}({i + 1})", v, out)
            for field in {k for v in items for k in v}:
                _cell_columns(f"{prefix}.{field}", [v.get(field) for v in items], out)
        else:  # cell array
            for i, v in enumerate(items):
                _flatten(f"{prefix}{{{i + 1}}}", v, out)
            _cell_columns(prefix, items, out)
    else:
        a = np.asarray(value)
        out[prefix] = a if a.dtype.kind in "biufc" else _Text(f"values of type {a.dtype}")


def _cell_columns(name: str, items: list, out: dict) -> None:
    """``out[name]``: the numeric vectors ``items`` as the columns of one array (runs), or a :class:`_Text`
    saying why not."""
    arrays = []
    for i, v in enumerate(items):
        a = None if v is None or isinstance(v, (str, dict, list)) else np.asarray(v)
        if a is None or a.dtype.kind not in "biuf" or a.squeeze().ndim > 1:
            out[name] = _Text(f"a cell or struct array whose element {i + 1} is not a numeric vector")
            return
        arrays.append(a.astype(float).reshape(-1))
    lengths = sorted({a.size for a in arrays})
    if len(lengths) != 1:
        out[name] = _Text(f"a cell or struct array of vectors of unequal lengths {lengths}")
        return
    out[name] = np.column_stack(arrays)


def _is_hdf5(path: Path) -> bool:
    with path.open("rb") as fh:
        head = fh.read(520)
    return head[:8] == _HDF5_SIGNATURE or head[512:520] == _HDF5_SIGNATURE


def _read_mat73(path: Path) -> dict:
    """MATLAB v7.3 (HDF5): arrays are stored transposed (column-major), classes in ``MATLAB_class``."""
    try:
        import h5py
    except ImportError:
        raise DataError(f"{path}: a MATLAB v7.3 (HDF5) file; reading it needs h5py: pip install 'fmu-driver[{MAT73_EXTRA}]'") from None
    out: dict = {}

    def walk(group, prefix: str) -> None:
        for key, item in group.items():
            if key.startswith("#"):  # '#refs#', '#subsystem#': MATLAB's internal groups
                continue
            name = f"{prefix}.{key}" if prefix else key
            cls = item.attrs.get("MATLAB_class", b"")
            cls = cls.decode() if isinstance(cls, bytes) else str(cls)
            if isinstance(item, h5py.Group):
                walk(item, name)
            elif item.dtype == h5py.ref_dtype:  # a cell array: references into '#refs#'
                cells = {}
                for i, ref in enumerate(np.asarray(item[()]).T.ravel(order="F")):
                    target = fh[ref]
                    if isinstance(target, h5py.Group):
                        cells[i] = _Text("a struct inside a cell")
                        continue
                    tcls = target.attrs.get("MATLAB_class", b"")
                    tcls = tcls.decode() if isinstance(tcls, bytes) else str(tcls)
                    cells[i] = _Text("text") if tcls == "char" else np.asarray(target[()]).T
                for i, v in cells.items():
                    out[f"{name}{{{i + 1}}}"] = v
                if any(isinstance(v, _Text) for v in cells.values()):
                    out[name] = _Text("a cell array whose elements are not all numeric vectors")
                else:
                    _cell_columns(name, list(cells.values()), out)
            elif cls == "char":
                out[name] = _Text("text")
            elif item.attrs.get("MATLAB_empty", 0):
                out[name] = np.zeros(0)
            else:
                a = np.asarray(item[()])
                if a.dtype.names and set(a.dtype.names) >= {"real", "imag"}:
                    a = a["real"] + 1j * a["imag"]
                out[name] = a.T if a.dtype.kind in "biufc" else _Text(f"values of type {a.dtype}")

    try:
        with h5py.File(path, "r") as fh:
            walk(fh, "")
    except DataError:
        raise
    except OSError as err:
        raise DataError(f"{path}: not a readable MATLAB v7.3 (HDF5) file ({err})") from None
    return out


def _read_mat(path: Path) -> dict:
    """Variables of a MATLAB file (v4, v5/v7 through scipy, v7.3 through h5py); structs flattened."""
    import scipy.io

    if _is_hdf5(path):
        return _read_mat73(path)
    try:
        raw = scipy.io.loadmat(path, simplify_cells=True)
    except NotImplementedError:  # scipy's word for v7.3 when the signature check above missed it
        return _read_mat73(path)
    except Exception as err:  # scipy raises several types for corrupt files
        raise DataError(f"{path}: not a readable MATLAB file ({str(err).splitlines()[0] if str(err) else type(err).__name__})") from None
    out: dict = {}
    for k, v in raw.items():
        if not k.startswith("__"):
            _flatten(k, v, out)
    return out


def _split(line: str, sep: str | None) -> list[str]:
    return [f.strip() for f in (next(csv.reader([line], delimiter=sep)) if sep else line.split())]


#: a number written with a decimal comma (``-1,5``, ``2,5e-3``), read when fields are not comma-separated
_DECIMAL_COMMA = re.compile(r"[+-]?(\d+,\d*|,\d+)([eE][+-]?\d+)?")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return bool(_DECIMAL_COMMA.fullmatch(text))
    return True


#: comment-line prefixes of delimited text files: '#', MATLAB/Octave's '%', and '//'
_COMMENTS = ("#", "%", "//")
_COMMENTS_B = tuple(c.encode() for c in _COMMENTS)


def _read_csv(path: Path) -> dict:
    """A delimited text file: comment lines (``#``, ``%``, ``//``) and blank lines skipped; the separator (comma,
    semicolon, tab or blanks) read from the first line; a header row of names, or none (then the
    columns are known by their 0-based index only)."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise DataError(f"{path}: cannot read ({err.strerror})") from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):  # UTF-16 with its byte-order mark (Excel's "Unicode text")
        try:
            raw = raw.decode("utf-16").encode("utf-8")
        except UnicodeDecodeError as err:
            raise DataError(f"{path}: starts with a UTF-16 byte-order mark but is not UTF-16 text ({err.reason} "
                            f"at offset {err.start}); expected a text CSV") from None
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise DataError(f"{path}: a binary file (NUL byte at offset {nul}); expected a text CSV with a header row")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        # a Windows export (Excel, LabVIEW) in its 8-bit code page, 'Übung [°]' in a comment or the
        # header row: read as cp1252; elsewhere (a data row) such a byte is refused
        line = raw[:err.start].count(b"\n")
        lines = raw.split(b"\n")
        header = next((i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith(_COMMENTS_B)), None)
        try:
            if not (lines[line].lstrip().startswith(_COMMENTS_B) or line == header):
                raise UnicodeDecodeError("cp1252", raw, err.start, err.end, "in a data row")
            text = raw.decode("cp1252")
        except UnicodeDecodeError:
            raise DataError(f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start}) in line "
                            f"{line + 1}; expected a text CSV") from None
    lines = [(i, ln) for i, ln in enumerate(text.splitlines(), start=1) if ln.strip() and not ln.lstrip().startswith(_COMMENTS)]
    if not lines:
        raise DataError(f"{path}: no data rows (only comments or blank lines); expected a header row and data rows")
    first = lines[0][1]
    sep = next((c for c in (",", ";", "\t") if c in first), None)
    header = _split(first, sep)
    if all(_is_number(h) for h in header):  # no header row
        header, body = [str(i) for i in range(len(header))], lines
    else:
        header, body = header, lines[1:]
        dup = sorted({h for h in header if header.count(h) > 1})
        if dup:
            raise DataError(f"{path}: column name(s) {dup} appear more than once in the header row")
    if not body:
        raise DataError(f"{path}: expected a header row and data rows")
    cols: list[list[float]] = [[] for _ in header]
    comma = sep != ","  # with ';', tab or blanks between fields a comma is the decimal mark (1,5 = 1.5)
    for lineno, line in body:
        row = _split(line, sep)
        if len(row) != len(header):
            hint = (" (decimal commas in a comma-separated file? they are read with ';' or tab between the fields)"
                    if sep == "," and 2 * len(row) >= 3 * len(header) else "")
            raise DataError(f"{path}: line {lineno} has {len(row)} fields, the header has {len(header)}{hint}")
        for c, (h, v) in enumerate(zip(header, row)):
            try:
                cols[c].append(float(v) if v else np.nan)
            except ValueError:
                if comma and _DECIMAL_COMMA.fullmatch(v):
                    cols[c].append(float(v.replace(",", ".")))
                    continue
                raise DataError(f"{path}: line {lineno}, column '{h}': '{v}' is not a number") from None
    out = {h: np.asarray(v) for h, v in zip(header, cols)}
    out.update({i: a for i, a in enumerate(out.values())})  # 0-based column indices
    return out


def _normalised(name: str) -> str:
    """Column-name key for a forgiving match: lower case, a trailing unit ``[deg]`` / ``(deg)`` and
    everything but letters and digits dropped (``"State X [deg]"`` -> ``"statex"``)."""
    name = re.sub(r"\s*[\[(][^\])]*[\])]\s*$", "", str(name))
    return re.sub(r"[^0-9a-z]", "", name.lower())


#: unit names a column header may end with (``"stick [deg]"``, ``"time (ms)"``) -> the unit
_HEADER_UNITS = {"deg": "deg", "degree": "deg", "degrees": "deg", "°": "deg", "rad": "rad", "radian": "rad",
                 "radians": "rad", "s": "s", "sec": "s", "second": "s", "seconds": "s", "ms": "ms",
                 "min": "min", "h": "h", "us": "us", "µs": "us"}


def declared_unit(name) -> str | None:
    """The unit a column name declares in a trailing ``[...]`` or ``(...)`` (``"stick [deg]"`` ->
    ``"deg"``), of those in :data:`_HEADER_UNITS`; ``None`` for none or another (``[m]``, ``[N]``)."""
    m = re.search(r"[\[(]\s*([^\])]+?)\s*[\])]\s*$", name) if isinstance(name, str) else None
    return _HEADER_UNITS.get(m.group(1).lower()) if m else None


def resolve_name(path: Path, raw: dict, name, key: str):
    """The file's variable for mapping value ``name`` (of signal ``key``).

    Parameters
    ----------
    path : Path
        The file (for messages).
    raw : dict
        The file's variables (names, and for CSV also 0-based column indices).
    name : str or int
        A variable or column name; an int or a string of digits is a 0-based CSV column index
        when no column has that name.  A name matches exactly, else case- and punctuation-blind
        with a trailing unit dropped (``state_x`` matches ``State X [deg]``) when that is unique.
    key : str
        The canonical signal (``t``, ``f_t``, ...).

    Returns
    -------
    hashable or None
        The key of ``raw``, or None when not found.

    Raises
    ------
    DataError
        A column index out of range, or a forgiving match that is ambiguous.
    """
    if name in raw:
        return name
    if isinstance(name, int) or (isinstance(name, str) and name.isdigit()):
        i = int(name)
        if i in raw:
            return i
        ncol = sum(isinstance(k, int) for k in raw)
        if ncol:
            raise DataError(f"{path}: column index {i} (for '{key}') out of range; the file has columns 0..{ncol - 1}")
        return None
    names = [k for k in raw if isinstance(k, str)]
    hits = [k for k in names if _normalised(k) == _normalised(name)]
    if len(hits) > 1:
        raise DataError(f"{path}: '{name}' (for '{key}') matches several variables {hits}; give the exact name")
    return hits[0] if hits else None


def _as_runs(path: Path, name: str, arrays: list, n: int | None) -> np.ndarray:
    """Stack one or several variables into an (N, R) array, runs along axis 1."""
    out = []
    for a in arrays:
        if isinstance(a, _Text):
            raise DataError(f"{path}: variable '{name}' holds {a.kind}, expected numbers")
        a = np.asarray(a)
        if a.dtype.kind == "c":
            raise DataError(f"{path}: variable '{name}' holds complex numbers, expected a real time series")
        if a.ndim > 2 and a.squeeze().ndim > 2:
            raise DataError(f"{path}: variable '{name}' has shape {a.shape}, expected samples x runs")
        a = np.atleast_2d(a.astype(float).squeeze())
        if a.shape[0] == 1 or (a.shape[1] == n and a.shape[0] != n):
            a = a.T
        if n is None:  # the time vector itself
            a = a.reshape(-1, 1) if 1 in a.shape or a.size == max(a.shape) else a
            n = a.shape[0]
        if a.shape[0] != n:
            raise DataError(f"{path}: variable '{name}' has {a.shape[0]} samples, 't' has {n}")
        out.append(a)
    return np.hstack(out)


def load_tracking(
    path: str | Path,
    mapping: Mapping[str, str | Sequence[str]] | None = None,
    *,
    units: str = "rad",
    dt: float | None = None,
    min_duration: float | None = None,
) -> TrackingData:
    """Load a tracking data file (``.mat`` or ``.csv``) and validate it.

    Parameters
    ----------
    path : str or Path
        The file; the format follows the suffix (``.mat``: MATLAB v4/v5/v7 through scipy, v7.3
        (HDF5) through the optional h5py, struct fields as dotted names ``s.u``; else a delimited
        text file: ``#`` comments, comma/semicolon/tab/blank separated, a header row or none).
    mapping : mapping, optional
        Canonical name (``t``, ``f_t``, ``f_d``, ``u``, ``x``, optional ``e``) -> variable or
        column name in the file (matched as :func:`resolve_name`: exactly, else ignoring case,
        punctuation and a trailing unit; a CSV column also by 0-based index).  For ``u``, ``x``,
        ``e`` a list of names gives several runs; a 2-D ``.mat`` variable holds runs as columns.
        Default: the canonical names themselves.
    units : {"rad", "deg"}
        Unit of the angle signals in the file; degrees are converted to rad.
    dt : float, optional
        Expected sample time [s]; a file sampled otherwise is rejected.
    min_duration : float, optional
        Shortest acceptable record [s] (e.g. the 81.92 s measurement window).

    Raises
    ------
    DataError
        One line naming the file and the variable: unreadable or binary file, missing variable,
        text or complex values, unequal lengths, NaN/inf, non-uniform or unexpected sample time,
        too short a record, a constant response (``u``, ``x``) or constant forcing (both ``f_t``
        and ``f_d``), unknown unit.
    """
    path = Path(path)
    if not path.is_file():
        what = "no such file" if not path.exists() else (
            "a folder" if path.is_dir() else "not a regular file (a device, FIFO or socket)")
        raise DataError(f"{path}: {what}; expected a .csv or .mat data file")
    if units not in ("rad", "deg"):
        raise DataError(f"{path}: units must be 'rad' or 'deg', got '{units}'")
    mapping = dict(mapping or {})
    unknown = set(mapping) - set(SIGNALS)
    if unknown:
        raise DataError(f"{path}: unknown mapping key(s) {sorted(unknown)}; expected {list(SIGNALS)}")
    raw = _read_mat(path) if path.suffix.lower() == ".mat" else _read_csv(path)

    def names_of(key: str) -> list:
        v = mapping.get(key, key)
        return [v] if isinstance(v, (str, int)) else list(v)

    def label(key: str) -> str:
        return str(names_of(key)[0])

    found_names: list = []  # (signal, the file's variable) as fetched

    def fetch(key: str) -> list | None:
        got = []
        for name in names_of(key):
            found = resolve_name(path, raw, name, key)
            if found is None:
                if SIGNALS[key] or key in mapping:
                    shown = sorted(str(k) for k in raw if isinstance(k, str))
                    raise DataError(f"{path}: variable '{name}' (for '{key}') not found{did_you_mean(name, shown)}; the file has {shown}")
                return None
            got.append(raw[found])
            found_names.append((key, found))
        return got

    t = _as_runs(path, label("t"), fetch("t"), None)
    if t.shape[1] != 1:
        raise DataError(f"{path}: variable '{label('t')}' must be one time vector, has {t.shape[1]} columns")
    t = t[:, 0]
    n = t.size
    if n < 3:
        raise DataError(f"{path}: variable '{label('t')}' has {n} samples, expected a time series")
    signals: dict[str, np.ndarray | None] = {}
    for key in ("f_t", "f_d", "u", "x", "e"):
        arrays = fetch(key)
        if arrays is None:
            signals[key] = None
            continue
        a = _as_runs(path, label(key), arrays, n)
        if key in ("f_t", "f_d"):
            if a.shape[1] != 1:
                raise DataError(f"{path}: variable '{label(key)}' must be one signal (shared by the runs), has {a.shape[1]} columns")
            a = a[:, 0]
        signals[key] = a
    for key, found in found_names:  # a unit in a column's header ("stick [deg]") must agree with `units`
        unit = declared_unit(found)
        if unit in ("deg", "rad") and key != "t" and unit != units:
            raise DataError(f"{path}: column '{found}' (for '{key}') is in {unit} by its header, the data "
                            f"are read as {units}: give --units {unit}")
        if key == "t" and unit not in (None, "s", "ms"):
            raise DataError(f"{path}: column '{found}' (for 't') is in {unit} by its header; expected "
                            "seconds (s or ms)")
        if key == "t" and unit == "ms":
            t = t * 1e-3
    for key, a in [("t", t)] + list(signals.items()):
        if a is not None and not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero((~np.isfinite(np.asarray(a).reshape(n, -1))).any(axis=1))[0])
            raise DataError(f"{path}: variable '{label(key)}' has NaN/inf values (first at sample {bad})")
    runs = {signals[k].shape[1] for k in RUN_SIGNALS if signals[k] is not None}
    if len(runs) != 1:
        raise DataError(f"{path}: variables {[label(k) for k in RUN_SIGNALS]} hold unequal numbers of runs {sorted(runs)}")
    # uniform sampling: every sample within 1 % of a step of the grid t0 + k h (a time column
    # written with few digits, e.g. 60 Hz as 0.016667, is still uniform; a gap or jitter is not)
    step = np.diff(t)
    h = float((t[-1] - t[0]) / (n - 1))
    off = np.abs(t - (t[0] + np.arange(n) * h)) > 0.01 * abs(h) if h else np.ones(n, bool)
    if h <= 0 or np.any(step <= 0) or np.any(off):
        back = np.flatnonzero(step <= 0)
        k = int(back[0]) + 1 if back.size else int(np.flatnonzero(np.abs(step - h) > 0.01 * abs(h))[0]) + 1
        what = "goes back or repeats" if back.size else "jumps (a gap or an uneven step)"
        raise DataError(f"{path}: variable '{label('t')}' is not uniformly increasing: it {what} at sample {k} "
                        f"({t[k - 1]:.9g} -> {t[k]:.9g} s; steps {step.min():.6g}..{step.max():.6g} s)")
    # a time column written with few digits gives h a little off the true rate: take the rate
    # rounded to 0.01 Hz when its grid fits the time column as well
    rate = round(1.0 / h, 2)
    if rate > 0 and np.max(np.abs(t - (t[0] + np.arange(n) / rate))) <= 0.01 * h:
        h = 1.0 / rate
    t = t[0] + np.arange(n) * h
    if dt is not None and abs(h - dt) > 1e-6 * dt:
        raise DataError(f"{path}: variable '{label('t')}' has sample time {h:.6g} s, expected {dt:.6g} s")
    if min_duration is not None and n * h < min_duration - 1e-9:
        raise DataError(f"{path}: variable '{label('t')}' covers {n * h:.3f} s, shorter than the {min_duration} s window")
    for key in ("u", "x"):
        flat = np.flatnonzero(np.ptp(signals[key], axis=0) == 0)
        if flat.size:
            raise DataError(f"{path}: variable '{label(key)}' is constant (run {flat[0] + 1}): expected a measured response")
    if all(np.ptp(signals[k]) == 0 for k in ("f_t", "f_d")):
        raise DataError(f"{path}: variables '{label('f_t')}' and '{label('f_d')}' are both constant: expected forcing functions")
    scale = np.pi / 180.0 if units == "deg" else 1.0
    sc = lambda a: None if a is None else a * scale  # noqa: E731
    return TrackingData(
        source=str(path), t=t, f_t=sc(signals["f_t"]), f_d=sc(signals["f_d"]),
        u=sc(signals["u"]), x=sc(signals["x"]), e=sc(signals["e"]),
    )


def join_runs(records: Sequence[TrackingData]) -> TrackingData:
    """Several files of one condition (one run each, or several) as one record of all their runs.

    Parameters
    ----------
    records : sequence of TrackingData
        Loaded files; they must share the time base and the forcing.

    Returns
    -------
    TrackingData
        The first record's time and forcing with the runs of all records side by side.

    Raises
    ------
    DataError
        No records, or a record whose length, sample time or forcing differs from the first one's
        (forcing compared to 1e-6 of its peak).
    """
    if not records:
        raise DataError("join_runs: no records given")
    first = records[0]
    for r in records[1:]:
        if r.t.size != first.t.size or abs(r.dt - first.dt) > 1e-9 * first.dt:
            raise DataError(f"{r.source}: {r.t.size} samples at {r.dt:.6g} s, {first.source} has {first.t.size} at "
                            f"{first.dt:.6g} s; runs of one condition must share the time base")
        for key in ("f_t", "f_d"):
            a, b = getattr(first, key), getattr(r, key)
            if np.max(np.abs(a - b)) > 1e-6 * max(np.max(np.abs(a)), 1e-300):
                raise DataError(f"{r.source}: '{key}' differs from that of {first.source}; runs of one condition share the forcing")
    has_e = all(r.e is not None for r in records)
    cat = lambda key: np.hstack([getattr(r, key) for r in records])  # noqa: E731
    return replace(first, source=f"{first.source} + {len(records) - 1} more file(s)", u=cat("u"), x=cat("x"),
                   e=cat("e") if has_e else None)


def load_ae2224i(path: str | Path) -> TrackingData:
    """Load one TU Delft AE2224-I file (``subjN_CM.mat``: degrees, 100 Hz, 8192 samples x 5 runs)."""
    return load_tracking(path, AE2224I_MAPPING, units="deg", dt=0.01, min_duration=81.92)
