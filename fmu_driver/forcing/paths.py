"""Lateral target paths ``y(x)`` in the ground plane (ISO 8855 axes: x forward, y left, m).

Every path offers the same small interface (:class:`LateralPath`): ``y(x)`` and
``heading(x)`` vectorised, ``x_range`` and ``sample(n_points)`` for drawing.  A driver's
preview asks for ``y`` at arbitrary ``x`` ahead of the vehicle, so outside ``x_range`` every
path continues *straight along its end tangent*: ``y(x) = y(x_end) + y'(x_end) (x - x_end)``,
which keeps ``y`` and the heading continuous.  Paths whose ends are level (the ISO lane change,
a straight road) therefore continue at constant ``y``.
"""

from __future__ import annotations

import csv
import math
import os
import re
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.interpolate

from fmu_driver.errors import DataError, ModelError


@runtime_checkable
class LateralPath(Protocol):
    """What the driver, the master and the recording need from a target path."""

    x_range: tuple[float, float]

    def y(self, x):
        """Lateral position [m] of the path at ``x`` [m] (scalar or array)."""

    def heading(self, x):
        """Heading ``atan(dy/dx)`` [rad] of the path at ``x``."""

    def sample(self, n_points: int) -> np.ndarray:
        """``(n_points, 2)`` array of ``(x, y)`` over ``x_range`` for drawing."""


def _as_result(x_in, value: np.ndarray):
    return float(value) if np.ndim(x_in) == 0 else value


class TargetPath(ABC):
    """Base of the bundled paths: subclasses define ``y`` and ``y'`` inside ``x_range``."""

    x_range: tuple[float, float]

    @abstractmethod
    def _eval(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(y, dy/dx)`` for ``x`` within ``x_range``."""

    def _clip(self, x) -> tuple[np.ndarray, np.ndarray]:
        xa = np.asarray(x, dtype=float)
        return xa, np.minimum(np.maximum(xa, self.x_range[0]), self.x_range[1])

    def y(self, x):
        """Lateral position [m] at ``x`` [m]; straight along the end tangents outside ``x_range``."""
        xa, xc = self._clip(x)
        y, dy = self._eval(xc)
        return _as_result(x, y + dy * (xa - xc))

    def slope(self, x):
        """``dy/dx`` at ``x`` (the end slope outside ``x_range``)."""
        return _as_result(x, self._eval(self._clip(x)[1])[1])

    def heading(self, x):
        """Path heading ``atan(dy/dx)`` [rad] at ``x``."""
        return _as_result(x, np.arctan(np.asarray(self.slope(x), dtype=float)))

    def sample(self, n_points: int = 500) -> np.ndarray:
        """``(n_points, 2)`` array of ``(x, y)``, evenly spaced in ``x`` over ``x_range``."""
        if n_points < 2:
            raise ModelError(f"path sample n_points: expected >= 2, got {n_points}")
        xs = np.linspace(*self.x_range, int(n_points))
        return np.column_stack([xs, self.y(xs)])


class StraightPath(TargetPath):
    """A straight road ``y = y0`` (lane keeping); ``x_range`` only bounds the drawing."""

    def __init__(self, y0: float = 0.0, x_range: tuple[float, float] = (0.0, 1000.0)) -> None:
        if not (math.isfinite(y0) and x_range[1] > x_range[0]):
            raise ModelError(f"straight path: expected finite y0 and x_range (x0 < x1), got {y0!r}, {x_range!r}")
        self.y0, self.x_range = float(y0), (float(x_range[0]), float(x_range[1]))

    def _eval(self, x):
        return np.full_like(x, self.y0), np.zeros_like(x)


INTERPOLATIONS = ("pchip", "cubic")


class WaypointPath(TargetPath):
    """``y(x)`` interpolated through waypoints.

    Parameters
    ----------
    x, y : array_like
        Waypoints [m], ``x`` strictly increasing, at least 2.
    kind : {"pchip", "cubic"}
        ``"pchip"`` (default): shape-preserving piecewise cubic Hermite (Fritsch & Carlson
        1980; ``scipy.interpolate.PchipInterpolator``), C1, no overshoot between
        waypoints.  ``"cubic"``: not-a-knot cubic spline (``scipy.interpolate.CubicSpline``),
        C2 but may overshoot.
    source : str
        Name used in error messages (the file).
    """

    def __init__(self, x, y, kind: str = "pchip", source: str = "waypoints") -> None:
        xa, ya = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
        if kind not in INTERPOLATIONS:
            raise ModelError(f"{source}: interpolation kind must be one of {INTERPOLATIONS}, got {kind!r}")
        if xa.size != ya.size:
            raise DataError(f"{source}: x and y must have the same length, got {xa.size} and {ya.size}")
        if xa.size < 2:
            raise DataError(f"{source}: needs at least 2 waypoints, got {xa.size}")
        for name, arr in (("x", xa), ("y", ya)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise DataError(f"{source}: waypoint {bad[0]}, column '{name}': expected a finite number, got {arr[bad[0]]}")
        step = np.flatnonzero(np.diff(xa) <= 0)
        if step.size:
            i = step[0] + 1
            raise DataError(f"{source}: waypoint {i}, column 'x': {xa[i]} must be greater than the previous {xa[i - 1]} (strictly increasing x)")
        self.x_points, self.y_points, self.kind, self.source = xa, ya, kind, source
        self.x_range = (float(xa[0]), float(xa[-1]))
        if kind == "pchip":
            self._spline = scipy.interpolate.PchipInterpolator(xa, ya)
        else:
            self._spline = scipy.interpolate.CubicSpline(xa, ya)
        self._dspline = self._spline.derivative()

    def _eval(self, x):
        return self._spline(x), self._dspline(x)

    @classmethod
    def from_csv(cls, path: str | os.PathLike, kind: str = "pchip") -> "WaypointPath":
        """Read waypoints from a CSV file with a header naming columns ``x`` and ``y`` [m].

        Blank lines and lines starting with ``#`` are skipped; other columns are ignored. UTF-8
        (a BOM is dropped); comma, semicolon or tab separated (from the header line; with ';' or tab a
        decimal comma is read); a unit after a name (``x [m]``) is allowed.
        Errors are :class:`DataError` naming the file, line, column and the expectation.
        """
        p = Path(path)
        if p.exists() and not p.is_file() and not p.is_dir():  # /dev/zero: read until memory ends
            raise DataError(f"{p}: not a regular file (a device, FIFO or socket); expected a waypoint CSV")
        try:
            with open(p, newline="", encoding="utf-8-sig") as fh:
                text = fh.read()
            first = next((ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")), "")
            sep = next((c for c in (",", ";", "\t") if c in first), ",")
            lines = [(i, row) for i, row in enumerate(csv.reader(text.splitlines(), delimiter=sep), start=1)
                     if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")]
        except OSError as err:
            raise DataError(f"{p}: cannot read the waypoint file ({err.strerror})") from None
        except (csv.Error, UnicodeDecodeError) as err:
            raise DataError(f"{p}: not a readable CSV file ({err})") from None
        if not lines:
            raise DataError(f"{p}: empty; expected a header line naming columns x and y")
        header_line, header = lines[0]
        names = [re.sub(r"\s*[\[(]\s*m\s*[\])]\s*$", "", c.strip().lower()) for c in header]  # "x [m]" is x
        cols = {}
        for name in ("x", "y"):
            if name not in names:
                raise DataError(f"{p}: line {header_line}: header has no column '{name}' (found {names}); "
                                "expected a header naming columns x and y [m]")
            cols[name] = names.index(name)
        xs, ys = [], []
        for lineno, row in lines[1:]:
            values = {}
            for name, j in cols.items():
                if j >= len(row):
                    raise DataError(f"{p}: line {lineno}, column '{name}': missing value (row has {len(row)} fields)")
                text = row[j].strip()
                try:
                    v = float(text.replace(",", ".") if sep != "," and text.count(",") == 1 and "." not in text else text)
                except ValueError:
                    raise DataError(f"{p}: line {lineno}, column '{name}': expected a number in m, got {text!r}") from None
                if not math.isfinite(v):
                    raise DataError(f"{p}: line {lineno}, column '{name}': expected a finite number, got {text!r}")
                values[name] = v
            if xs and values["x"] <= xs[-1]:
                raise DataError(f"{p}: line {lineno}, column 'x': {values['x']} must be greater than the previous "
                                f"{xs[-1]} (x strictly increasing)")
            xs.append(values["x"])
            ys.append(values["y"])
        if len(xs) < 2:
            raise DataError(f"{p}: needs at least 2 waypoint rows below the header, found {len(xs)}")
        return cls(xs, ys, kind=kind, source=str(p))
